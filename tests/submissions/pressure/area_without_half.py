"""The shoelace formula without its ½: the gas sees twice the area, so half the pressure."""
import taichi as ti
import os  # noqa: E402

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own


@ti.func
def shoelace_term(a, b):
    return a.x * b.y - b.x * a.y
