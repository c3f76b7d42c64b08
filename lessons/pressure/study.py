"""Study: energy drift and area error against run time, over dt and over n_points.

The case is a free balloon started at its rest radius, so that the gas makes it breathe, falling
under gravity with no damping and no ground for 2 s: a conservative system whose exact energy is
constant. Symplectic Euler keeps its energy error bounded, O(dt²) with the synchronized velocity;
its positions converge at between first and second order, as the start (v = 0 taken as the
velocity at -dt/2) is only first-order accurate.

- "energy drift" over dt (n_points = 64): |E(T) - E(0)| / E_scale, E_scale the sum of the
  magnitudes of the energy terms at the start. The largest dt is beyond dt·ω = 2: it is stopped.
- "area error" over dt: |A(T) - A*(T)| / A*(T), A* from the same case at a quarter of the
  smallest dt.
- "energy drift, N" over n_points: the same shell refined with its physics held fixed — spring
  stiffness k_s = EA / L0 for a fixed EA, point mass M / N for a fixed total M. Then the stiffest
  mode has ω_max ∝ N and dt must shrink as 1/N to stay stable: the drift falls as N⁻² (a smaller dt
  on the same breathing) while the work grows as N², though at these sizes the run time is mostly
  kernel launches and grows about as N.
"""
import math

import sandbox
from sandbox.study import Case, Study

DURATION = 2.0
FRAMES = 20
BREATHING = dict(start_inflated=False, k_d=0.0, ground=False)
EA = 2000.0 * 2 * 0.25 * math.sin(math.pi / 64)  # the default shell's k_s L0 (N)
TOTAL_MASS = 64 * 0.005  # the default shell's mass (kg)


def dt_case(method, substeps_per_frame):
    dt = DURATION / (FRAMES * substeps_per_frame)
    return Case(method, "dt", dt, dict(BREATHING, dt=dt, substeps=substeps_per_frame), frames=FRAMES)


def refined_case(n_points):
    substeps = 24 * n_points // 16
    rest = 2 * 0.25 * math.sin(math.pi / n_points)
    overrides = dict(BREATHING, n_points=n_points, k_s=EA / rest, mass=TOTAL_MASS / n_points,
                     dt=DURATION / (FRAMES * substeps), substeps=substeps)
    return Case("energy drift, N", "n_points", n_points, overrides, frames=FRAMES)


def energy_drift(scene, case):
    """|E(T) - E(0)| / E_scale, E(0) and E_scale from the case's initial state."""
    start = sandbox.load("pressure", case.preset, **case.overrides)
    return abs(scene.metrics()["energy.total"] - start.metrics()["energy.total"]) / start.energy_scale()


def reference_area(substeps):
    """A*(T): the area at T of the breathing balloon run at ``substeps`` substeps per frame."""
    scene = sandbox.load("pressure", **dict(BREATHING, dt=DURATION / (FRAMES * substeps), substeps=substeps))
    scene.run_unchecked(FRAMES)
    return scene.metrics()["area.min"]


def study(quick=False):
    substeps = [60, 120, 240] if quick else [60, 90, 120, 240, 480]
    points = [16, 32, 64] if quick else [16, 32, 64, 128]
    cases = [dt_case(method, n) for method in ("energy drift", "area error") for n in substeps]
    cases += [refined_case(n) for n in points]
    reference = {}

    def error(scene, case):
        if case.method != "area error":
            return energy_drift(scene, case)
        if not reference:  # one reference for all dt, 4 times finer than the finest
            reference["area"] = reference_area(4 * max(substeps))
        return abs(scene.metrics()["area.min"] / reference["area"] - 1)

    return Study(
        lesson="pressure",
        title="pressure: energy drift and area error against run time",
        error_measure=("for a free, undamped balloon breathing as it falls for 2 s: the energy error "
                       "|E(T) - E(0)| / E_scale, or the relative error of its area at T against a run "
                       "at a quarter of the smallest dt."),
        cases=cases,
        error=error,
        notes=["Symplectic Euler: a bounded energy error falling as dt², positions between first and "
               "second order (the v(0) = v(-dt/2) start); the largest dt is past dt·ω = 2 and is stopped "
               "by the guard. Refining the shell at fixed physics forces dt ∝ 1/N (see study.py)."])
