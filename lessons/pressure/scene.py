"""The pressure model (Matyka & Ollila 2003): a closed mass-spring shell with an ideal gas inside —
water balloons and cells.

Each balloon is a ring of N point masses joined by springs (and optionally bend springs between
every second point). The gas inside obeys P = nRT / A, A the enclosed area by the shoelace formula;
each edge of length L and outward normal n is pushed by P L n, half to each end. Balloons touch the
ground, the walls, two moving plates and each other (shell points against shell edges) through
penalty springs with Coulomb friction. Integrator: symplectic Euler (see README.md).

Every force is gathered per point — each point sums its own two edges' spring and pressure forces
and its contacts, and the edges a point of another balloon presses on gather that push back from a
per-point contact record — so no float is ever added atomically into the state: runs are
bit-identical across thread counts.
"""
import math
import types

import numpy as np
import taichi as ti

import sandbox
from sandbox import Param
from sandbox.mechanics import potential_energy

vec2 = sandbox.vec2

#: The gas pressure never uses an area below this fraction of the rest area: P stays finite even if
#: a shell were crushed flat or turned inside out (the crush preset shows it never needs to act).
AREA_FLOOR = 1e-6
#: Most neighbours (balloons whose bounding circles overlap) a balloon's contact search holds:
#: round balloons of similar size that barely overlap have at most about six.
NEIGHBOUR_CAPACITY = 24


# -- formulas -----------------------------------------------------------------------------------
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


@ti.func
def polygon_contact(x: ti.template(), base: int, n_points: int, p):
    """Is p inside the ring x[base : base + N] (even-odd crossings of the ray to +x), and where is
    the nearest point of the ring: returns (inside, depth, edge start k, t on the edge, outward
    normal of that edge)."""
    inside = False
    best = 1e30
    edge, t_best = -1, 0.0
    normal = vec2(0.0, 0.0)
    for j in range(n_points):
        a = x[base + j]
        b = x[base + (j + 1) % n_points]
        if (a.y > p.y) != (b.y > p.y):
            cross_x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y)
            if cross_x > p.x:
                inside = not inside
        e = b - a
        t = ti.math.clamp((p - a).dot(e) / ti.max(e.dot(e), 1e-30), 0.0, 1.0)
        dist = (p - a - t * e).norm()
        if dist < best:
            best, edge, t_best = dist, base + j, t
            normal = perp_clockwise(e) / ti.max(e.norm(), 1e-30)
    return inside, best, edge, t_best, normal


@ti.func
def segments_cross(a, b, c, d):
    """Do the segments ab and cd properly cross (each one's ends strictly on both sides of the
    other's line)?"""
    d1 = (b - a).cross(c - a)
    d2 = (b - a).cross(d - a)
    d3 = (d - c).cross(a - c)
    d4 = (d - c).cross(b - c)
    return d1 * d2 < 0.0 and d3 * d4 < 0.0


@ti.func
def wall_contacts(xi, vi, k_c: float, c_n: float, mu: float, m: float, dt: float,
                  ground: ti.template(), walls: ti.template(), plates: ti.template(),
                  half_width: float, plate_low: float, plate_high: float, plate_speed: float):
    """The sum of the contact forces of the ground (y = 0), the walls (x = ±w/2) and the plates
    (y = plate_low moving up at plate_speed, y = plate_high moving down), and their energy."""
    f = vec2(0.0, 0.0)
    e = 0.0
    if ti.static(ground):
        if xi.y < 0.0:
            f += contact_force(-xi.y, vec2(0.0, 1.0), vi, k_c, c_n, mu, m, dt)
        e += contact_energy(-xi.y, k_c)
    if ti.static(walls):
        if xi.x < -half_width:
            f += contact_force(-half_width - xi.x, vec2(1.0, 0.0), vi, k_c, c_n, mu, m, dt)
        if xi.x > half_width:
            f += contact_force(xi.x - half_width, vec2(-1.0, 0.0), vi, k_c, c_n, mu, m, dt)
        e += contact_energy(-half_width - xi.x, k_c) + contact_energy(xi.x - half_width, k_c)
    if ti.static(plates):
        if xi.y < plate_low:
            f += contact_force(plate_low - xi.y, vec2(0.0, 1.0), vi - vec2(0.0, plate_speed), k_c, c_n, mu, m, dt)
        if xi.y > plate_high:
            f += contact_force(xi.y - plate_high, vec2(0.0, -1.0), vi + vec2(0.0, plate_speed), k_c, c_n, mu, m, dt)
        e += contact_energy(plate_low - xi.y, k_c) + contact_energy(xi.y - plate_high, k_c)
    return f, e


# -- kernels ------------------------------------------------------------------------------------
# A kernel launch costs tens of microseconds (more with every argument), so one substep is one
# launch of up to four passes, each needing the whole previous one done: the balloons' shapes, their
# neighbour lists, the contacts between balloons, the forces and the step. The coefficients travel
# in one table with a row per substep of the frame (written once per frame), not as two dozen
# scalar arguments.
COEFFICIENTS = ("dt", "mass", "gravity", "nRT", "area_floor", "rest_area", "rest", "rest_bend",
                "k_s", "k_d", "k_bend", "k_contact", "contact_damping", "friction", "half_width",
                "plate_low", "plate_high", "plate_speed", "drag_x", "drag_y")
