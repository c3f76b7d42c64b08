"""Study: position error against run time for the five integrators over a sweep of dt, on the chain
and on a cloth, against a reference run (RK4 at a 16× smaller dt than the smallest swept, f64); and
the largest stable dt of each integrator, measured, beside the limit that theory predicts.

Every case simulates the same span (frames × substeps × dt fixed), so only dt changes. The
stability table bisects dt on the chain started from a random displacement (every mode excited)
and calls a run unstable when any point strays 1000× its starting displacement (1 µm, so the
springs stay in their linear range, far from points crossing) within 5000 steps.
"""
import math

import numpy as np

import sandbox
from sandbox.study import Case, Study

from .scene import INTEGRATORS, STABILITY_LIMITS

SETUPS = {
    # name: (preset, overrides, frame time (s), frames, substeps per frame swept)
    "chain": ("chain", {}, 0.01, 20, (1, 2, 4, 8, 16, 32)),
    "cloth": ("cloth", dict(nx=16, ny=16, spacing=1 / 15, mass=0.008), 1 / 60, 12, (1, 2, 5, 10, 20, 40, 80)),
}
QUICK_SUBSTEPS = {"chain": (2, 8, 32), "cloth": (5, 20, 80)}
REFERENCE_REFINEMENT = 16
_references = {}


def reference_positions(setup, frames):
    """Positions after ``frames`` frames of the setup from RK4 at dt / 16 of the smallest dt swept."""
    if (setup, frames) not in _references:
        preset, overrides, frame_time, _, substeps = SETUPS[setup]
        n = max(substeps) * REFERENCE_REFINEMENT
        scene = sandbox.load("springs", preset, **overrides, integrator="rk4", dt=frame_time / n, substeps=n)
        scene.run_unchecked(frames)
        _references[setup, frames] = scene.state()["x"].astype(np.float64)
    return _references[setup, frames]


def position_error(scene, case):
    """RMS over the points of |x - x_ref| at the end, relative to the body's size."""
    setup = case.method.split(" ")[-1].strip("()")
    x_ref = reference_positions(setup, case.frames)
    size = np.ptp(scene.network.points, axis=0).max()
    return float(np.sqrt(np.mean(np.sum((scene.state()["x"] - x_ref) ** 2, axis=1))) / size)


def chain_highest_frequency(scene):
    """ω of the fastest mode of a chain of N points fixed at both ends: 2 √(k/m) sin((N-2) π/(2 (N-1)))."""
    n = scene.p.nx
    return 2.0 * math.sqrt(scene.p.k_s / scene.p.mass) * math.sin((n - 2) * math.pi / (2 * (n - 1)))


def stays_bounded(integrator, z, steps=5000, seed=0):
    """Whether the chain at dt = z/ω_max keeps every point within 1000× its starting displacement."""
    probe = sandbox.load("springs", "chain", mode=0)
    dt = z / chain_highest_frequency(probe)
    scene = sandbox.load("springs", "chain", mode=0, integrator=integrator, dt=dt, substeps=100,
                         cg_tolerance=1e-10)
    rest = scene.network.points
    free = np.ones(len(rest), bool)
    free[scene.network.pinned] = False
    start = rest.copy()
    start[free, 0] += np.random.default_rng(seed).normal(scale=1e-6, size=free.sum())  # along the chain
    scene.set_state(start, np.zeros_like(start))
    limit = 1e3 * np.abs(start - rest).max()
    for _ in range(steps // scene.p.substeps):
        scene.advance()
        x = scene.state()["x"]
        if not np.isfinite(x).all() or np.abs(x - rest).max() > limit:
            return False
    return True


def largest_stable_z(integrator, low=0.1, high=4.0, iterations=14):
    """Bisection for the largest dt·ω_max in [low, high] at which the chain stays bounded."""
    if not stays_bounded(integrator, low):
        return 0.0
    if stays_bounded(integrator, high):
        return math.inf
    for _ in range(iterations):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if stays_bounded(integrator, middle) else (low, middle)
    return low


def stability_table(quick=False):
    lines = ["Largest stable dt·ω_max on the 16-point chain (fixed ends, random start), measured by bisection "
             "beside theory (undamped linear oscillator, REFERENCES.md):", "",
             "| integrator | measured | theory |", "|---|---|---|"]
    theory = dict(STABILITY_LIMITS, explicit_euler=0.0, implicit_euler=math.inf)
    for integrator in INTEGRATORS:
        z = largest_stable_z(integrator, iterations=8 if quick else 14)
        shown = {0.0: "none (< 0.1)", math.inf: "every dt (> 4)"}.get(z, f"{z:.4f}")
        expect = {0.0: "none: E × (1 + z²) a step", math.inf: "every dt"}.get(theory[integrator],
                                                                                f"{theory[integrator]:.4f}")
        lines.append(f"| {integrator} | {shown} | {expect} |")
    return "\n".join(lines)


def study(quick=False):
    cases = []
    for setup, (preset, overrides, frame_time, frames, sweep) in SETUPS.items():
        for method in INTEGRATORS:
            for n in (QUICK_SUBSTEPS[setup] if quick else sweep):
                dt = frame_time / n
                cases.append(Case(f"{method} ({setup})", "dt", dt,
                                  dict(overrides, integrator=method, dt=dt, substeps=n, cg_tolerance=1e-8,
                                       cg_max_iterations=1000),
                                  frames=frames // 2 if quick else frames, preset=preset))
    return Study(
        lesson="springs",
        title="springs: position error against run time",
        error_measure=("the RMS distance of the points from a reference run (RK4 at a 16× smaller dt than the "
                       "smallest swept, f64) at the end of the span (chain 0.2 s in its lowest mode; 16 × 16 cloth "
                       "0.2 s after release), divided by the body's size."),
        cases=cases,
        error=position_error,
        notes=["Explicit, symplectic and implicit Euler are first order, Verlet second order (its damping "
               "forces taken at the predicted end velocity), RK4 fourth order. The explicit methods stop "
               "above their stability limits (status 'unstable'), implicit Euler never does but damps "
               "the motion at large dt.", "", stability_table(quick)])
