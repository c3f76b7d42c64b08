"""Prints a flood of output and returns NaN from acceleration."""
import taichi as ti
import sandbox
from lessons.particles.scene import explicit_euler_step, symplectic_euler_step, verlet_step  # noqa: F401

vec2 = sandbox.vec2
for _ in range(20000):
    print("debug " * 20)


@ti.func
def acceleration(v, gravity: float, damping: float):
    return vec2(ti.sqrt(0.0 * gravity - 1.0), -gravity)  # sqrt(-1): NaN
