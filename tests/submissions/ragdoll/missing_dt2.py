"""The slide's Verlet copied as written: acceleration*dt where position Verlet needs dt²."""
import taichi as ti

import sandbox
import os  # noqa: E402

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own

vec2 = sandbox.vec2


@ti.func
def verlet_step(x, x_prev, dt: float, gravity: float, damping: float):
    c = damping * dt
    return (2.0 - c) * x - (1.0 - c) * x_prev + vec2(0.0, -gravity) * dt


# A wrong numeric answer too: the energy's factor per second for the velocity's
ANSWERS = dict(ANSWERS, velocity_factor_per_second=0.3677)
