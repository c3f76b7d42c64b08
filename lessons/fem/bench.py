"""``sandbox bench fem``: throughput of a 128 × 32 cantilever (8,192 triangles) with symplectic and
implicit Euler, and Taichi's shipped fem99.py / fem128.py timed in the same run (each in a
subprocess, since they call ti.init themselves) as a reference, per element and substep.
"""
import json
import os
import subprocess
import sys

import taichi as ti

import sandbox
from sandbox.bench import figure, median_seconds, substeps_per_second

# Times the example's own substep (the energy tape for the forces, then its advance kernel).
_REFERENCE = r"""
import importlib.util, json, os, sys, time
import taichi as ti
path, substeps = sys.argv[1], int(sys.argv[2])
# The examples ask for ti.gpu; there is none here, and the fallback probe crashes: run them on the CPU.
_init = ti.init
ti.init = lambda *args, **kwargs: _init(arch=ti.cpu, log_level=ti.ERROR)
spec = importlib.util.spec_from_file_location("reference", path)
ref = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ref)
ref.init_mesh(); ref.init_pos()
if hasattr(ref, "gravity") and not isinstance(ref.gravity, ti.Matrix):
    ref.gravity[None] = [0, -1]
def run(n):
    for _ in range(n):
        with ti.ad.Tape(loss=ref.U):
            ref.update_U()
        ref.advance()
    ti.sync()
run(20)
times = []
for _ in range(5):
    t = time.perf_counter(); run(substeps); times.append(time.perf_counter() - t)
times.sort()
print(json.dumps({"seconds_per_substep": times[2] / substeps, "elements": ref.NF}))
"""


def reference(name, substeps):
    """Median seconds per substep and element count of Taichi's examples/simulation/<name>."""
    path = os.path.join(os.path.dirname(ti.__file__), "examples", "simulation", name)
    env = dict(os.environ, TI_LOG_LEVEL="error", ENABLE_TAICHI_HEADER_PRINT="False")
    out = subprocess.run([sys.executable, "-c", _REFERENCE, path, str(substeps)], capture_output=True,
                         text=True, env=env, timeout=600)
    if out.returncode != 0:
        return None
    return json.loads(out.stdout.strip().splitlines()[-1])


def implicit_figures(tolerance, repeats):
    """Steps per second of implicit Euler on the 128×32 beam at dt = 1/60 s, and the time per CG
    iteration, at CG tolerance ``tolerance``."""
    scene = sandbox.load("fem", "beam", nx=128, ny=32, integrator="implicit_euler", dt=1 / 60, substeps=1,
                         tolerance=tolerance, iterations=2000)
    scene.run_unchecked(3)  # compile, and let the warm start settle
    iterations = []

    def four_steps():
        for _ in range(4):
            scene.time += scene.advance()
            iterations.append(scene.iterations)

    seconds = median_seconds(four_steps, repeats=repeats) / 4
    median_iterations = sorted(iterations)[len(iterations) // 2]
    return [figure(f"implicit Euler, 128×32 beam, dt = 1/60 s, CG tolerance {tolerance:g}", 1 / seconds, "steps/s",
                   f"median {median_iterations} CG iterations per step; target ≥ 30"),
            figure(f"  time per CG iteration at tolerance {tolerance:g}", seconds / max(median_iterations, 1) * 1e6,
                   "µs", "the step's assembly included; the whole CG solve is one serial launch")]


def bench(quick=False):
    repeats = 3 if quick else 5
    scene = sandbox.load("fem", "beam", nx=128, ny=32, dt=1 / 20000, substeps=50)
    triangles = len(scene.triangles)
    symplectic = substeps_per_second(scene, substeps=200 if quick else 500, repeats=repeats)
    ours = 1.0 / (symplectic * triangles)
    figures = [
        figure("symplectic Euler, 128×32 beam", symplectic, "substeps/s",
               f"{triangles} triangles, corotated; target ≥ 2000"),
        figure("symplectic Euler per element-substep", ours * 1e9, "ns", "corotated, gather through adjacency"),
    ]
    for tolerance in (1e-2, 1e-3):
        figures += implicit_figures(tolerance, repeats)
    for name in ("fem99.py", "fem128.py"):
        result = reference(name, 200 if quick else 1000)
        if result is None:
            figures.append(figure(f"taichi {name}", float("nan"), "ns", "could not be run"))
            continue
        per_element = result["seconds_per_substep"] / result["elements"]
        figures.append(figure(f"taichi {name} per element-substep", per_element * 1e9, "ns",
                              f"{result['elements']} triangles, neo-Hookean via autodiff tape; "
                              f"ours is {per_element / ours:.3g}× faster per element"))
    return figures
