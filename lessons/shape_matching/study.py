"""Study: how close a squashed body comes back to its rest shape, against run time, for each mode
and cluster count over dt.

The standard deformation is the ``squash`` preset: a box pressed to 40 % of its height, held and
released by t = 1.5 s; BODIES of them side by side, so that the run time measures the arithmetic
rather than the kernel launches. The error is shape.rms_error (the RMS distance of the points from
their goals) one second later. With α fixed per step
the pull is a spring of stiffness k = α m / dt² per point, so a smaller dt makes a stiffer body:
what remains — the sag under gravity, g dt²/α for a point in the air and (N − N_b)/N_b times
that, the other way, for the N_b on the ground, and the last of the
wobble — falls as dt², and the run time rises as 1/dt.
"""
from sandbox.study import Case, Study

FPS = 30
DURATION = 2.5  # s: the plate is gone at 1.5 s
BODIES = 16
SIDE_BY_SIDE = dict(bodies=BODIES, box_width=1.3 * 0.8 * BODIES + 0.1)  # the squash's boxes are 0.8 m
METHODS = {
    "rigid": dict(mode="rigid"),
    "linear": dict(mode="linear"),
    "quadratic": dict(mode="quadratic"),
    "linear, 2×2 clusters": dict(mode="linear", clusters=2),
    "linear, 3×3 clusters": dict(mode="linear", clusters=3),
}


def goal_error(scene, case):
    return scene.metrics()["shape.rms_error"]


def study(quick=False):
    substeps = [5, 10, 20] if quick else [5, 10, 20, 40, 80]
    cases = [Case(method, "dt", 1 / (FPS * n), dict(overrides, dt=1 / (FPS * n), substeps=n, **SIDE_BY_SIDE),
                  frames=int(DURATION * FPS), preset="squash")
             for method, overrides in METHODS.items() for n in substeps]
    return Study(
        lesson="shape_matching",
        title="shape_matching: recovery from a squash against run time",
        error_measure=("shape.rms_error (RMS distance of the points from their goals, relative to the body's "
                       "RMS radius) of 16 boxes of the squash preset 1 s after the plate has gone "
                       f"(t = {DURATION} s), α = 0.5 per substep."),
        cases=cases,
        error=goal_error,
        notes=["α is a fraction per substep, so the stiffness α m/dt² grows as dt shrinks; the sag under "
               "gravity, g dt²/α, sets the floor of the error (slope 2 in dt)."])
