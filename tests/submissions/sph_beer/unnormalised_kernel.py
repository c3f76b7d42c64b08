"""A poly6 kernel without its normalisation 4/(π h⁸): the shape is right, the density is not."""
import taichi as ti

from lessons.sph_beer.kernels import poly6_gradient, spiky_gradient, tait_pressure  # noqa: F401
from lessons.sph_beer.solvers import pressure_acceleration  # noqa: F401


@ti.func
def poly6(r2: float, h: float):
    w = 0.0
    if r2 < h * h:
        w = (h * h - r2) ** 3
    return w
