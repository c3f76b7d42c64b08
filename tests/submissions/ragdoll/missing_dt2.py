"""The slide's Verlet copied as written: acceleration*dt where position Verlet needs dt²."""
import taichi as ti

import sandbox
from lessons.ragdoll.scene import angle_correction, contact_response, stick_correction, sticks_in_parallel  # noqa: F401

vec2 = sandbox.vec2


@ti.func
def verlet_step(x, x_prev, dt: float, gravity: float, damping: float):
    c = damping * dt
    return (2.0 - c) * x - (1.0 - c) * x_prev + vec2(0.0, -gravity) * dt
