"""The ragdoll's formulas (Jakobsen 2001), each a ``@ti.func`` whose docstring states its
equation: Verlet integration, the distance and angle constraints, the contacts with the surfaces
and between bodies, and what is measured. solver.py loops over particles and constraints with
them; contacts.py over the contacts between bodies."""
import math

import taichi as ti

import sandbox

vec2 = sandbox.vec2
vec3 = sandbox.vec3

NO_CONTACT = -1.0  # the depth of a contact that does not touch


# -- formulas: integration ------------------------------------------------------------------------
@ti.func
def verlet_step(x, x_prev, dt: float, gravity: float, damping: float):
    """Position Verlet with velocity damping: x' = (2 - c) x - (1 - c) x* + a dt², c = damping·dt,
    a = (0, -g). (The slide's `acceleration*dt` drops a dt: position Verlet needs dt².)"""
    c = damping * dt
    return (2.0 - c) * x - (1.0 - c) * x_prev + vec2(0.0, -gravity) * dt * dt


@ti.func
def rescaled_previous(x, x_prev, factor: float):
    """x* ← x - f (x - x*): the Verlet velocity (x - x*)/dt kept when dt becomes dt/f (f < 1
    splits a substep into 1/f, f > 1 joins them back)."""
    return x - factor * (x - x_prev)


# -- formulas: constraints ------------------------------------------------------------------------
@ti.func
def stick_correction(x1, x2, w1: float, w2: float, d_min: float, d_max: float):
    """Jakobsen's stick with inverse masses w: d = x2 - x1, L = |d|, L* = clamp(L, d_min, d_max),
    diff = (L - L*) / (L (w1 + w2)),  Δx1 = +w1 diff d,  Δx2 = -w2 diff d.
    One projection gives |x2 - x1| = L* exactly, and m1 Δx1 + m2 Δx2 = 0 (the mass-weighted
    centroid stays). Zero corrections when the distance is inside [d_min, d_max]."""
    d = x2 - x1
    length = d.norm()
    target = ti.math.clamp(length, d_min, d_max)
    dx1, dx2 = vec2(0.0, 0.0), vec2(0.0, 0.0)
    if length != target and length > 0.0 and w1 + w2 > 0.0:
        diff = (length - target) / (length * (w1 + w2))
        dx1, dx2 = w1 * diff * d, -w2 * diff * d
    return dx1, dx2


@ti.func
def chain_angle(xi, xj, xk):
    """θ at j of the chain i–j–k: the counter-clockwise angle from u = xi - xj to w = xk - xj,
    θ = atan2(u × w, u · w) in [0, 2π); a straight chain has θ = π."""
    u, w = xi - xj, xk - xj
    theta = ti.atan2(u.x * w.y - u.y * w.x, u.dot(w))
    if theta < 0.0:
        theta += 2.0 * math.pi
    return theta


@ti.func
def perp_ccw(u):
    """u⊥ = u rotated by +90° (counter-clockwise): (-u_y, u_x)."""
    return vec2(-u.y, u.x)


@ti.func
def angle_in_range(u, w, cone):
    """θ within [θ_min, θ_max] without an atan2: with the range's centre θ_c and half-width h,
    cos(θ - θ_c) >= cos h, i.e. (u·w) cos θ_c + (u × w) sin θ_c >= cos h |u| |w|.
    cone = (cos θ_c, sin θ_c, cos h), from model.angle_cone."""
    return u.dot(w) * cone[0] + (u.x * w.y - u.y * w.x) * cone[1] >= cone[2] * ti.sqrt(u.dot(u) * w.dot(w))


@ti.func
def angle_correction(xi, xj, xk, wi: float, wj: float, wk: float, theta_min: float, theta_max: float,
                     cone):
    """Keep θ (chain_angle) in [θ_min, θ_max] by moving all three points:
    C = θ - clamp(θ, θ_min, θ_max), gradients g_i = -u⊥/|u|², g_k = w⊥/|w|², g_j = -(g_i + g_k),
    λ = C / Σ w_p |g_p|²,  Δx_p = -λ w_p g_p.
    Σ g_p = 0, so Σ m_p Δx_p = 0: momentum is preserved, as the lecture asks (and, θ being
    rotation-invariant, angular momentum too). First order in C: iterations finish the job.
    Zero corrections when θ is inside the range."""
    u, w = xi - xj, xk - xj
    dxi, dxj, dxk = vec2(0.0, 0.0), vec2(0.0, 0.0), vec2(0.0, 0.0)
    uu, ww = u.dot(u), w.dot(w)
    if uu > 0.0 and ww > 0.0 and not angle_in_range(u, w, cone):
        theta = chain_angle(xi, xj, xk)
        c = theta - ti.math.clamp(theta, theta_min, theta_max)
        gi = -perp_ccw(u) / uu
        gk = perp_ccw(w) / ww
        gj = -(gi + gk)
        norm = wi * gi.dot(gi) + wj * gj.dot(gj) + wk * gk.dot(gk)
        if c != 0.0 and norm > 0.0:
            lam = c / norm
            dxi, dxj, dxk = -lam * wi * gi, -lam * wj * gj, -lam * wk * gk
    return dxi, dxj, dxk


