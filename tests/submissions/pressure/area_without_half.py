"""The shoelace formula without its ½: the gas sees twice the area, so half the pressure."""
import taichi as ti
from lessons.pressure.scene import gas_pressure, pressure_force, spring_force  # noqa: F401


@ti.func
def shoelace_term(a, b):
    return a.x * b.y - b.x * a.y
