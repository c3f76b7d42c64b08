"""``sandbox bench springs``: substeps per second of the cloth with symplectic Euler (64 × 64 and
128 × 128), real-time implicit Euler at dt = 1/60 s, and Taichi's shipped
``implicit_mass_spring.py`` (Baraff–Witkin with a sparse LDLᵀ solve) timed in a subprocess at its
largest size that works, beside this lesson at the same size. Medians; the machine is shared.
"""
import json
import os
import subprocess
import sys

import numpy as np

import sandbox
from sandbox.bench import figure, median_seconds, substeps_per_second


def cloth(n, **overrides):
    """The cloth preset at n × n points: the same 1 m square and total mass at every resolution."""
    return sandbox.load("springs", "cloth", nx=n, ny=n, spacing=1 / (n - 1), mass=0.002 * (31 / (n - 1)) ** 2,
                        **overrides)


_REFERENCE = r"""
import importlib.util, json, os, sys, time
import taichi as ti
path = os.path.join(os.path.dirname(ti.__file__), "examples", "simulation", "implicit_mass_spring.py")
spec = importlib.util.spec_from_file_location("implicit_mass_spring", path)
module = importlib.util.module_from_spec(spec)
spec.loader.exec_module(module)
ti.init(arch=ti.cpu, log_level=ti.ERROR)
n, steps, repeats = (int(a) for a in sys.argv[1:4])
cloth = module.Cloth(N=n)
cloth.update(0.01)  # compiles
times = []
for _ in range(repeats):
    ti.sync(); start = time.perf_counter()
    for _ in range(steps):
        cloth.update(0.01)
    ti.sync(); times.append((time.perf_counter() - start) / steps)
times.sort()
print(json.dumps({"n": n, "seconds_per_step": times[len(times) // 2]}))
"""


def reference_seconds_per_step(sizes, steps, repeats):
    """(N, seconds per step) of Taichi's implicit_mass_spring.py Cloth(N) for the largest N of
    ``sizes`` that runs (larger ones overflow its sparse-matrix builder and abort), or None."""
    for n in sorted(sizes, reverse=True):
        out = subprocess.run([sys.executable, "-c", _REFERENCE, str(n), str(steps), str(repeats)],
                             capture_output=True, text=True, timeout=600, env=dict(os.environ, TI_LOG_LEVEL="error"))
        if out.returncode == 0:
            return n, json.loads(out.stdout.strip().splitlines()[-1])["seconds_per_step"]
    return None


def bench(quick=False):
    repeats = 3 if quick else 7
    figures = []
    for n, preset_note, target in ((64, "cloth 64×64", 3000), (128, "big_cloth 128×128", 800)):
        scene = cloth(n) if n == 64 else sandbox.load("springs", "big_cloth")
        figures.append(figure(f"{preset_note} ({scene.n_springs:,} springs), symplectic Euler",
                              substeps_per_second(scene, 200, repeats), "substeps/s", f"target ≥ {target:,}"))
    for integrator in ("verlet", "rk4"):
        figures.append(figure(f"cloth 64×64, {integrator}", substeps_per_second(cloth(64, integrator=integrator), 200,
                                                                               repeats), "substeps/s"))
    for tolerance in (1e-2, 1e-3):
        scene = cloth(64, integrator="implicit_euler", dt=1 / 60, substeps=1, cg_tolerance=tolerance)
        scene.run(30)  # let the warm start settle into the swing
        iterations = []

        def five_steps():
            for _ in range(5):
                scene.time += scene.advance()
                iterations.extend(scene._cg_iterations)  # this frame's solves

        seconds = median_seconds(five_steps, repeats=repeats) / 5
        figures.append(figure(f"cloth 64×64, implicit Euler, dt = 1/60 s, cg_tolerance {tolerance:g}", 1 / seconds,
                              "steps/s", f"target ≥ 60 (real time); median {np.median(iterations):.0f} CG "
                                         f"iterations a step, dt·ω = {scene.dt_omega():.0f}"))
    # Taichi's example: (N + 1)² points, structural and both shear springs, dt = 0.01 s, mass 1.
    found = reference_seconds_per_step((12, 13, 16) if quick else (12, 13, 16, 24, 32), 10 if quick else 30,
                                       repeats)
    if found:
        n, seconds = found
        ours = sandbox.load("springs", "cloth", nx=n + 1, ny=n + 1, spacing=0.5 / n, mass=1.0, k_s=1000.0, k_d=0.5,
                            gravity=2.0, drag=0.0, bend=False, integrator="implicit_euler", dt=0.01, substeps=1,
                            cg_tolerance=1e-6, ground=False)
        ours_seconds = median_seconds(lambda: ours.advance(), repeats=repeats * 5)
        figures.append(figure(f"Taichi implicit_mass_spring.py, Cloth(N={n}): {(n + 1) ** 2} points", 1 / seconds,
                              "steps/s", "largest N that runs: its sparse builder holds 10,000 triplets"))
        figures.append(figure("this lesson, implicit Euler at the same size, CG to 1e-6", 1 / ours_seconds, "steps/s",
                              f"{seconds / ours_seconds:.2f}× the reference"))
    return figures
