"""Study: position error against the analytic projectile, for the three integrators over dt.

The projectiles fly with a little linear air drag (k = 0.5 1/s), whose trajectory is still
analytic: x(t) = x0 + v∞ t + (v0 - v∞)(1 - e^(-k t))/k with v∞ = g/k, which tends to
x0 + v0 t + g t²/2 as k → 0. Without drag, position Verlet is exact at every step (a test checks it
to round-off), so its order could not be seen; with drag, Euler is first order and Verlet second.
"""
import numpy as np

import sandbox
from sandbox.study import Case, Study

DRAG = 0.5
DURATION = 1.0
FRAMES = 10
PROJECTILES = 20_000  # enough that the run time measures arithmetic, not kernel launches


def analytic_position(x0, v0, t, gravity, k):
    """x(t) = x0 + v∞ t + (v0 - v∞)(1 - e^(-k t))/k,  v∞ = (0, -g)/k;  k = 0: x0 + v0 t + g t²/2."""
    g = np.array([0.0, -gravity])
    if k == 0:
        return x0 + v0 * t + 0.5 * g * t * t
    v_inf = g / k
    return x0 + v_inf * t + (v0 - v_inf) * (1.0 - np.exp(-k * t)) / k


def position_error(scene, case):
    x0, v0, _, _ = scene.initial_conditions()
    exact = analytic_position(x0, v0, scene.time, scene.p.gravity, scene.p.damping)
    return float(np.linalg.norm(scene.state()["x"] - exact, axis=1).max())


def study(quick=False):
    substeps = [2, 4, 8, 16, 32, 64] if quick else [2, 4, 8, 16, 32, 64, 128, 256]
    cases = [Case(method, "dt", DURATION / (FRAMES * n),
                  dict(integrator=method, dt=DURATION / (FRAMES * n), substeps=n, damping=DRAG,
                       n_particles=PROJECTILES),
                  frames=FRAMES, preset="projectile")
             for method in ("explicit_euler", "symplectic_euler", "verlet") for n in substeps]
    return Study(
        lesson="particles",
        title="particles: projectile position error against run time",
        error_measure=("the largest distance (m) of any of the projectiles (launch angles spread over 0.19–1.39 rad) from its analytic "
                       f"trajectory with linear drag k = {DRAG} 1/s, after {DURATION} s."),
        cases=cases,
        error=position_error,
        notes=["Euler (explicit and symplectic) is first order in dt, position Verlet second order; "
               "with k = 0 Verlet is exact (see the lesson README)."])
