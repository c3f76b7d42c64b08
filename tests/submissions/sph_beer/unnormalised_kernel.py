"""A poly6 kernel without its normalisation 4/(π h⁸): the shape is right, the density is not."""
import taichi as ti
import os  # noqa: E402

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own



@ti.func
def poly6(r2: float, h: float):
    w = 0.0
    if r2 < h * h:
        w = (h * h - r2) ** 3
    return w
