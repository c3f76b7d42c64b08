"""The gas pulls instead of pushing: perp of the edge taken the wrong way round."""
import taichi as ti
from lessons.pressure.scene import gas_pressure, perp, shoelace_term, spring_force  # noqa: F401


@ti.func
def pressure_force(pressure: float, x_prev, x_next):
    return 0.5 * pressure * perp(x_prev - x_next)