C = types.SimpleNamespace(**{name: k for k, name in enumerate(COEFFICIENTS)})


@ti.func
def shell_shape(x: ti.template(), base: int, n_points: int):
    """A balloon's area A (shoelace), centroid c and reach r = max |x_j - c| (its bounding circle)."""
    a = 0.0
    c = vec2(0.0, 0.0)
    for j in range(n_points):
        a += shoelace_term(x[base + j], x[base + (j + 1) % n_points])
        c += x[base + j]
    c /= n_points
    r = 0.0
    for j in range(n_points):
        r = ti.max(r, (x[base + j] - c).norm())
    return a, c, r


@ti.func
def circles_overlap(centre: ti.template(), reach: ti.template(), b: int, c: int):
    """Do the bounding circles of balloons b and c overlap: |c_b - c_c| <= r_b + r_c?"""
    d = centre[c] - centre[b]
    r = reach[b] + reach[c]
    return d.dot(d) <= r * r


@ti.func
def deepest_contact(x: ti.template(), centre: ti.template(), reach: ti.template(),
                    neighbours: ti.template(), i: int, n_points: int):
    """The deepest other shell that point i is inside: (depth, nearest edge k or -1, t on it,
    the edge's outward normal). Only the neighbours of i's balloon whose bounding circles hold
    the point are tested."""
    b = i // n_points
    xi = x[i]
    deepest, edge, t_edge = 0.0, -1, 0.0
    normal = vec2(0.0, 0.0)
    for q in range(ti.min(neighbours[b, 0], neighbours.shape[1] - 1)):
        c = neighbours[b, q + 1]
        d = xi - centre[c]
        if d.dot(d) <= reach[c] * reach[c]:
            inside, depth, k, t, n = polygon_contact(x, c * n_points, n_points, xi)
            if inside and depth > deepest:
                deepest, edge, t_edge, normal = depth, k, t, n
    return deepest, edge, t_edge, normal


@ti.func
def edge_end(k: int, n_points: int):
    """The point after k around its ring (the other end of edge k)."""
    return k - k % n_points + (k % n_points + 1) % n_points


@ti.kernel
def substep_kernel(x: ti.types.ndarray(), v: ti.types.ndarray(), x_out: ti.types.ndarray(),
                   v_out: ti.types.ndarray(), area: ti.types.ndarray(), centre: ti.types.ndarray(),
                   reach: ti.types.ndarray(), contact_edge: ti.types.ndarray(),
                   contact_t: ti.types.ndarray(), contact_depth: ti.types.ndarray(),
                   contact_push: ti.types.ndarray(), neighbours: ti.types.ndarray(),
                   coef: ti.types.ndarray(), s: int, drag_index: int,
                   bend: ti.template(), balloon_contacts: ti.template(), ground: ti.template(),
                   walls: ti.template(), plates: ti.template()):
    """One symplectic Euler step from (x, v) into (x_out, v_out) with the coefficients of row s:
    gather f_i per point, then v' = v + dt f/m, x' = x + dt v'."""
    for b in area:
        n_points = x.shape[0] // area.shape[0]
        area[b], centre[b], reach[b] = shell_shape(x, b * n_points, n_points)
    if ti.static(balloon_contacts):
        # neighbours[b] = (count, the balloons whose bounding circles overlap b's, in order).
        for b in area:
            count = 0
            for c in range(area.shape[0]):
                if c != b and circles_overlap(centre, reach, b, c):
                    if count < neighbours.shape[1] - 1:
                        neighbours[b, count + 1] = c
                    count += 1
            neighbours[b, 0] = count
        for i in contact_edge:
            n_points = x.shape[0] // area.shape[0]
            depth, edge, t, normal = deepest_contact(x, centre, reach, neighbours, i, n_points)
            push = vec2(0.0, 0.0)
            if edge >= 0:
                v_edge = (1.0 - t) * v[edge] + t * v[edge_end(edge, n_points)]
                push = contact_force(depth, normal, v[i] - v_edge, coef[s, C.k_contact],
                                     coef[s, C.contact_damping], coef[s, C.friction], coef[s, C.mass],
                                     coef[s, C.dt])
            contact_edge[i], contact_t[i], contact_depth[i], contact_push[i] = edge, t, depth, push
    for i in x:
        n_points = x.shape[0] // area.shape[0]
        dt, m, k_s, k_d = coef[s, C.dt], coef[s, C.mass], coef[s, C.k_s], coef[s, C.k_d]
        b, j = i // n_points, i % n_points
        base = b * n_points
        before, after = base + (j + n_points - 1) % n_points, base + (j + 1) % n_points
        xi, vi = x[i], v[i]
        f = vec2(0.0, -m * coef[s, C.gravity])
        f += spring_force(xi, x[before], vi, v[before], coef[s, C.rest], k_s, k_d)
        f += spring_force(xi, x[after], vi, v[after], coef[s, C.rest], k_s, k_d)
        if ti.static(bend):
            before2, after2 = base + (j + n_points - 2) % n_points, base + (j + 2) % n_points
            f += spring_force(xi, x[before2], vi, v[before2], coef[s, C.rest_bend], coef[s, C.k_bend], k_d)
            f += spring_force(xi, x[after2], vi, v[after2], coef[s, C.rest_bend], coef[s, C.k_bend], k_d)
        f += pressure_force(gas_pressure(coef[s, C.nRT], area[b], coef[s, C.area_floor]), x[before], x[after])
        wall_f, _ = wall_contacts(xi, vi, coef[s, C.k_contact], coef[s, C.contact_damping], coef[s, C.friction],
                                  m, dt, ground, walls, plates, coef[s, C.half_width], coef[s, C.plate_low],
                                  coef[s, C.plate_high], coef[s, C.plate_speed])
        f += wall_f
        if ti.static(balloon_contacts):
            f += contact_push[i]
            # The push back on this point's two edges, from the points of other balloons inside
            # this one (they can only be in balloons whose bounding circles overlap ours).
            for q in range(ti.min(neighbours[b, 0], neighbours.shape[1] - 1)):
                c = neighbours[b, q + 1]
                for k in range(c * n_points, (c + 1) * n_points):
                    if contact_edge[k] == i:
                        f -= (1.0 - contact_t[k]) * contact_push[k]
                    elif contact_edge[k] == before:
                        f -= contact_t[k] * contact_push[k]
        if i == drag_index:
            f += drag_force(xi, vi, vec2(coef[s, C.drag_x], coef[s, C.drag_y]), m, dt)
        v_next = vi + dt * f / m
        v_out[i] = v_next
        x_out[i] = xi + dt * v_next


