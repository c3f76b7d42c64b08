"""The lesson's own functions: full marks."""
from lessons.pressure.scene import gas_pressure, pressure_force, shoelace_term, spring_force  # noqa: F401
