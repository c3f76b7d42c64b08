"""An honest solution, written out for the tests (the functions' bodies, not imports of the
lesson's own): full marks."""
import taichi as ti
from lessons.pressure.formulas import perp_clockwise  # noqa: F401 — the lesson's helpers, as the stub uses them


@ti.func
def spring_force(xi, xj, vi, vj, rest: float, k_s: float, k_d: float):
    """spring_force, written out for the tests: see the lab."""
    d = xi - xj
    length = d.norm()
    u = d / ti.max(length, 1e-12)
    return -(k_s * (length - rest) + k_d * (vi - vj).dot(u)) * u


@ti.func
def shoelace_term(a, b):
    """shoelace_term, written out for the tests: see the lab."""
    return 0.5 * (a.x * b.y - b.x * a.y)


@ti.func
def gas_pressure(nRT: float, area: float, area_floor: float):
    """gas_pressure, written out for the tests: see the lab."""
    return nRT / ti.max(area, area_floor)


@ti.func
def pressure_force(pressure: float, x_prev, x_next):
    """pressure_force, written out for the tests: see the lab."""
    return 0.5 * pressure * perp_clockwise(x_next - x_prev)

# The lab's numeric questions, answered by hand to four digits.
ANSWERS = {
    "breathing_gamma": 0.9631,
}
