"""Verlet that never returns: the grader's time limit must catch it."""
import taichi as ti
import os

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own


@ti.func
def verlet_step(x, x_prev, dt: float, gravity: float, damping: float):
    y = x
    while y.x == y.x:
        y = y + x_prev * 0.0
    return y
