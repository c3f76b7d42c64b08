"""Verlet that never returns: the grader's time limit must catch it."""
import taichi as ti
from lessons.particles.scene import acceleration, explicit_euler_step, symplectic_euler_step  # noqa: F401


@ti.func
def verlet_step(x, x_prev, dt: float, gravity: float, damping: float):
    y = x
    while y.x == y.x:
        y = y + x_prev * 0.0
    return y
