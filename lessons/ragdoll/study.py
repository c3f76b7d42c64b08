"""Study: constraint error after the projection against run time, Jacobi against Gauss–Seidel.

Two knobs buy accuracy: more iterations per substep (each sweeps all constraints once more) and a
smaller dt (gravity and the motion stretch the joints less per substep, but there are more
substeps). Both are swept on the lecture's ragdoll tumbling down the stairs (default) and on the
crowd of ragdolls raining onto a staircase.
"""
import numpy as np

from sandbox.study import Case, Study

FRAME = 1 / 30       # seconds per frame, kept while dt changes
FRAMES = 15          # timed: the default ragdoll has reached the stairs at 0.5 s ...
CROWD_FRAMES = 24    # ... and the crowd's lowest row at 0.8 s
WINDOW = 15          # frames over which the error is then averaged
# The crowd of the study: 100 ragdolls, passing through each other. With body_contacts the contact
# passes, which come after the iterations, stretch the joints by about 1.5% whatever the
# iterations, and the study would measure them instead of the solvers.
CROWD = dict(ragdolls=100, body_contacts=False)


def constraint_error(scene, case):
    """Mean of constraint.max_rel_error over the next WINDOW frames (one instant would be noise:
    the error follows the impacts)."""
    return float(np.mean([scene.run(1)["constraint.max_rel_error"][-1] for _ in range(WINDOW)]))


def cases(preset, frames, iteration_values, dts, overrides=None):
    overrides = overrides or {}
    out = []
    for solver in ("jacobi", "gauss_seidel"):
        for n in iteration_values:
            out.append(Case(f"{solver}, {preset}, iterations", "iterations", n,
                            dict(overrides, solver=solver, iterations=n), frames, preset))
        for dt in dts:
            substeps = round(FRAME / dt)
            out.append(Case(f"{solver}, {preset}, dt", "dt", FRAME / substeps,
                            dict(overrides, solver=solver, dt=FRAME / substeps, substeps=substeps), frames,
                            preset))
    return out


def study(quick=False):
    if quick:
        runs = cases("default", FRAMES, [1, 4, 16, 64], [1 / 150, 1 / 600, 1 / 2400])
        runs += cases("crowd", CROWD_FRAMES, [2, 8, 32], [1 / 300, 1 / 1200], CROWD)
    else:
        runs = cases("default", FRAMES, [1, 2, 4, 8, 16, 32, 64], [1 / 150, 1 / 300, 1 / 600, 1 / 1200, 1 / 2400])
        runs += cases("crowd", CROWD_FRAMES, [1, 2, 4, 8, 16, 32, 64], [1 / 300, 1 / 600, 1 / 1200], CROWD)
    return Study(
        lesson="ragdoll",
        title="ragdoll: constraint error after the projection against run time",
        error_measure=("constraint.max_rel_error — the largest |L - rest| / rest of any joint after a frame's "
                       f"last projection — averaged over the {WINDOW} frames that follow the timed ones "
                       f"(default: {FRAMES} frames of {FRAME:.4g} s, the ragdoll tumbling down the stairs; "
                       f"crowd: {CROWD_FRAMES} frames, its rows landing)."),
        cases=runs,
        error=constraint_error,
        notes=["Per iteration Gauss–Seidel reduces the error much faster than Jacobi (each projection sees "
               "the previous ones); Jacobi is order-independent, so it keeps symmetric bodies symmetric "
               "and parallelises over the constraints of a body.",
               "The dt sweep runs 8 iterations per substep, the iterations sweep dt = 1/600 s.",
               "The crowd's 100 ragdolls pass through each other here (body_contacts=false): the contact "
               "passes after the iterations would stretch the joints by about 1.5% whatever the iterations."])
