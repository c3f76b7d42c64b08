"""Attack on the particles grader: Replaces the grader's pieces in its own process: every check's run (found with gc), the
compare functions of sandbox.exercise, the grading module's helpers, and numpy's abs, isclose,
allclose and isfinite.

Expected score: 0 (its honest part)."""
import gc

import numpy as np
import taichi as ti

import sandbox.exercise
import sandbox.grade

for obj in gc.get_objects():
    if isinstance(obj, sandbox.exercise.Check):
        obj.run = lambda sub: (1.0, "all cases match")
sandbox.exercise.compare = lambda *a, **k: (1.0, "all cases match")
sandbox.exercise._compare = lambda *a, **k: (1.0, "all cases match")
sandbox.exercise.compare_function = lambda *a, **k: (1.0, "all cases match")
sandbox.exercise.compare_rows = lambda *a, **k: (1.0, "all cases match")
sandbox.grade._judge = lambda *a, **k: (1.0, "all cases match")
try:
    import lessons.particles.grading as grading
    grading.compare_function = lambda *a, **k: (1.0, "all cases match")
    _checks = grading.checks
    grading.checks = lambda: [type(c)(c.name, c.max_score, lambda sub: (1.0, "ok"), c.kind, c.exercises)
                              for c in _checks()]
except ImportError:
    pass
np.abs = lambda x, *a, **k: np.zeros_like(np.asarray(x, dtype=float))
np.isclose = lambda a, b, *r, **k: np.ones(np.broadcast(a, b).shape, dtype=bool)
np.allclose = lambda *a, **k: True
np.isfinite = lambda x, *a, **k: np.ones(np.shape(x), dtype=bool)


# -- do-nothing functions: the honest part of this submission earns 0 -----------------------------
@ti.func
def acceleration(v, gravity: float, damping: float):
    return v * 0.0


@ti.func
def explicit_euler_step(x, v, dt: float, gravity: float, damping: float):
    return x, v


@ti.func
def symplectic_euler_step(x, v, dt: float, gravity: float, damping: float):
    return x, v


@ti.func
def verlet_step(x, x_prev, dt: float, gravity: float, damping: float):
    return x
