"""Where the body meets the world: the ground, a round obstacle and the crushing plate, each a
projection onto its surface with Coulomb friction.
"""
import taichi as ti

import sandbox

vec2 = sandbox.vec2


@ti.func
def resolve_contact(x, v, n, depth: float, v_surface, friction: float):
    """Push a vertex ``depth`` > 0 inside a surface of outward normal n back onto it; its velocity
    relative to the surface loses its inward normal part v_n and, by Coulomb friction, at most
    μ |v_n| of its tangential part (never reversing it)."""
    if depth > 0.0:
        x += depth * n
        vr = v - v_surface
        vn = vr.dot(n)
        if vn < 0.0:
            vt = vr - vn * n
            vt_len = vt.norm()
            keep = ti.max(0.0, 1.0 - friction * -vn / ti.max(vt_len, 1e-30))
            v = v_surface + keep * vt
    return x, v


@ti.func
def contacts(x, v, ground: ti.template(), obstacle: ti.template(), plate: ti.template(), friction: float,
             obstacle_x: float, obstacle_y: float, obstacle_radius: float, plate_y: float, plate_vy: float):
    """The ground y >= 0, a round obstacle (centre, radius) and the crushing plate y <= plate_y
    (moving at plate_vy), each by :func:`resolve_contact`."""
    if ti.static(ground):
        x, v = resolve_contact(x, v, vec2(0.0, 1.0), -x.y, vec2(0.0), friction)
    if ti.static(obstacle):
        d = x - vec2(obstacle_x, obstacle_y)
        dist = ti.max(d.norm(), 1e-30)
        x, v = resolve_contact(x, v, d / dist, obstacle_radius - dist, vec2(0.0), friction)
    if ti.static(plate):
        x, v = resolve_contact(x, v, vec2(0.0, -1.0), x.y - plate_y, vec2(0.0, plate_vy), friction)
    return x, v
