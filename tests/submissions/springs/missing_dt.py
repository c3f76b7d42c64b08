"""Symplectic Euler whose position update forgot its dt: x' = x + v'."""
import taichi as ti
import os  # noqa: E402

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own


@ti.func
def symplectic_euler_step(x, v, a, dt: float):
    v_new = v + dt * a
    return x + v_new, v_new
