"""Symplectic Euler whose position update forgot its dt: x' = x + v'."""
import taichi as ti
from lessons.springs.scene import spring_energy, spring_force, spring_stiffness  # noqa: F401


@ti.func
def symplectic_euler_step(x, v, a, dt: float):
    v_new = v + dt * a
    return x + v_new, v_new
