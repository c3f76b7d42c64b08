"""Where the balloons touch: a point inside another shell (even-odd crossings and the nearest edge),
the broad phase over the balloons' bounding circles, the ground, walls and plates, and the test
for a shell crossing itself. The forces themselves are formulas.py's contact_force and friction.
"""
import taichi as ti

import sandbox

from .formulas import contact_energy, contact_force, perp_clockwise

vec2 = sandbox.vec2

#: Most neighbours (balloons whose bounding circles overlap) a balloon's contact search holds:
#: round balloons of similar size that barely overlap have at most about six.
NEIGHBOUR_CAPACITY = 24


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
