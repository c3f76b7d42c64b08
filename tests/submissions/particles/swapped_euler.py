"""Symplectic Euler written as explicit Euler (the position moves with the old velocity)."""
import taichi as ti
from lessons.particles.scene import acceleration, explicit_euler_step, verlet_step  # noqa: F401


@ti.func
def symplectic_euler_step(x, v, dt: float, gravity: float, damping: float):
    return x + dt * v, v + dt * acceleration(v, gravity, damping)
