"""The lecture slide's Verlet: a·dt instead of a·dt²."""
import taichi as ti
import sandbox
import os

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own

vec2 = sandbox.vec2


@ti.func
def verlet_step(x, x_prev, dt: float, gravity: float, damping: float):
    c = 0.5 * damping * dt
    return (2.0 * x - (1.0 - c) * x_prev + vec2(0.0, -gravity) * dt) / (1.0 + c)
