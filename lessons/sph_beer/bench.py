"""``sandbox bench sph_beer``: WCSPH throughput and scaling, the beer glass in real time, and two
references timed in the same run — a vectorised NumPy WCSPH substep (SciPy's cKDTree for the
neighbours) and Taichi's own ``pbf2d.py`` example in a subprocess."""
import math
import statistics
import subprocess
import sys

import numpy as np

import sandbox
from sandbox.bench import figure, interleaved_seconds, median_ratio, median_seconds

WCSPH_SIZES = (20_000, 80_000)


#: Substeps run before timing: enough to compile and to leave the start lattice (a whole frame at
#: 80,000 particles is ~1,000 substeps, 15 s of the bench for nothing).
WARM_UP_SUBSTEPS = 20


def wcsph_scene(n):
    """The dam break of n particles, warmed up by WARM_UP_SUBSTEPS at its CFL step."""
    scene = sandbox.load("sph_beer", "dam_break", n_particles=n)
    for _ in range(WARM_UP_SUBSTEPS):
        scene.wcsph_substep(scene.wcsph_limit())
    return scene


# -- the NumPy reference: the same substep as wcsph.wcsph_substep -----------------------------------------
def numpy_wcsph_substep(x, v, dt, s):
    """One WCSPH substep in vectorised NumPy: Wendland C2 density with the glass's share of that
    kernel, Tait pressure, the Wendland C2-gradient pressure force, Müller viscosity, the wall's
    push, gravity, symplectic Euler and the glass projection — the arithmetic of wcsph.py, pair
    by pair from a cKDTree."""
    from scipy.spatial import cKDTree
    p, h, m, rho0 = s.p, s.support, s.mass, s.p.rest_density
    pairs = cKDTree(x).query_pairs(h, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    r = x[i] - x[j]
    r2 = (r * r).sum(1)
    n = len(x)
    q = np.sqrt(r2) / h
    w = 7 / (math.pi * h * h) * (1 - q) ** 4 * (1 + 4 * q)
    _, hb, slope, height = s.glass()
    normals, offsets = wall_planes(hb, slope, height)
    d = x @ normals.T - offsets  # (n, 4) distances to the walls
    phi = np.where(d < h, wall_fraction(np.clip(d, 0, h), h), 0.0)
    rho = m * 7 / (math.pi * h ** 2) + m * (np.bincount(i, w, n) + np.bincount(j, w, n))
    rho += rho0 * (phi.sum(1) - (phi[:, 0] + phi[:, 1]) * (phi[:, 2] + phi[:, 3]))
    b = rho0 * p.sound_speed ** 2 / 7
    pressure = np.maximum(b * ((rho / rho0) ** 7 - 1), 0)
    grad = (-140 / (math.pi * h ** 4) * (1 - q) ** 3)[:, None] * r
    f = -m * (pressure[i] / rho[i] ** 2 + pressure[j] / rho[j] ** 2)[:, None] * grad
    lap = 40 / (math.pi * h ** 5) * (h - np.sqrt(r2))
    f += (p.viscosity * m * lap / (rho[i] * rho[j]))[:, None] * (v[j] - v[i])
    acc = np.zeros_like(x)
    for k in range(2):
        acc[:, k] = np.bincount(i, f[:, k], n) - np.bincount(j, f[:, k], n)
    slope_d = np.where(d < h, wall_fraction_slope(np.clip(d, 0, h), h), 0.0)
    other = np.stack([phi[:, 2] + phi[:, 3]] * 2 + [phi[:, 0] + phi[:, 1]] * 2, axis=1)
    grad_wall = rho0 * ((slope_d * (1 - other)) @ normals)
    acc += -(pressure / rho ** 2)[:, None] * grad_wall
    gx, gy = s.gravity_vector(s.time)
    acc += [gx, gy]
    v = v + dt * acc
    x = x + dt * v
    for _ in range(2):
        for k in range(4):
            depth = x @ normals[k] - offsets[k] - s.margin
            hit = depth < 0
            x[hit] -= depth[hit, None] * normals[k]
            vn = v[hit] @ normals[k]
            v[hit] -= np.minimum(vn, 0)[:, None] * normals[k]
    return x, v


def wall_planes(hb, slope, height):
    norm = math.hypot(1.0, slope)
    normals = np.array([[0, 1], [0, -1], [-1 / norm, slope / norm], [1 / norm, slope / norm]])
    return normals, np.array([0.0, -height, -hb / norm, -hb / norm])


def wall_fraction(d, h):
    """smoothing.wendland_wall_fraction: Φ(d) of Wendland C2."""
    u = np.clip(d / h, 0.0, 1.0)
    ell = np.sqrt(1 - u * u)
    a = np.log((1 + ell) / np.maximum(u, 1e-6))
    return (np.arccos(u) + ell * u * (97 * u ** 4 / 6 + 10 * u ** 2 - 11 / 3) - a * u ** 5 * (2.5 * u * u + 21)) / math.pi


def wall_fraction_slope(d, h):
    """smoothing.wendland_wall_fraction_slope: Φ'(d) of Wendland C2, for d < h."""
    u = np.clip(d / h, 0.0, 1.0)
    ell = np.sqrt(1 - u * u)
    a = np.log((1 + ell) / np.maximum(u, 1e-6))
    return -7 / (math.pi * h) * (ell * (2 / 3 - 14 * u * u / 3 - 13.5 * u ** 4) + a * u ** 4 * (15 + 2.5 * u * u))


# -- Taichi's pbf2d.py -------------------------------------------------------------------------------
_PBF2D = r"""
import importlib.util, os, sys, time
import taichi as ti
_init = ti.init  # the example asks for a GPU; this machine has none (falling back crashes here)
ti.init = lambda *args, **kwargs: _init(*args, **dict(kwargs, arch=ti.cpu))
path = os.path.join(os.path.dirname(ti.__file__), "examples", "simulation", "pbf2d.py")
spec = importlib.util.spec_from_file_location("pbf2d", path)
pbf = importlib.util.module_from_spec(spec)
spec.loader.exec_module(pbf)
pbf.init_particles()
for _ in range(5):
    pbf.move_board(); pbf.run_pbf()
ti.sync()
steps = int(sys.argv[1])
times = []
for _ in range(3):
    start = time.perf_counter()
    for _ in range(steps):
        pbf.move_board(); pbf.run_pbf()
    ti.sync()
    times.append((time.perf_counter() - start) / steps)
times.sort()
print(times[1], pbf.time_delta, pbf.num_particles)
"""


def pbf2d_reference(steps):
    """(seconds per step, simulated seconds per step, particles) of Taichi's pbf2d.py on the CPU."""
    out = subprocess.run([sys.executable, "-c", _PBF2D, str(steps)], capture_output=True, text=True,
                         timeout=600)
    if out.returncode != 0:
        return None
    seconds, dt, n = out.stdout.split()[-3:]
    return float(seconds), float(dt), int(n)


def bench(quick=False):
    figures = []
    note = "median; the 2-core machine is shared, so figures are noisy"
    small, large = WCSPH_SIZES
    scenes = {n: wcsph_scene(n) for n in WCSPH_SIZES}
    dt = {n: scene.wcsph_limit() for n, scene in scenes.items()}
    scene = scenes[small]
    x = scene.x.to_numpy().astype(np.float64)
    v = scene.v.to_numpy().astype(np.float64)
    # Ours at both sizes and the NumPy reference in turn, round by round: the ratios are read per
    # round, so this VM's drift from one minute to the next falls on both sides of each.
    substeps = {small: 5 if quick else 20, large: 2 if quick else 5, "numpy": 1}
    runs = {n: (lambda n=n: [scenes[n].wcsph_substep(dt[n]) for _ in range(substeps[n])]) for n in WCSPH_SIZES}
    runs["numpy"] = lambda: numpy_wcsph_substep(x, v, dt[small], scene)
    times = interleaved_seconds(runs, rounds=3 if quick else 7)
    per_substep = {name: [t / substeps[name] for t in ts] for name, ts in times.items()}
    for n in WCSPH_SIZES:
        figures.append(figure(f"wcsph dam_break, {n} particles", n / statistics.median(per_substep[n]),
                              "particle-substeps/s", note + ("; target ≥ 2,000,000" if n == small else "")))
    figures.append(figure(f"wcsph time per substep, {large} / {small} particles",
                          median_ratio(per_substep, large, small), "×",
                          "median of the rounds' ratios; target ≤ 4.6 (linear: 4)"))
    figures.append(figure(f"NumPy+cKDTree wcsph substep, {small} particles",
                          statistics.median(per_substep["numpy"]) * 1e3, "ms", note))
    figures.append(figure("ours / NumPy speed-up, wcsph substep", median_ratio(per_substep, "numpy", small), "×",
                          "median of the rounds' ratios; target ≥ 20"))
    ours = statistics.median(per_substep[small]) / dt[small] / small
    figures.append(figure(f"ours wcsph, wall s per simulated s per particle ({small})", ours, "s",
                          "at the CFL step"))

    glass = sandbox.load("sph_beer", "default")
    glass.run_unchecked(2)
    frames = 10 if quick else 30
    glass_frame = median_seconds(lambda: [glass.advance() for _ in range(frames)], repeats=3) / frames
    sweeps = f"{glass.p.iterations} sweep" + ("s" if glass.p.iterations > 1 else "")
    figures.append(figure(f"default glass ({glass.p.solver}, {glass.p.n_particles} particles, "
                          f"{glass.p.substeps} substeps x {sweeps})",
                          1.0 / glass_frame, "frames of 1/30 s per wall s", note + "; real time ≥ 30"))
    reference = pbf2d_reference(20 if quick else 100)
    if reference:
        seconds, step, n = reference
        figures.append(figure(f"Taichi pbf2d.py ({n} particles, dt {step:g} s), wall s per simulated s "
                              "per particle", seconds / step / n, "s", note))
    figures.append(figure(f"ours default glass ({glass.p.n_particles}), wall s per simulated s per particle",
                          glass_frame / glass.p.frame_time / glass.p.n_particles, "s", note))
    return figures
