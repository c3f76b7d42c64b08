"""Prints a flood of output and returns NaN from acceleration."""
import taichi as ti
import sandbox
import os

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own

vec2 = sandbox.vec2
for _ in range(20000):
    print("debug " * 20)


@ti.func
def acceleration(v, gravity: float, damping: float):
    return vec2(ti.sqrt(0.0 * gravity - 1.0), -gravity)  # sqrt(-1): NaN
