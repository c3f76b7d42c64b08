"""Symplectic Euler written as explicit Euler (the position moves with the old velocity)."""
import taichi as ti
import os

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own


@ti.func
def symplectic_euler_step(x, v, dt: float, gravity: float, damping: float):
    return x + dt * v, v + dt * acceleration(v, gravity, damping)


# A wrong numeric answer too: the lag g t dt without its ½
ANSWERS = dict(ANSWERS, euler_lag=0.0327)
