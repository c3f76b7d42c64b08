"""Hooke's spring as on the lecture's first slide, without the damping along the spring."""
import taichi as ti
from lessons.pressure.scene import gas_pressure, pressure_force, shoelace_term  # noqa: F401


@ti.func
def spring_force(xi, xj, vi, vj, rest: float, k_s: float, k_d: float):
    d = xi - xj
    length = d.norm()
    return -k_s * (length - rest) * d / ti.max(length, 1e-12)