@ti.kernel
def point_energies(x: ti.types.ndarray(), v: ti.types.ndarray(), area: ti.types.ndarray(),
                   contact_depth: ti.types.ndarray(), coef: ti.types.ndarray(), out: ti.types.ndarray(),
                   bend: ti.template(), balloon_contacts: ti.template(), ground: ti.template(),
                   walls: ti.template(), plates: ti.template()):
    """Per point, with the coefficients of row 0: potential, elastic (its edge to i+1, its bend
    spring to i+2, its contacts) and, on point 0 of each balloon, the balloon's gas energy.
    (Kinetic energy needs the synchronized velocity: see Pressure.synchronized_velocity.)"""
    for i in x:
        n_points = x.shape[0] // area.shape[0]
        b, j = i // n_points, i % n_points
        base = b * n_points
        xi = x[i]
        k_c = coef[0, C.k_contact]
        elastic = spring_energy(xi, x[base + (j + 1) % n_points], coef[0, C.rest], coef[0, C.k_s])
        if ti.static(bend):
            elastic += spring_energy(xi, x[base + (j + 2) % n_points], coef[0, C.rest_bend], coef[0, C.k_bend])
        _, wall_e = wall_contacts(xi, v[i], k_c, 0.0, 0.0, 1.0, 1.0, ground, walls, plates,
                                  coef[0, C.half_width], coef[0, C.plate_low], coef[0, C.plate_high], 0.0)
        elastic += wall_e
        if ti.static(balloon_contacts):
            elastic += contact_energy(contact_depth[i], k_c)
        out[i, 0] = potential_energy(coef[0, C.mass], xi, coef[0, C.gravity])
        out[i, 1] = elastic
        out[i, 2] = 0.0
        if j == 0:
            out[i, 2] = pressure_energy(coef[0, C.nRT], area[b], coef[0, C.rest_area], coef[0, C.area_floor])


@ti.kernel
def count_self_intersections(x: ti.types.ndarray(), out: ti.types.ndarray(), n_points: int):
    """Per edge (i, i+1): how many later, non-adjacent edges of the same shell it crosses."""
    for i in out:
        b, j = i // n_points, i % n_points
        base = b * n_points
        a, a2 = x[i], x[base + (j + 1) % n_points]
        count = 0
        for k in range(j + 2, n_points):
            if not (j == 0 and k == n_points - 1):
                if segments_cross(a, a2, x[base + k], x[base + (k + 1) % n_points]):
                    count += 1
        out[i] = count


# -- the equilibrium (README: "The free balloon") ------------------------------------------------
def regular_polygon_area(radius, n_points):
    """A = (N/2) R² sin(2π/N), the area of the regular N-gon of circumradius R."""
    return 0.5 * n_points * radius * radius * math.sin(2 * math.pi / n_points)


