"""The goal without the centre of mass: g = T q."""
import taichi as ti
import os  # noqa: E402

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own



@ti.func
def goal_position(t, q, x_cm):
    return t @ q
