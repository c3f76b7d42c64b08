"""What exercise stubs and lesson graders share.

A lesson's ``exercise.py`` holds the functions a student writes, with the signatures of the
lesson's own ones and bodies that call :func:`todo` with a hint: Taichi runs that call while it
compiles a kernel, so an unwritten exercise stops with its hint instead of computing nonsense.

A lesson's ``grading.py`` lists ``EXERCISES`` (:class:`Exercise`: the function's name and the
module whose global the kernels call) and ``checks()`` (:class:`Check`: unit checks of one
function against the lesson's own on random and degenerate inputs, then scene checks).
"""
import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import taichi as ti


class NotImplementedYet(NotImplementedError):
    """An exercise that is still a stub."""


def todo(hint):
    """Called by an exercise stub: raise NotImplementedYet(hint) when its kernel compiles."""
    raise NotImplementedYet(f"not implemented yet — {hint}")


@dataclass
class Exercise:
    """Function ``name`` of module ``module`` (e.g. "lessons.particles.scene"), which the lesson's
    kernels call; ``--with`` and the grader put the student's function in its place."""
    name: str
    module: str
    doc: str = ""


@dataclass
class Check:
    """One graded check: ``run()`` returns (fraction of max_score in [0, 1], feedback text).

    kind "unit" checks one exercise's function alone; "scene" runs the lesson with the student's
    functions installed. An exception counts as 0 with its message as the feedback.
    """
    name: str
    max_score: float
    run: Callable
    kind: str = "unit"
    exercises: list = field(default_factory=list)


def map_function(func, inputs, out_shapes=((),)):
    """Evaluate the Taichi function ``func`` on each row of the input arrays.

    inputs: NumPy arrays, one per argument, each row an argument — shape (N,) for scalars,
    (N, k) for vectors, (N, k, l) for matrices. out_shapes: the shape of each return value
    (() a scalar, (2,) a vec2, (2, 2) a mat2). Returns a list of NumPy arrays, one per value.
    Compiles one small kernel (so call it once per function with all the cases at once).
    """
    n = len(inputs[0])
    args = [_to_taichi(x) for x in inputs]
    outs = [_empty_like_shape(n, shape) for shape in out_shapes]
    single = len(out_shapes) == 1

    @ti.kernel
    def evaluate():
        for i in range(n):
            values = func(*[arg[i] for arg in ti.static(args)])
            if ti.static(single):
                outs[0][i] = values
            else:
                for k in ti.static(range(len(outs))):
                    outs[k][i] = values[k]

    evaluate()
    return [out.to_numpy().astype(np.float64) for out in outs]


def _to_taichi(x):
    x = np.asarray(x)
    field = ti.field(float, len(x)) if x.ndim == 1 else (
        ti.Vector.field(x.shape[1], float, len(x)) if x.ndim == 2 else ti.Matrix.field(x.shape[1], x.shape[2], float, len(x)))
    field.from_numpy(x.astype(np.float64 if ti.lang.impl.current_cfg().default_fp == ti.f64 else np.float32))
    return field


def _empty_like_shape(n, shape):
    return ti.field(float, n) if len(shape) == 0 else (
        ti.Vector.field(shape[0], float, n) if len(shape) == 1 else ti.Matrix.field(shape[0], shape[1], float, n))


def compare(name, got, want, rtol=1e-9, atol=1e-12):
    """(1 or 0, feedback): 1 when every row of ``got`` matches ``want`` to the tolerance. All or
    nothing, because the degenerate cases (g = 0, v = 0) let some wrong formulas pass."""
    got, want = np.asarray(got, dtype=np.float64), np.asarray(want, dtype=np.float64)
    if not np.all(np.isfinite(got)):
        bad = int(np.count_nonzero(~np.isfinite(got.reshape(len(got), -1)).all(axis=1)))
        return 0.0, f"{name}: {bad} of {len(got)} results are NaN or infinite"
    err = np.abs(got - want).reshape(len(got), -1).max(axis=1)
    tol = atol + rtol * np.abs(want).reshape(len(want), -1).max(axis=1)
    ok = err <= tol
    if ok.all():
        return 1.0, f"{name}: all {len(got)} cases match (largest error {err.max():.2e})"
    worst = int(np.argmax(err - tol))
    return 0.0, (f"{name}: {int((~ok).sum())} of {len(got)} cases are wrong; worst case "
                              f"#{worst}: got {np.round(got[worst], 6).tolist()}, expected "
                              f"{np.round(want[worst], 6).tolist()}")


def finite(values):
    return all(math.isfinite(v) for v in values)
