"""Müller's poly6 copied from a 3D paper: 315/(64π h⁹) in place of the 2D 4/(π h⁸)."""
import math

import taichi as ti

from lessons.sph_beer.kernels import poly6_gradient, spiky_gradient, tait_pressure  # noqa: F401
from lessons.sph_beer.solvers import pressure_acceleration  # noqa: F401


@ti.func
def poly6(r2: float, h: float):
    w = 0.0
    if r2 < h * h:
        w = 315.0 / (64.0 * math.pi * h ** 9) * (h * h - r2) ** 3
    return w
