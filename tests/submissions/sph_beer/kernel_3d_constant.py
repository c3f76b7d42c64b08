"""Müller's poly6 copied from a 3D paper: 315/(64π h⁹) in place of the 2D 4/(π h⁸)."""
import math

import taichi as ti
import os  # noqa: E402

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own



@ti.func
def poly6(r2: float, h: float):
    w = 0.0
    if r2 < h * h:
        w = 315.0 / (64.0 * math.pi * h ** 9) * (h * h - r2) ** 3
    return w
