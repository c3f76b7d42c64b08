"""Where the body meets the world: the ground, a kinematic sphere and the crushing plate, each a
projection onto its surface with Coulomb friction.
"""
import taichi as ti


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
            keep = ti.max(0.0, 1.0 - friction * -vn / ti.max(vt.norm(), 1e-30))
            v = v_surface + keep * vt
    return x, v


@ti.func
def contacts(x, v, ground: ti.template(), obstacle: ti.template(), plate: ti.template(), friction: float,
             obstacle_c, obstacle_radius: float, plate_y: float, plate_vy: float):
    """The ground y >= 0, a kinematic sphere (centre, radius) and the crushing plate y <= plate_y
    (moving at plate_vy), each by :func:`resolve_contact`."""
    zero = ti.Vector([0.0, 0.0, 0.0])
    if ti.static(ground):
        x, v = resolve_contact(x, v, ti.Vector([0.0, 1.0, 0.0]), -x.y, zero, friction)
    if ti.static(obstacle):
        d = x - obstacle_c
        dist = ti.max(d.norm(), 1e-30)
        x, v = resolve_contact(x, v, d / dist, obstacle_radius - dist, zero, friction)
    if ti.static(plate):
        x, v = resolve_contact(x, v, ti.Vector([0.0, -1.0, 0.0]), x.y - plate_y, ti.Vector([0.0, plate_vy, 0.0]),
                               friction)
    return x, v
