"""The pressure model's formulas, one ``@ti.func`` each: the shell's springs, the gas (shoelace
area, P = nRT / A, the push on each point, the gas energy) and the penalty contacts with Coulomb
friction. The kernels (kernels.py) only loop over balloons and points and call these.
"""
import taichi as ti

import sandbox

vec2 = sandbox.vec2


@ti.func
def perp_clockwise(a):
    """a rotated by -90°: (a_y, -a_x). For an edge e of a counter-clockwise ring, perp_clockwise(e) = L n."""
    return vec2(a.y, -a.x)


@ti.func
def shoelace_term(a, b):
    """One edge's share of the shoelace area A = ½ Σ (x_i y_{i+1} - x_{i+1} y_i)."""
    return 0.5 * (a.x * b.y - b.x * a.y)


@ti.func
def spring_force(xi, xj, vi, vj, rest: float, k_s: float, k_d: float):
    """Force on i from the spring to j: f = -(k_s (|d| - r) + k_d (v_i - v_j)·d̂) d̂, d = x_i - x_j
    (the lecture's f = -k_s (|d| - r) d/|d| plus damping along the spring)."""
    d = xi - xj
    length = d.norm()
    u = d / ti.max(length, 1e-12)
    return -(k_s * (length - rest) + k_d * (vi - vj).dot(u)) * u


@ti.func
def spring_energy(xi, xj, rest: float, k_s: float):
    """E = ½ k_s (|x_i - x_j| - r)²."""
    stretch = (xi - xj).norm() - rest
    return 0.5 * k_s * stretch * stretch


@ti.func
def gas_pressure(nRT: float, area: float, area_floor: float):
    """Ideal gas at constant temperature: P = nRT / A (2D: N/m), A held above a floor."""
    return nRT / ti.max(area, area_floor)


@ti.func
def pressure_force(pressure: float, x_prev, x_next):
    """Point i's share of its two edges' forces P L n (half of each): ½ P perp_clockwise(x_{i+1} - x_{i-1}).
    It equals nRT ∇_i ln A = -∇_i E_gas: the gas pushes along the gradient of the area."""
    return 0.5 * pressure * perp_clockwise(x_next - x_prev)


@ti.func
def pressure_energy(nRT: float, area: float, rest_area: float, area_floor: float):
    """Isothermal gas: E = -nRT ln(A / A_0) = nRT ln(A_0 / A), the work done on the gas since it
    had the rest area A_0."""
    return nRT * ti.log(rest_area / ti.max(area, area_floor))


@ti.func
def friction_force(normal_force: float, v_t, mu: float, m: float, dt: float):
    """Coulomb friction against the tangential slip v_t: |f| <= μ f_n, and never more than half
    of what stops the slip within one step (m |v_t| / (2 dt)), so it cannot reverse it."""
    speed = v_t.norm()
    f = vec2(0.0, 0.0)
    if speed > 0.0:
        f = -ti.min(mu * normal_force, 0.5 * m * speed / dt) * v_t / speed
    return f


@ti.func
def contact_force(depth: float, normal, v_rel, k_c: float, c_n: float, mu: float, m: float, dt: float):
    """Penalty contact of a point that is ``depth`` inside a surface with outward normal n, moving
    at v_rel relative to it: f_n = max(k_c depth - c_n v_rel·n, 0) along n, plus friction."""
    v_n = v_rel.dot(normal)
    f_n = ti.max(k_c * depth - c_n * v_n, 0.0)
    return f_n * normal + friction_force(f_n, v_rel - v_n * normal, mu, m, dt)


@ti.func
def contact_energy(depth: float, k_c: float):
    """E = ½ k_c depth² (only where depth > 0)."""
    d = ti.max(depth, 0.0)
    return 0.5 * k_c * d * d


@ti.func
def drag_force(x, v, target, m: float, dt: float):
    """The mouse pulls with a spring k = m / (10 dt²) and half-critical damping √(k m): firm, and
    stable at any dt since dt √(k/m) = 0.32 (symplectic Euler needs dt ω < 2)."""
    k = 0.1 * m / (dt * dt)
    return k * (target - x) - ti.sqrt(k * m) * v