# -- formulas: collisions -------------------------------------------------------------------------
@ti.func
def half_plane_contact(p, r: float, normal, offset: float):
    """The solid n·x <= offset, n its outward normal: depth = r - (n·p - offset) of a disc
    (centre p, radius r)."""
    return normal, r - (normal.dot(p) - offset)


@ti.func
def step_contact(p, r: float, edge: float, top: float):
    """One step of the stairs, as the solid quadrant {x <= edge, y <= top} (the steps above it
    cover its left side). Returns the outward normal and the depth of the disc inside: through the
    nearer face when the centre is inside, else r - distance to the nearest point of the solid."""
    normal, depth = vec2(0.0, 1.0), NO_CONTACT
    if p.x - r >= edge or p.y - r >= top:
        pass  # clear of its bounding box: the common case, decided without a square root
    elif p.x <= edge and p.y <= top:
        if edge - p.x < top - p.y:
            normal, depth = vec2(1.0, 0.0), edge - p.x + r
        else:
            depth = top - p.y + r
    else:
        gap = p - vec2(ti.min(p.x, edge), ti.min(p.y, top))
        dist = gap.norm()
        depth = r - dist
        if dist > 0.0:
            normal = gap / dist
    return normal, depth


@ti.func
def circle_contact(p, r: float, centre, big_r: float):
    """A solid disc (centre c, radius R): depth = R + r - |p - c|, normal (p - c)/|p - c|."""
    gap = p - centre
    dist = gap.norm()
    normal = vec2(0.0, 1.0)
    if dist > 0.0:
        normal = gap / dist
    return normal, big_r + r - dist


@ti.func
def contact_response(p, p_prev, normal, depth: float, friction: float):
    """Projection: p += depth·n. Friction: the tangential displacement of the substep,
    t = (p - p*) - ((p - p*)·n) n, shrinks by μ·depth, and stops when it is smaller (static
    friction) — Coulomb's |Δx_t| <= μ |Δx_n| on position corrections."""
    if depth > 0.0:
        p += depth * normal
        moved = p - p_prev
        t = moved - moved.dot(normal) * normal
        t_len = t.norm()
        if t_len <= friction * depth:
            p -= t
        else:
            p -= t * (friction * depth / t_len)
    return p


@ti.func
def step_range(p, n_steps: int, left: float, step_depth: float):
    """The steps a disc over x = p.x can touch (step k spans x up to left + (k+1)·depth):
    k - 1 .. k + 1, clipped to the stairs."""
    k = ti.math.clamp(int(ti.floor((p.x - left) / step_depth)), 0, n_steps)
    return ti.max(k - 1, 0), ti.min(k + 2, n_steps)




# -- formulas: contacts between bodies -------------------------------------------------------------
@ti.func
def contact_correction(xi, xj, wi: float, wj: float, reach: float):
    """Particle i's half of the contact between discs of different bodies: a stick that only
    pushes, d_min = reach = s (r_i + r_j), no d_max. With d = x_i - x_j, L = |d|,
    C = L - reach < 0 (touching),  Δx_i = w_i (reach - L) / (L (w_i + w_j)) d.
    Particle j computes Δx_j = w_j (reach - L) / (L (w_i + w_j)) (-d) from the same L, so
    m_i Δx_i + m_j Δx_j = 0 and one projection leaves them exactly reach apart. Zero when they do
    not touch, when they coincide (no direction) or when both are immovable."""
    d = xi - xj
    length = d.norm()
    dx = vec2(0.0, 0.0)
    if length < reach and length > 0.0 and wi + wj > 0.0:
        dx = wi * ((reach - length) / (length * (wi + wj))) * d
    return dx


@ti.func
def in_contact(xi, xj, reach: float):
    """Do two discs touch: |x_i - x_j|² < reach² (the test of contact_correction, without the root)."""
    d = xi - xj
    return d.dot(d) < reach * reach



# -- formulas: what is measured ----------------------------------------------------------------------
@ti.func
def verlet_velocity(x, x_prev, dt: float):
    """v = (x - x*) / dt: Verlet's implicit velocity."""
    return (x - x_prev) / dt


@ti.func
def stick_rel_error(x1, x2, rest: float, d_min: float, d_max: float):
    """|L - clamp(L, d_min, d_max)| / rest: |L - rest| / rest for a rigid stick."""
    length = (x2 - x1).norm()
    return ti.abs(length - ti.math.clamp(length, d_min, d_max)) / rest


@ti.func
def angle_violation(xi, xj, xk, theta_min: float, theta_max: float):
    """|θ - clamp(θ, θ_min, θ_max)|: radians outside the allowed range."""
    theta = chain_angle(xi, xj, xk)
    return ti.abs(theta - ti.math.clamp(theta, theta_min, theta_max))