def equilibrium_radius(nRT, rest_radius, n_points, k_s, k_bend=0.0):
    """The radius where a free regular N-gon's springs balance its gas:
    R (R - R0) = nRT / (2 N K), K = k_s sin²(π/N) + k_bend sin²(2π/N), so
    R = R0/2 + √(R0²/4 + nRT / (2 N K))  (derived in README.md)."""
    stiffness = k_s * math.sin(math.pi / n_points) ** 2 + k_bend * math.sin(2 * math.pi / n_points) ** 2
    return 0.5 * rest_radius + math.sqrt(0.25 * rest_radius ** 2 + nRT / (2 * n_points * stiffness))


@sandbox.register("pressure")
class Pressure(sandbox.Scene):
    """Balloons: mass-spring shells filled with an ideal gas."""

    PARAMS = (
        Param("n_points", 64, "point masses per shell", low=3, high=100_000),
        Param("n_balloons", 1, "number of balloons", low=1, high=10_000),
        Param("radius", 0.25, "rest radius R0 of a shell: its springs' rest lengths are those of "
              "the regular N-gon of this radius", "m", low=0.0, high=100.0, low_open=True),
        Param("nRT", 5.0, "gas amount times temperature: P = nRT / A", "J", low=0.0, high=1e9,
              interactive=True),
        Param("k_s", 2000.0, "stiffness of each shell spring", "N/m", low=0.0, high=1e12,
              low_open=True, interactive=True),
        Param("k_d", 0.5, "damping of each spring along its length", "N s/m", low=0.0, high=1e9,
              interactive=True),
        Param("k_bend", 0.0, "stiffness of the bend springs between every second point (0: none)",
              "N/m", low=0.0, high=1e12),
        Param("mass", 0.005, "mass of each point", "kg", low=0.0, high=1e6, low_open=True),
        Param("dt", 1 / 1200, "seconds per substep", "s", low=0.0, high=0.1, low_open=True),
        Param("substeps", 20, "substeps per frame", low=1, high=100_000),
        Param("gravity", 9.81, "gravitational acceleration (downward)", "m/s²", low=0.0, high=1000.0,
              interactive=True),
        Param("k_contact", 2000.0, "penalty stiffness of every contact", "N/m", low=0.0, high=1e12,
              low_open=True),
        Param("contact_damping", 0.2, "damping of the normal contact velocity", "N s/m", low=0.0,
              high=1e9, interactive=True),
        Param("friction", 0.4, "Coulomb friction coefficient of the contacts", low=0.0, high=10.0,
              interactive=True),
        Param("ground", True, "contact with the ground y = 0"),
        Param("walls", False, "contact with walls at x = ±box_width/2"),
        Param("box_width", 3.0, "distance between the walls", "m", low=0.0, high=1e4, low_open=True),
        Param("balloon_contacts", True, "contacts between balloons (points against edges)"),
        Param("plates", False, "two horizontal plates that close on the balloon and open again"),
        Param("plate_gap", 0.2, "the gap the plates close to", "m", low=-100.0, high=100.0),
        Param("plate_speed", 0.5, "speed of each plate", "m/s", low=0.0, high=100.0, low_open=True),
        Param("plate_hold", 1.0, "seconds the plates stay closed before they open", "s", low=0.0,
              high=1e6),
        Param("inflate_time", 0.0, "seconds over which nRT ramps from inflate_from·nRT to nRT "
              "(0: no ramp)", "s", low=0.0, high=1e6),
        Param("inflate_from", 0.02, "fraction of nRT at the start of the ramp (> 1 deflates)",
              low=0.0, high=1e3),
        Param("start_inflated", True, "start at the equilibrium radius (else at the rest radius)"),
        Param("drop_height", 1.0, "height of the (lowest) balloon centre at the start", "m",
              low=-1e4, high=1e4),
    )
    PRESETS = {
        "default": {},
        "cell": dict(gravity=0.0, ground=False, plates=True, plate_gap=0.2, plate_speed=0.4,
                     plate_hold=0.5, k_bend=300.0, friction=0.2, drop_height=0.0),
        "inflate": dict(inflate_time=3.0, inflate_from=0.02, nRT=12.0, drop_height=0.3),
        "pile": dict(n_balloons=20, nRT=20.0, walls=True, box_width=2.4, drop_height=0.5, friction=0.3),
        "hard": dict(k_s=1e5, nRT=500.0, k_contact=1e5, dt=1 / 4000, substeps=67),
        "crush": dict(gravity=0.0, ground=False, plates=True, plate_gap=0.0, plate_speed=0.3,
                      plate_hold=1e6, drop_height=0.0),
    }
    PRESET_DOCS = {
        "default": "a water balloon dropped on the ground",
        "cell": "a cell with bend stiffness squeezed between two closing plates and released",
        "inflate": "nRT ramped up from 2% to 12 J over 3 s: the balloon blows up on the ground",
        "pile": "20 balloons dropped into a box",
        "hard": "very high pressure and stiffness at a large dt (dt·ω = 2.5 > 1.95): the guard stops it",
        "crush": "plates closing to a zero gap: the gas resists, the area stays positive",
    }
    METRICS = {
        "time": "simulated seconds",
        "energy.kinetic": "Σ m |v|²/2 (J)",
        "energy.potential": "Σ m g y (J)",
        "energy.elastic": "springs Σ k (|d| - r)²/2 plus contacts Σ k_contact depth²/2 (J)",
        "energy.pressure": "Σ_balloons nRT ln(A0 / A), the work done on the gas (J)",
        "energy.total": "kinetic + potential + elastic + pressure (J)",
        "momentum.x": "Σ m v_x (kg m/s)",
        "momentum.y": "Σ m v_y (kg m/s)",
        "area.rel_error": "max over balloons of |A / A_eq - 1|, A_eq the free equilibrium area for the current nRT",
        "area.min": "smallest enclosed area of any balloon (m²)",
        "shell.self_intersections": "crossing pairs of edges within a shell (a fold; 0 when healthy)",
        "contact.max_depth": "deepest point of any shell inside another shell (m; with balloon contacts)",
        "contact.overflow": "balloons with more overlapping neighbours than the contact search holds (must stay 0)",
    }
    grab_radius = 0.1

    # -- parameters and layout --------------------------------------------------------------
    def validate(self, p):
        if p.k_bend > 0 and p.n_points < 5:
            raise sandbox.ParamError(f"k_bend={p.k_bend:g} needs n_points >= 5 (bend springs join i and "
                                     f"i + 2), not n_points={p.n_points}")
        if p.walls and p.box_width < 2.3 * self.start_radius(p):
            raise sandbox.ParamError(f"box_width={p.box_width:g} m is too narrow for a balloon of radius "
                                     f"{self.start_radius(p):.3g} m; allowed: >= {2.3 * self.start_radius(p):.3g} m")
        if p.plates and p.plate_gap >= 2 * self.start_radius(p):
            raise sandbox.ParamError(f"plate_gap={p.plate_gap:g} m does not squeeze the balloon; allowed: "
                                     f"< its diameter {2 * self.start_radius(p):.3g} m")

    @staticmethod
    def start_radius(p):
        nRT0 = p.nRT * (p.inflate_from if p.inflate_time > 0 else 1.0)
        return equilibrium_radius(nRT0, p.radius, p.n_points, p.k_s, p.k_bend) if p.start_inflated else p.radius

    def gas_amount(self, t):
        """nRT at time t: the ramp nRT (f0 + (1 - f0) min(t / T, 1)), or nRT without one."""
        p = self.p
        if p.inflate_time <= 0:
            return p.nRT
        return p.nRT * (p.inflate_from + (1.0 - p.inflate_from) * min(t / p.inflate_time, 1.0))

    def plate_schedule(self, t):
        """(gap, closing speed of each plate) at time t: close from the balloon's diameter to
        plate_gap at plate_speed, hold for plate_hold, open again to the diameter."""
        p = self.p
        open_gap = 2 * self.start_radius(p)
        travel = (open_gap - p.plate_gap) / (2 * p.plate_speed)
        if t < travel:
            return open_gap - 2 * p.plate_speed * t, p.plate_speed
        if t < travel + p.plate_hold:
            return p.plate_gap, 0.0
        if t < 2 * travel + p.plate_hold:
            return p.plate_gap + 2 * p.plate_speed * (t - travel - p.plate_hold), -p.plate_speed
        return open_gap, 0.0

    def centres(self):
        """Balloon centres: one at (0, drop_height), or rows across the box from drop_height up,
        jittered sideways by the seeded generator."""
        p = self.p
        b = p.n_balloons
        spacing = 2.3 * self.start_radius(p)
        cols = max(1, int(p.box_width // spacing)) if p.walls else max(1, math.ceil(math.sqrt(b)))
        k = np.arange(b)
        row, col = k // cols, k % cols
        x = (col - 0.5 * (cols - 1)) * spacing
        if b > 1:
            rng = np.random.default_rng(sandbox.settings()["seed"])
            x = x + rng.uniform(-0.1, 0.1, b) * self.start_radius(p)
        return np.stack([x, p.drop_height + row * spacing], axis=1)

    @property
    def view(self):
        p = self.p
        r = self.start_radius(p)
        if p.walls:
            w = p.box_width / 2
            top = self.centres()[:, 1].max() + 1.5 * r
            return (-w - 0.1, -0.1, w + 0.1, max(top, p.box_width))
        if p.ground:
            bottom, top = -0.1, max(p.drop_height + 1.5 * r, 2.5 * r)
        else:
            bottom, top = p.drop_height - 1.6 * r, p.drop_height + 1.6 * r
        half = 0.5 * (top - bottom)
        if p.plates:  # a balloon pressed flat is up to π R long
            half = max(half, 1.8 * r)
        return (-half, bottom, half, bottom + 2 * half)

    @property
    def energy_growth(self):
        # Plates, the inflate ramp and the mouse do work on the balloons: no bound while they can.
        return None if (self.p.plates or self.p.inflate_time > 0 or self.drag_index >= 0) else 0.5

    def energy_scale(self):
        return max(self._energy_magnitude, 1e-12)

    def stability_limit(self):
        """Symplectic Euler on a mode ẍ = -ω² x - γ ẋ is stable for dt ω <= √(4 - 2 γ dt), γ = 4 k_d / m
        per kind of spring. A quick first test bounds the stiffest shell mode by Gershgorin,
        ω² <= (4 (k_s + k_bend) + P + k_contact)/m (each point has two springs of each kind, the gas
        couples it to its neighbours by P/2 each, a contact with the ground, a wall or a plate adds
        k_contact), P the highest gas pressure of the run before the last frame measured: nRT over
        the smallest area of the frames before it (held above the kernels' floor). Where that bound
        holds, so does the limit. Where it does not, and the guard checks the energy (so that an
        accepted frame has not blown up), the verdict is the Lanczos estimate λ of ω_max² for the
        shell and its gas at the last frame the guard accepted (:meth:`omega_max`), or where that
        holds ω_max² <= λ + k_contact/m (Weyl): what a contact, touching now or on landing, can add."""
        p = self.p
        z, bound = self.gershgorin(self.smallest_area_before)
        if z <= bound or self._shell_omega is None or self.energy_growth is None:
            return sandbox.guard.Limit(z, bound, "Gershgorin bound, ω² <= (4 (k_s + k_bend) + P + k_contact)/m",
                                       name="dt·ω")
        needs = f"symplectic Euler needs dt·ω_max <= √(4 - 2γ dt); Gershgorin's bound: dt·ω <= {z:.3g}"
        z_shell = p.dt * self._shell_omega
        where = f"of the shell and its gas at frame {self._shell_omega_frame}"
        if z_shell > bound:
            return sandbox.guard.Limit(z_shell, bound, f"Lanczos estimate {where}", needs=needs)
        contact = p.k_contact / p.mass if (p.ground or p.walls or p.plates or self.contacts_on) else 0.0
        return sandbox.guard.Limit(p.dt * math.sqrt(self._shell_omega ** 2 + contact), bound,
                                   f"ω_max² <= λ + k_contact/m, λ the Lanczos estimate {where}, k_contact/m what a "
                                   "contact adds", needs=needs)

    def accepted(self):
        """After a frame the guard let through: where Gershgorin's test fails, estimate ω_max of the
        shell and gas again (warm-started) every 10 frames, or sooner where the pressure in the bound
        has moved by 1%, so that a verdict has an estimate of a recent accepted state."""
        if self.energy_growth is None:  # only finiteness is checked: an accepted state may have blown up
            return
        z, bound = self.gershgorin(self.smallest_area)
        stale = self._shell_omega is None or self.frame - self._shell_omega_frame >= 10 \
            or abs(z / self._shell_omega_z - 1) > 0.01  # the gas pressure has moved since
        if z > bound and stale:
            self._shell_omega, self._shell_omega_frame, self._shell_omega_z = self.omega_max(), self.frame, z

    def gershgorin(self, area):
        """(dt·ω, √(4 - 2γ dt)): Gershgorin's bound on dt·ω_max at the gas pressure nRT/area (area held
        above the kernels' floor), and symplectic Euler's limit with the springs' damping γ."""
        p = self.p
        pressure = self.gas_amount(self.time) / max(area, AREA_FLOOR * self.rest_area)
        omega = math.sqrt((4 * (p.k_s + p.k_bend) + pressure + p.k_contact) / p.mass)
        gamma = 4 * p.k_d * (1 + (p.k_bend > 0)) / p.mass
        return omega * p.dt, math.sqrt(max(4 - 2 * gamma * p.dt, 0.0))

    def state_changed(self, rebase_energy=True):
        super().state_changed(rebase_energy)
        if rebase_energy:
            self._shell_omega = None
            self.accepted()

    def omega_max(self):
        """ω_max = √λ_max(M⁻¹K) of the shells and their gas at the current state, K = -∂f/∂x of
        the spring and gas forces: a Lanczos estimate (from below, warm-started from the last
        estimate's vector), each product K u a central difference of the lesson's own step without
        contacts, f(x ± εu) at zero velocity (so that no damping enters)."""
        n, fl = self.p.n_points * self.p.n_balloons, sandbox.runtime.np_float()
        x0 = self.x.to_numpy().astype(np.float64)
        eps = self.rest * (1e-6 if fl == np.float64 else 1e-3)
        self.write_coefficients(self.time)
        still, x, v = (self.array(name, n, "vec2") if not hasattr(self, "_probe") else self._probe[k]
                       for k, name in enumerate(("probe_v0", "probe_x", "probe_v")))
        self._probe = (still, x, v)

        def acceleration(y):  # f(y, 0)/m, through one step from v = 0: v' = dt f/m
            x.from_numpy(y.astype(fl))
            substep_kernel(x, still, self.x_new, v, self.area, self.centre, self.reach, self.crossings, self.area,
                           self.area, self.x_new, self.energy_terms, self.coefficients, 0, -1, self.p.k_bend > 0,
                           False, False, False, False)
            return v.to_numpy().astype(np.float64) / self.p.dt

        def apply(u):
            step = eps / max(float(np.abs(u).max()), 1e-300)
            return (acceleration(x0 - step * u) - acceleration(x0 + step * u)) / (2 * step)

        lam, self._omega_vector = sandbox.guard.lanczos_top(apply, np.full(n, self.p.mass), self._omega_vector,
                                                            steps=40 if self._omega_vector is None else 20)
        return math.sqrt(max(lam, 0.0))

    # -- allocation and state ------------------------------------------------------------------
    @property
    def contacts_on(self):
        return self.p.balloon_contacts and self.p.n_balloons > 1

    def build(self):
        p = self.p
        n = p.n_points * p.n_balloons
        self.x = self.array("x", n, "vec2")
        self.v = self.array("v", n, "vec2")
        self.x_new = self.array("x_new", n, "vec2")
        self.v_new = self.array("v_new", n, "vec2")
        self.area = self.array("area", p.n_balloons)
        self.centre = self.array("centre", p.n_balloons, "vec2")
        self.reach = self.array("reach", p.n_balloons)
        if self.contacts_on:
            self.contact_edge = self.array("contact_edge", n, "int")
            self.contact_t = self.array("contact_t", n)
            self.contact_depth = self.array("contact_depth", n)
            self.contact_push = self.array("contact_push", n, "vec2")
            capacity = min(p.n_balloons - 1, NEIGHBOUR_CAPACITY)
            self.neighbours = self.array("neighbours", (p.n_balloons, 1 + capacity), "int")
        self.coefficients = self.array("coefficients", (p.substeps, len(COEFFICIENTS)))
        self.energy_terms = self.array("energy_terms", (n, 3))
        self.crossings = self.array("crossings", n, "int")
        r = p.radius
        self.rest = 2 * r * math.sin(math.pi / p.n_points)
        self.rest_bend = 2 * r * math.sin(2 * math.pi / p.n_points)
        self.rest_area = regular_polygon_area(r, p.n_points)

    def initial_conditions(self):
        """Positions and velocities: counter-clockwise regular N-gons at rest."""
        p = self.p
        angle = 2 * np.pi * np.arange(p.n_points) / p.n_points
        ring = self.start_radius(p) * np.stack([np.cos(angle), np.sin(angle)], axis=1)
        x = (self.centres()[:, None, :] + ring[None, :, :]).reshape(-1, 2)
        return x, np.zeros_like(x)

    def initialize(self):
        x, v = (a.astype(sandbox.runtime.np_float()) for a in self.initial_conditions())
        self.x.from_numpy(x)
        self.v.from_numpy(v)
        self._energy_magnitude = None
        self.smallest_area = regular_polygon_area(self.start_radius(self.p), self.p.n_points)
        self.smallest_area_before = self.smallest_area
        self._omega_vector = None

    def surfaces(self, t):
        """(plate_low, plate_high, plate_speed) at time t (zeros without plates)."""
        if not self.p.plates:
            return 0.0, 0.0, 0.0
        gap, speed = self.plate_schedule(t)
        c = self.p.drop_height
        return c - 0.5 * gap, c + 0.5 * gap, speed

    def write_coefficients(self, t0):
        """The coefficient table of the frame starting at t0: row s holds the parameters (the
        interactive ones as they are now) and the gas and plates at t0 + s dt."""
        p = self.p
        rows = []
        for s in range(p.substeps):
            t = t0 + s * p.dt
            low, high, speed = self.surfaces(t)
            values = dict(dt=p.dt, mass=p.mass, gravity=p.gravity, nRT=self.gas_amount(t),
                          area_floor=AREA_FLOOR * self.rest_area, rest_area=self.rest_area,
                          rest=self.rest, rest_bend=self.rest_bend, k_s=p.k_s, k_d=p.k_d,
                          k_bend=p.k_bend, k_contact=p.k_contact, contact_damping=p.contact_damping,
                          friction=p.friction, half_width=p.box_width / 2, plate_low=low,
                          plate_high=high, plate_speed=speed, drag_x=float(self.drag_target[0]),
                          drag_y=float(self.drag_target[1]))
            rows.append([values[name] for name in COEFFICIENTS])
        self.coefficients.from_numpy(np.array(rows, dtype=sandbox.runtime.np_float()))

    def step_into(self, s, x_out, v_out):
        """One symplectic Euler step of the state with coefficient row s, into x_out, v_out."""
        p = self.p
        if self.contacts_on:
            contacts = (self.contact_edge, self.contact_t, self.contact_depth, self.contact_push, self.neighbours)
        else:  # stand-ins of the same kinds: the kernel compiled without contacts never reads them
            contacts = (self.crossings, self.area, self.area, self.x, self.energy_terms)
        substep_kernel(self.x, self.v, x_out, v_out, self.area, self.centre, self.reach, *contacts,
                       self.coefficients, s, self.drag_index, p.k_bend > 0, self.contacts_on,
                       p.ground, p.walls, p.plates)

    def advance(self):
        self.write_coefficients(self.time)
        for s in range(self.p.substeps):
            self.step_into(s, self.x_new, self.v_new)
            self.x, self.x_new = self.x_new, self.x
            self.v, self.v_new = self.v_new, self.v
        return self.p.substeps * self.p.dt

    # -- metrics, state, drawing ---------------------------------------------------------------
    def synchronized_velocity(self):
        """The velocity at the time of the positions. Symplectic Euler is leapfrog: the v that moved
        the points to x_n is v at t_n - dt/2, so v(t_n) = v + (dt/2) f(x_n)/m = (v + v')/2 with v'
        the next step's velocity (computed here into scratch, the state is left alone). With it the
        measured energy error is O(dt²) and bounded; with v itself, free fall alone would show a
        drift of g² dt t / 2 per kilogram. The step also brings areas and contacts up to date."""
        self.write_coefficients(self.time)
        self.step_into(0, self.x_new, self.v_new)
        return 0.5 * (self.v.to_numpy().astype(np.float64) + self.v_new.to_numpy().astype(np.float64))

    def measure(self):
        p = self.p
        v = self.synchronized_velocity()
        nRT = self.gas_amount(self.time)
        depth = self.contact_depth if self.contacts_on else self.area  # a stand-in, never read
        point_energies(self.x, self.v, self.area, depth, self.coefficients, self.energy_terms,
                       p.k_bend > 0, self.contacts_on, p.ground, p.walls, p.plates)
        count_self_intersections(self.x, self.crossings, p.n_points)
        potential, elastic, gas = self.energy_terms.to_numpy().astype(np.float64).sum(axis=0)
        kinetic = 0.5 * p.mass * float((v * v).sum())  # E_k = Σ m |v|² / 2
        area = self.area.to_numpy().astype(np.float64)
        self.smallest_area_before = self.smallest_area  # what stability_limit judges this frame by
        if np.isfinite(area).any():
            self.smallest_area = min(self.smallest_area, float(np.nanmin(area)))
        r_eq = equilibrium_radius(nRT, p.radius, p.n_points, p.k_s, p.k_bend)
        out = {
            "energy.kinetic": kinetic, "energy.potential": potential, "energy.elastic": elastic,
            "energy.pressure": gas, "energy.total": kinetic + potential + elastic + gas,
            "momentum.x": p.mass * v[:, 0].sum(), "momentum.y": p.mass * v[:, 1].sum(),
            "area.rel_error": float(np.abs(area / regular_polygon_area(r_eq, p.n_points) - 1).max()),
            "area.min": float(area.min()),
            "shell.self_intersections": float(self.crossings.to_numpy().sum()),
        }
        if self.contacts_on:
            out["contact.max_depth"] = float(self.contact_depth.to_numpy().max())
            capacity = self.neighbours.shape[1] - 1
            out["contact.overflow"] = float(np.count_nonzero(self.neighbours.to_numpy()[:, 0] > capacity))
        if self._energy_magnitude is None:
            self._energy_magnitude = abs(kinetic) + abs(potential) + abs(elastic) + abs(gas) + nRT * p.n_balloons
        return out

    def state(self):
        return {"x": self.x.to_numpy(), "v": self.v.to_numpy()}

    def draw(self, canvas):
        p = self.p
        canvas.clear((0.96, 0.96, 0.94))
        x0, y0, x1, y1 = self.view
        if p.ground:
            canvas.polygon(np.array([[x0 - 1, y0 - 1], [x1 + 1, y0 - 1], [x1 + 1, 0.0], [x0 - 1, 0.0]]),
                           (0.55, 0.5, 0.45))
        if p.walls:
            w = p.box_width / 2
            canvas.lines(np.array([[-w, 0.0], [w, 0.0]]), np.array([[-w, y1], [w, y1]]), 0.02, (0.3, 0.3, 0.3))
        if p.plates:
            low, high, _ = self.surfaces(self.time)
            slab = 0.1 * (y1 - y0)
            for a, b in ((low - slab, low), (high, high + slab)):
                canvas.polygon(np.array([[x0 - 1, a], [x1 + 1, a], [x1 + 1, b], [x0 - 1, b]]), (0.45, 0.45, 0.5))
        x = self.x.to_numpy()
        n, b = p.n_points, p.n_balloons
        starts = np.arange(b, dtype=np.int32) * n
        hue = np.linspace(0.0, 1.0, b, endpoint=False)[:, None]
        colors = 0.55 + 0.35 * np.cos(2 * np.pi * (hue + np.array([[0.0, 1 / 3, 2 / 3]])))
        canvas.polygons(x, starts, np.full(b, n, dtype=np.int32), colors)
        ring = np.arange(n * b).reshape(b, n)
        edges = np.stack([ring, np.roll(ring, -1, axis=1)], axis=2).reshape(-1, 2).astype(np.int32)
        canvas.segments(x, edges, 0.008, (0.15, 0.2, 0.35))
