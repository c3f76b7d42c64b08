"""The pressure force with its sign flipped: pressure pulls neighbours together."""
import taichi as ti

from lessons.sph_beer.kernels import poly6, poly6_gradient, spiky_gradient, tait_pressure, wendland_c2_gradient  # noqa: F401


@ti.func
def pressure_acceleration(m: float, q_i: float, q_j: float, r, h: float):
    return m * (q_i + q_j) * wendland_c2_gradient(r, h)
