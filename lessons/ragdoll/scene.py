"""Ragdoll animation: point masses, distance and angle constraints, Verlet integration and
collision detection by projection — the lecture's constraint system (Jakobsen 2001).

Per substep (UpdateParticles, UpdateSticks, UpdateForces of the slides):
  1. position Verlet moves every particle:        verlet_step
  2. ``iterations`` times: distance constraints    stick_correction
                           angle constraints       angle_correction
                           collisions              collide
     either "in parallel" as the lecture asks — every constraint proposes candidates from the
     same old positions and each point moves to the mean of its candidates (Jacobi) — or one
     constraint after the other (Gauss–Seidel, the variant the lecture warns about).

  3. with several bodies (body_contacts): the particles of different bodies push each other
     apart — a uniform grid, hashed, built each substep; each particle lists its partners by
     gathering from four cells; ``contact_passes`` Jacobi passes with split masses project
     them:                                         contact_correction
     Where bodies close in fast, each substep of the frame is split into parts short enough that
     no pair closes in by more than half the smallest reach in one: contact_parts, rescaled_previous

Where bodies do not touch (one body, or body_contacts off) the outermost loop of the kernel runs
over bodies in parallel and each body does all its substeps inside: one kernel launch per frame.
Where they do, each substep is a launch: the bodies in parallel, then the grid, the search and
the contact passes over all particles. Every update is in a fixed order and nothing is scattered
with atomics — the results are bit-identical for any number of threads.
"""
import math

import numpy as np
import taichi as ti

import sandbox
from sandbox import Param, ParamError
from sandbox.mechanics import kinetic_energy, potential_energy

from . import model

vec2 = sandbox.vec2
vec3 = sandbox.vec3

SOLVERS = ("jacobi", "gauss_seidel")
BODIES = ("ragdoll", "rope")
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
def perp(u):
    """u rotated by +90°: (-u_y, u_x)."""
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
        gi = -perp(u) / uu
        gk = perp(w) / ww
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


@ti.func
def collide(p, p_prev, r: float, friction: float, ground: ti.template(), walls: ti.template(),
            obstacles: ti.template(), circles: ti.template(), half_width: float,
            n_steps: int, step_depth: float, step_height: float):
    """Project a particle out of the stairs, the obstacles, the walls and the ground, in that
    order (the ground last, so nothing ends below it), with friction at each contact."""
    left = -half_width
    k0, k1 = step_range(p, n_steps, left, step_depth)
    for k in range(k0, k1):
        normal, depth = step_contact(p, r, left + (k + 1) * step_depth, (n_steps - k) * step_height)
        p = contact_response(p, p_prev, normal, depth, friction)
    if ti.static(obstacles):
        for c in range(circles.shape[0]):
            o = circles[c]
            normal, depth = circle_contact(p, r, vec2(o[0], o[1]), o[2])
            p = contact_response(p, p_prev, normal, depth, friction)
    if ti.static(walls):
        normal, depth = half_plane_contact(p, r, vec2(1.0, 0.0), -half_width)
        p = contact_response(p, p_prev, normal, depth, friction)
        normal, depth = half_plane_contact(p, r, vec2(-1.0, 0.0), -half_width)
        p = contact_response(p, p_prev, normal, depth, friction)
    if ti.static(ground):
        normal, depth = half_plane_contact(p, r, vec2(0.0, 1.0), 0.0)
        p = contact_response(p, p_prev, normal, depth, friction)
    return p


@ti.func
def penetration(p, r: float, ground: ti.template(), walls: ti.template(), obstacles: ti.template(),
                circles: ti.template(), half_width: float, n_steps: int, step_depth: float,
                step_height: float):
    """How deep the disc (p, r) is inside the deepest surface, max(0, max depth)."""
    deepest = 0.0
    left = -half_width
    k0, k1 = step_range(p, n_steps, left, step_depth)
    for k in range(k0, k1):
        _, depth = step_contact(p, r, left + (k + 1) * step_depth, (n_steps - k) * step_height)
        deepest = ti.max(deepest, depth)
    if ti.static(obstacles):
        for c in range(circles.shape[0]):
            o = circles[c]
            _, depth = circle_contact(p, r, vec2(o[0], o[1]), o[2])
            deepest = ti.max(deepest, depth)
    if ti.static(walls):
        deepest = ti.max(deepest, r - (p.x + half_width), r - (half_width - p.x))
    if ti.static(ground):
        deepest = ti.max(deepest, r - p.y)
    return deepest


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


@ti.func
def grid_cell(p, cell: float):
    """Where p sits in the uniform grid of spacing h: its cell c = (⌊p_x / h⌋, ⌊p_y / h⌋) and the
    lower-left cell of the 2 × 2 block around it, a = (⌊p_x / h - 1/2⌋, ⌊p_y / h - 1/2⌋). The
    block covers the square p ± h/2, so with h >= 2 · the largest reach every disc that touches
    the one at p has its centre in one of the block's four cells. Returned as (c_x, c_y, a_x, a_y)."""
    return ti.Vector([int(ti.floor(p.x / cell)), int(ti.floor(p.y / cell)),
                      int(ti.floor(p.x / cell - 0.5)), int(ti.floor(p.y / cell - 0.5))], dt=ti.i32)


@ti.func
def cell_bucket(c, mask: int):
    """Spatial hashing (Teschner et al. 2003): bucket = (c_x · 73856093 xor c_y · 19349663) mod T,
    T = mask + 1 a power of two, in unsigned arithmetic (wraps, never overflows). The grid needs no
    bounds; cells that share a bucket are told apart by their coordinates."""
    h = (ti.cast(c.x, ti.u32) * ti.u32(73856093)) ^ (ti.cast(c.y, ti.u32) * ti.u32(19349663))
    return ti.cast(h & ti.cast(mask, ti.u32), ti.i32)


@ti.func
def in_block(gi, gj):
    """Is j's cell in i's 2 × 2 block and i's in j's (g = grid_cell's (c, a)): 0 <= c_j - a_i <= 1
    and 0 <= c_i - a_j <= 1 on both axes. Both hold for discs that touch where the grid was built;
    asking both makes the search symmetric — j is i's partner exactly when i is j's."""
    return (0 <= gj[0] - gi[2] <= 1 and 0 <= gj[1] - gi[3] <= 1 and 0 <= gi[0] - gj[2] <= 1
            and 0 <= gi[1] - gj[3] <= 1)


@ti.func
def block_buckets(g, mask: int):
    """The buckets of the four cells of the block a .. a + (1, 1), each bucket once (-1 for a
    repeat: two cells can hash to the same bucket, whose particles must not be visited twice)."""
    out = ti.Vector([0] * 4, dt=ti.i32)
    for k in ti.static(range(4)):
        out[k] = cell_bucket(ti.Vector([g[2] + k % 2, g[3] + k // 2], dt=ti.i32), mask)
        for m in ti.static(range(k)):
            if out[m] == out[k]:
                out[k] = -1
    return out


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


# -- the phases of a substep, for the particles, joints and chains of one body ----------------------
@ti.func
def inverse_mass(w: ti.template(), i, drag_index):
    """w_i, or 0 for the particle the mouse holds (the constraints may not move it)."""
    return 0.0 if i == drag_index else w[i]


@ti.func
def update_particles(x: ti.template(), x_prev: ti.template(), w: ti.template(), p0, p1, dt, gravity,
                     damping, drag_index, drag_to, steps_left):
    """UpdateParticles: Verlet for the free particles; the pinned stay, and the one the mouse holds
    moves along the straight line to the mouse, x += (x_mouse - x) / n with n the substeps left in
    the frame (this one included): equal steps, the mouse reached at the frame's last substep."""
    for i in range(p0, p1):
        x_new = verlet_step(x[i], x_prev[i], dt, gravity, damping)
        if i == drag_index:
            x_new = x[i] + (drag_to - x[i]) / steps_left
        if w[i] == 0.0:
            x_new = x[i]
        x_prev[i] = x[i]
        x[i] = x_new


@ti.func
def sticks_in_sequence(x: ti.template(), w: ti.template(), sticks: ti.template(), limits: ti.template(),
                       s0, s1, drag_index):
    """Gauss–Seidel: project the joints one after the other, each seeing the ones before."""
    for s in range(s0, s1):
        i, j = sticks[s, 0], sticks[s, 1]
        dxi, dxj = stick_correction(x[i], x[j], inverse_mass(w, i, drag_index), inverse_mass(w, j, drag_index),
                                    limits[s, 0], limits[s, 1])
        x[i], x[j] = x[i] + dxi, x[j] + dxj


@ti.func
def chains_in_sequence(x: ti.template(), w: ti.template(), chains: ti.template(), limits: ti.template(),
                       c0, c1, drag_index):
    """Gauss–Seidel for the angle constraints."""
    for c in range(c0, c1):
        i, j, k = chains[c, 0], chains[c, 1], chains[c, 2]
        dxi, dxj, dxk = angle_correction(
            x[i], x[j], x[k], inverse_mass(w, i, drag_index), inverse_mass(w, j, drag_index),
            inverse_mass(w, k, drag_index), limits[c, 0], limits[c, 1],
            vec3(limits[c, 2], limits[c, 3], limits[c, 4]))
        x[i], x[j], x[k] = x[i] + dxi, x[j] + dxj, x[k] + dxk


@ti.func
def stick_violated(x: ti.template(), sticks: ti.template(), limits: ti.template(), s):
    """Is joint s outside [d_min, d_max] (the test of stick_correction)?"""
    length = (x[sticks[s, 1]] - x[sticks[s, 0]]).norm()
    return length != ti.math.clamp(length, limits[s, 0], limits[s, 1])


@ti.func
def chain_violated(x: ti.template(), chains: ti.template(), limits: ti.template(), c):
    """Is chain c's angle outside its range (the test of angle_correction)?"""
    u, w = x[chains[c, 0]] - x[chains[c, 1]], x[chains[c, 2]] - x[chains[c, 1]]
    return not angle_in_range(u, w, vec3(limits[c, 2], limits[c, 3], limits[c, 4]))


@ti.func
def count_candidates(p0, p1, inc_start: ti.template(), inc: ti.template(), active: ti.template(),
                     share: ti.template()):
    """K_i: how many of the constraints that name particle i are violated (propose a candidate)."""
    for i in range(p0, p1):
        count = 0
        for e in range(inc_start[i], inc_start[i + 1]):
            count += active[inc[e, 0]]
        share[i] = count


@ti.func
def split_inverse_mass(w: ti.template(), i, drag_index, share: ti.template()):
    """K_i w_i: each of the K_i constraints that move particle i projects with a K_i-th of its mass
    (mass splitting), so that the mean of the candidates keeps Σ m x exactly."""
    return ti.max(share[i], 1) * inverse_mass(w, i, drag_index)


@ti.func
def move_to_mean(x: ti.template(), p0, p1, inc_start: ti.template(), inc: ti.template(),
                 delta: ti.template(), share: ti.template()):
    """The lecture's parallel update: each x_i ← the mean of its K_i candidates x_i + Δx_c,
    x_i += Σ_c Δx_c / K_i, gathered through its incidence list in a fixed order. The split masses
    give Σ_i (m_i / K_i) Δx_ic = 0 for every constraint c, so Σ m x does not change."""
    for i in range(p0, p1):
        if share[i] > 0:
            total = vec2(0.0, 0.0)
            for e in range(inc_start[i], inc_start[i + 1]):
                total += delta[inc[e, 0], inc[e, 1]]
            x[i] = x[i] + total / share[i]


@ti.func
def sticks_in_parallel(x: ti.template(), w: ti.template(), sticks: ti.template(), limits: ti.template(),
                       s0, s1, p0, p1, inc_start: ti.template(), inc: ti.template(), delta: ti.template(),
                       active: ti.template(), share: ti.template(), drag_index):
    """Jacobi: every violated joint proposes candidates for its points from the same positions,
    then each point moves to the mean of its candidates."""
    for s in range(s0, s1):
        active[s] = ti.cast(stick_violated(x, sticks, limits, s), int)
    count_candidates(p0, p1, inc_start, inc, active, share)
    for s in range(s0, s1):
        i, j = sticks[s, 0], sticks[s, 1]
        delta[s, 0], delta[s, 1] = vec2(0.0, 0.0), vec2(0.0, 0.0)
        if active[s]:
            delta[s, 0], delta[s, 1] = stick_correction(
                x[i], x[j], split_inverse_mass(w, i, drag_index, share),
                split_inverse_mass(w, j, drag_index, share), limits[s, 0], limits[s, 1])
    move_to_mean(x, p0, p1, inc_start, inc, delta, share)


@ti.func
def chains_in_parallel(x: ti.template(), w: ti.template(), chains: ti.template(), limits: ti.template(),
                       c0, c1, p0, p1, inc_start: ti.template(), inc: ti.template(), delta: ti.template(),
                       active: ti.template(), share: ti.template(), drag_index):
    """Jacobi for the angle constraints."""
    for c in range(c0, c1):
        active[c] = ti.cast(chain_violated(x, chains, limits, c), int)
    count_candidates(p0, p1, inc_start, inc, active, share)
    for c in range(c0, c1):
        i, j, k = chains[c, 0], chains[c, 1], chains[c, 2]
        delta[c, 0], delta[c, 1], delta[c, 2] = vec2(0.0, 0.0), vec2(0.0, 0.0), vec2(0.0, 0.0)
        if active[c]:
            delta[c, 0], delta[c, 1], delta[c, 2] = angle_correction(
                x[i], x[j], x[k], split_inverse_mass(w, i, drag_index, share),
                split_inverse_mass(w, j, drag_index, share), split_inverse_mass(w, k, drag_index, share),
                limits[c, 0], limits[c, 1], vec3(limits[c, 2], limits[c, 3], limits[c, 4]))
    move_to_mean(x, p0, p1, inc_start, inc, delta, share)


# -- the phases of a substep, for the contacts between bodies ---------------------------------------
MEASURE, LIST = 0, 1     # what contacts_of does with each contact it finds
MOST_PARTNERS = 32       # partners a particle's list holds in a substep (18 seen in the crowd's pile)


@ti.func
def build_grid(x: ti.template(), cell_of: ti.template(), bucket_start: ti.template(),
               bucket_items: ti.template(), cell, mask):
    """Counting sort of the particles by the bucket of their cell, run serially so that every
    bucket's list comes out the same, in particle order, for any number of threads: count each
    bucket's particles, turn the counts into the buckets' ends by a prefix sum, then place the
    particles from the last one down, each at its bucket's end minus one. That leaves bucket t's
    particles at bucket_items[bucket_start[t] .. bucket_start[t + 1] - 1]."""
    n = x.shape[0]
    for t in range(mask + 2):
        bucket_start[t] = 0
    for i in range(n):
        g = grid_cell(x[i], cell)
        cell_of[i] = g
        bucket_start[cell_bucket(ti.Vector([g[0], g[1]], dt=ti.i32), mask)] += 1
    end = 0
    for t in range(mask + 1):
        end += bucket_start[t]
        bucket_start[t] = end
    bucket_start[mask + 1] = n
    for k in range(n):
        i = n - 1 - k
        g = cell_of[i]
        t = cell_bucket(ti.Vector([g[0], g[1]], dt=ti.i32), mask)
        bucket_start[t] -= 1
        bucket_items[bucket_start[t]] = i


@ti.func
def contacts_of(i, x: ti.template(), radius: ti.template(), body_start: ti.template(), body_of: ti.template(),
                cell_of: ti.template(), bucket_start: ti.template(), bucket_items: ti.template(),
                listing: ti.template(), scale, mask, mode: ti.template()):
    """The grid search: particle i's contacts with the particles of other bodies, gathered from
    the four cells of its block in a fixed order. Returns their number and their deepest overlap
    max (reach - L); with mode LIST it also writes them, the first listing.shape[1] - 1 of them,
    to listing[i, 1:] and their number to listing[i, 0]. (Nested ifs: Taichi's ``and`` evaluates
    both sides, and each test reads more of j than the one before.)"""
    count, deepest = 0, 0.0
    gi, xi, ri = cell_of[i], x[i], radius[i]
    p0, p1 = body_start[body_of[i]], body_start[body_of[i] + 1]      # i's body: particles p0 .. p1 - 1
    buckets = block_buckets(gi, mask)
    for k in ti.static(range(4)):
        t = buckets[k]
        if t >= 0:
            for e in range(bucket_start[t], bucket_start[t + 1]):
                j = bucket_items[e]
                if j < p0 or j >= p1:
                    reach = scale * (ri + radius[j])
                    if in_contact(xi, x[j], reach):
                        if in_block(gi, cell_of[j]):
                            if ti.static(mode == MEASURE):
                                deepest = ti.max(deepest, reach - (xi - x[j]).norm())
                            if ti.static(mode == LIST):
                                if count + 1 < listing.shape[1]:
                                    listing[i, count + 1] = j
                            count += 1
    if ti.static(mode == LIST):
        listing[i, 0] = count
    return count, deepest


@ti.func
def listed_contacts(i, x: ti.template(), w: ti.template(), radius: ti.template(), partners: ti.template(),
                    share: ti.template(), scale, drag_index, push: ti.template()):
    """A Jacobi pass over the substep's contacts, which the grid search listed: of particle i's
    listed partners, those it still touches — K_i of them — or (push) the sum of its corrections
    Σ_c Δx_ic with split inverse masses K w, the K of both ends counted before. A pair is
    skipped where either end has more partners than its list holds, so that i uses j exactly
    when j uses i."""
    count, total = 0, vec2(0.0, 0.0)
    if partners[i, 0] < partners.shape[1]:
        for c in range(partners[i, 0]):
            j = partners[i, c + 1]
            reach = scale * (radius[i] + radius[j])
            if partners[j, 0] < partners.shape[1] and in_contact(x[i], x[j], reach):
                count += 1
                if ti.static(push):
                    total += contact_correction(x[i], x[j], split_inverse_mass(w, i, drag_index, share),
                                                split_inverse_mass(w, j, drag_index, share), reach)
    return count, total


@ti.func
def body_substep(b, x: ti.template(), x_prev: ti.template(), w: ti.template(), radius: ti.template(),
                 body_start: ti.template(), sticks: ti.template(), stick_limits: ti.template(),
                 stick_start: ti.template(), stick_inc_start: ti.template(), stick_inc: ti.template(),
                 stick_delta: ti.template(), stick_active: ti.template(), share: ti.template(),
                 chains: ti.template(), chain_limits: ti.template(), chain_start: ti.template(),
                 chain_inc_start: ti.template(), chain_inc: ti.template(), chain_delta: ti.template(),
                 chain_active: ti.template(), circles: ti.template(), gauss_seidel: ti.template(),
                 angles: ti.template(), ground: ti.template(), walls: ti.template(), obstacles: ti.template(),
                 iterations, dt, gravity, damping, friction, half_width, n_steps, step_depth, step_height,
                 drag_index, drag_to, steps_left):
    """One substep of body b: UpdateParticles, then ``iterations`` times UpdateSticks (distance,
    then angle constraints) and the collisions with the surfaces."""
    p0, p1 = body_start[b], body_start[b + 1]
    s0, s1 = stick_start[b], stick_start[b + 1]
    update_particles(x, x_prev, w, p0, p1, dt, gravity, damping, drag_index, drag_to, steps_left)
    for _ in range(iterations):
        if ti.static(gauss_seidel):
            sticks_in_sequence(x, w, sticks, stick_limits, s0, s1, drag_index)
            if ti.static(angles):
                chains_in_sequence(x, w, chains, chain_limits, chain_start[b], chain_start[b + 1], drag_index)
        else:
            sticks_in_parallel(x, w, sticks, stick_limits, s0, s1, p0, p1, stick_inc_start, stick_inc,
                               stick_delta, stick_active, share, drag_index)
            if ti.static(angles):
                chains_in_parallel(x, w, chains, chain_limits, chain_start[b], chain_start[b + 1], p0, p1,
                                   chain_inc_start, chain_inc, chain_delta, chain_active, share, drag_index)
        for i in range(p0, p1):
            if inverse_mass(w, i, drag_index) > 0.0:
                x[i] = collide(x[i], x_prev[i], radius[i], friction, ground, walls, obstacles, circles,
                               half_width, n_steps, step_depth, step_height)


# -- kernels -----------------------------------------------------------------------------------------
@ti.kernel
def advance_bodies(x: ti.types.ndarray(), x_prev: ti.types.ndarray(), w: ti.types.ndarray(),
                   radius: ti.types.ndarray(), body_start: ti.types.ndarray(),
                   sticks: ti.types.ndarray(), stick_limits: ti.types.ndarray(),
                   stick_start: ti.types.ndarray(), stick_inc_start: ti.types.ndarray(),
                   stick_inc: ti.types.ndarray(), stick_delta: ti.types.ndarray(),
                   stick_active: ti.types.ndarray(), share: ti.types.ndarray(),
                   chains: ti.types.ndarray(), chain_limits: ti.types.ndarray(),
                   chain_start: ti.types.ndarray(), chain_inc_start: ti.types.ndarray(),
                   chain_inc: ti.types.ndarray(), chain_delta: ti.types.ndarray(),
                   chain_active: ti.types.ndarray(), circles: ti.types.ndarray(),
                   gauss_seidel: ti.template(), angles: ti.template(), ground: ti.template(),
                   walls: ti.template(), obstacles: ti.template(),
                   substeps: int, iterations: int, dt: float, gravity: float, damping: float,
                   friction: float, half_width: float, n_steps: int, step_depth: float,
                   step_height: float, drag_index: int, drag_x: float, drag_y: float):
    """One frame of bodies that do not touch each other: for every body in parallel, ``substeps``
    times body_substep."""
    for b in range(body_start.shape[0] - 1):
        for step in range(substeps):
            body_substep(b, x, x_prev, w, radius, body_start, sticks, stick_limits, stick_start, stick_inc_start,
                         stick_inc, stick_delta, stick_active, share, chains, chain_limits, chain_start,
                         chain_inc_start, chain_inc, chain_delta, chain_active, circles, gauss_seidel, angles,
                         ground, walls, obstacles, iterations, dt, gravity, damping, friction, half_width,
                         n_steps, step_depth, step_height, drag_index, vec2(drag_x, drag_y),
                         substeps - step)


@ti.kernel
def advance_with_contacts(x: ti.types.ndarray(), x_prev: ti.types.ndarray(), w: ti.types.ndarray(),
                          radius: ti.types.ndarray(), body_start: ti.types.ndarray(),
                          sticks: ti.types.ndarray(), stick_limits: ti.types.ndarray(),
                          stick_start: ti.types.ndarray(), stick_inc_start: ti.types.ndarray(),
                          stick_inc: ti.types.ndarray(), stick_delta: ti.types.ndarray(),
                          stick_active: ti.types.ndarray(), share: ti.types.ndarray(),
                          chains: ti.types.ndarray(), chain_limits: ti.types.ndarray(),
                          chain_start: ti.types.ndarray(), chain_inc_start: ti.types.ndarray(),
                          chain_inc: ti.types.ndarray(), chain_delta: ti.types.ndarray(),
                          chain_active: ti.types.ndarray(), circles: ti.types.ndarray(),
                          body_of: ti.types.ndarray(), cell_of: ti.types.ndarray(),
                          bucket_start: ti.types.ndarray(), bucket_items: ti.types.ndarray(),
                          partners: ti.types.ndarray(), contact_share: ti.types.ndarray(),
                          contact_delta: ti.types.ndarray(),
                          gauss_seidel: ti.template(), angles: ti.template(), ground: ti.template(),
                          walls: ti.template(), obstacles: ti.template(), passes: ti.template(),
                          iterations: int, dt: float, gravity: float, damping: float, friction: float,
                          half_width: float, n_steps: int, step_depth: float, step_height: float,
                          drag_index: int, drag_x: float, drag_y: float, steps_left: int,
                          contact_scale: float, cell: float, mask: int):
    """One substep of bodies that touch: body_substep for every body in parallel; the grid and
    the search, which lists each particle's partners; then ``passes`` Jacobi passes over the
    listed contacts — count each particle's K_i, gather its corrections with split masses, move
    it to their mean and out of the surfaces again."""
    for b in range(body_start.shape[0] - 1):
        body_substep(b, x, x_prev, w, radius, body_start, sticks, stick_limits, stick_start, stick_inc_start,
                     stick_inc, stick_delta, stick_active, share, chains, chain_limits, chain_start,
                     chain_inc_start, chain_inc, chain_delta, chain_active, circles, gauss_seidel, angles,
                     ground, walls, obstacles, iterations, dt, gravity, damping, friction, half_width,
                     n_steps, step_depth, step_height, drag_index, vec2(drag_x, drag_y), steps_left)
    ti.loop_config(serialize=True)
    for _ in range(1):
        build_grid(x, cell_of, bucket_start, bucket_items, cell, mask)
    for i in range(x.shape[0]):
        contacts_of(i, x, radius, body_start, body_of, cell_of, bucket_start, bucket_items, partners,
                    contact_scale, mask, LIST)
    for _ in ti.static(range(passes)):
        for i in range(x.shape[0]):
            count, _total = listed_contacts(i, x, w, radius, partners, contact_share, contact_scale, drag_index,
                                            False)
            contact_share[i] = count
        for i in range(x.shape[0]):
            if contact_share[i] > 0:
                _count, total = listed_contacts(i, x, w, radius, partners, contact_share, contact_scale,
                                                drag_index, True)
                contact_delta[i] = total / contact_share[i]
        for i in range(x.shape[0]):
            if contact_share[i] > 0:
                x[i] += contact_delta[i]
                if inverse_mass(w, i, drag_index) > 0.0:
                    x[i] = collide(x[i], x_prev[i], radius[i], friction, ground, walls, obstacles, circles,
                                   half_width, n_steps, step_depth, step_height)


@ti.kernel
def survey_contacts(x: ti.types.ndarray(), radius: ti.types.ndarray(), body_start: ti.types.ndarray(),
                    body_of: ti.types.ndarray(),
                    cell_of: ti.types.ndarray(), bucket_start: ti.types.ndarray(),
                    bucket_items: ti.types.ndarray(), out: ti.types.ndarray(), listing: ti.types.ndarray(),
                    mode: ti.template(), contact_scale: float, cell: float, mask: int):
    """The grid of the current positions, then per particle its number of contacts and deepest
    overlap (into out[i, 0 and 1]) and, mode LIST, its partners (into listing)."""
    ti.loop_config(serialize=True)
    for _ in range(1):
        build_grid(x, cell_of, bucket_start, bucket_items, cell, mask)
    for i in range(x.shape[0]):
        count, deepest = contacts_of(i, x, radius, body_start, body_of, cell_of, bucket_start, bucket_items,
                                     listing, contact_scale, mask, mode)
        out[i, 0] = count
        out[i, 1] = deepest


@ti.kernel
def rescale_verlet(x: ti.types.ndarray(), x_prev: ti.types.ndarray(), factor: float):
    """Every particle's x* for a substep ``factor`` times as long, at the same velocity."""
    for i in x:
        x_prev[i] = rescaled_previous(x[i], x_prev[i], factor)


@ti.kernel
def start_verlet(x: ti.types.ndarray(), v: ti.types.ndarray(), x_prev: ti.types.ndarray(),
                 dt: float, gravity: float):
    """x* = x0 - v0 dt + a dt²/2: Verlet then follows x0 + v0 t + a t²/2 exactly in free fall."""
    for i in x:
        x_prev[i] = x[i] - dt * v[i] + 0.5 * dt * dt * vec2(0.0, -gravity)


@ti.kernel
def measure_terms(x: ti.types.ndarray(), x_prev: ti.types.ndarray(), mass: ti.types.ndarray(),
                  radius: ti.types.ndarray(), sticks: ti.types.ndarray(), rest: ti.types.ndarray(),
                  stick_limits: ti.types.ndarray(), chains: ti.types.ndarray(),
                  chain_limits: ti.types.ndarray(), circles: ti.types.ndarray(),
                  particle_out: ti.types.ndarray(), stick_out: ti.types.ndarray(),
                  chain_out: ti.types.ndarray(),
                  angles: ti.template(), ground: ti.template(), walls: ti.template(),
                  obstacles: ti.template(), dt: float, gravity: float, half_width: float,
                  n_steps: int, step_depth: float, step_height: float):
    for i in x:
        v = verlet_velocity(x[i], x_prev[i], dt)
        particle_out[i, 0] = kinetic_energy(mass[i], v)
        particle_out[i, 1] = potential_energy(mass[i], x[i], gravity)
        particle_out[i, 2] = penetration(x[i], radius[i], ground, walls, obstacles, circles, half_width,
                                         n_steps, step_depth, step_height)
    for s in stick_out:
        stick_out[s] = stick_rel_error(x[sticks[s, 0]], x[sticks[s, 1]], rest[s], stick_limits[s, 0],
                                       stick_limits[s, 1])
    if ti.static(angles):
        for c in chain_out:
            chain_out[c] = angle_violation(x[chains[c, 0]], x[chains[c, 1]], x[chains[c, 2]],
                                           chain_limits[c, 0], chain_limits[c, 1])


# -- the scene ----------------------------------------------------------------------------------------
@sandbox.register("ragdoll")
class Ragdoll(sandbox.Scene):
    """The lecture's Verlet ragdoll (or a crowd of them, or a rope) on stairs, walls and obstacles."""

    PARAMS = (
        Param("solver", "jacobi", "distance/angle constraints in parallel (jacobi: each point moves "
              "to the mean of its candidates) or one after the other (gauss_seidel)", choices=SOLVERS),
        Param("iterations", 8, "constraint iterations per substep", low=1, high=10_000, interactive=True),
        Param("dt", 1 / 600, "seconds per substep", "s", low=0.0, high=0.1, low_open=True),
        Param("substeps", 20, "substeps per frame", low=1, high=10_000),
        Param("gravity", 9.81, "gravitational acceleration (downward)", "m/s²", low=0.0, high=1000.0,
              interactive=True),
        Param("damping", 0.0, "velocity damping rate: x' = (2 - c)x - (1 - c)x* + a dt², c = damping·dt",
              "1/s", low=0.0, high=100.0, interactive=True),
        Param("friction", 0.8, "Coulomb friction coefficient of the contacts", low=0.0, high=10.0,
              interactive=True),
        Param("body", "ragdoll", "what is simulated: ragdolls or one rope", choices=BODIES),
        Param("ragdolls", 1, "number of ragdolls, in a grid", low=1, high=100_000),
        Param("body_contacts", True, "particles of different bodies push each other apart (with "
              "more than one body: a grid search and one kernel launch per substep)"),
        Param("contact_scale", 1.0, "body contacts: particles of different bodies stay "
              "contact_scale·(r_i + r_j) apart", low=0.0, high=10.0, low_open=True),
        Param("contact_passes", 2, "body contacts: Jacobi passes over the contacts per substep", low=1,
              high=16),
        Param("contact_split", 64, "body contacts: most parts a substep is split into when bodies "
              "approach each other by more than half the smallest reach in one (1: never split)",
              low=1, high=1024),
        Param("scale", 0.0125, "metres per unit of the slide's coordinates (0.0125: 1.74 m tall)", "m",
              low=0.0, high=1.0, low_open=True),
        Param("mass", 1.0, "mass of each particle (the slide's 1), the ragdoll's head excepted", "kg",
              low=0.0, high=1e6, low_open=True),
        Param("head_mass", 1.0, "mass of the ragdoll's head", "kg", low=0.0, high=1e9, low_open=True),
        Param("min_stretch", 1.0, "minimum distance of every joint, in rest lengths", low=0.0, high=100.0),
        Param("max_stretch", 1.0, "maximum distance of every joint, in rest lengths", low=0.0,
              high=100.0, low_open=True),
        Param("extra_joints", "", "more joints between the slide's particles a..k, e.g. 'b-j,f-k'"),
        Param("angle_constraints", True, "keep the angle of each chain (neck, shoulders, elbows, hips, "
              "knees) within its rest angle ± angle_limit"),
        Param("angle_limit", 0.5, "how far a chain may bend from its rest angle (π for the straight ones)",
              "rad", low=0.0, high=math.pi),
        Param("links", 100, "rope: number of links", low=1, high=1_000_000),
        Param("link_length", 0.05, "rope: rest length of a link", "m", low=0.0, high=10.0, low_open=True),
        Param("rope_radius", 0.02, "rope: particle radius", "m", low=0.0, high=1.0, low_open=True),
        Param("pin", True, "rope: pin its first particle in place"),
        Param("start_x", 0.0, "ragdoll: centre of the (first) ragdoll; rope: its first particle", "m",
              low=-1e4, high=1e4),
        Param("start_y", 0.001, "ragdoll: height of the (first) ragdoll's soles; rope: its height", "m",
              low=-1e4, high=1e4),
        Param("tilt", 0.0, "ragdoll: initial rotation, counter-clockwise (0: upright)", "rad", low=-3.2,
              high=3.2),
        Param("speed", 0.0, "initial speed", "m/s", low=0.0, high=1e4),
        Param("launch_angle", 0.0, "direction of the initial velocity from the +x axis", "rad",
              low=-3.2, high=3.2),
        Param("jitter", 0.0, "random velocity added to each ragdoll, uniform ±jitter per axis (seeded)",
              "m/s", low=0.0, high=1e3),
        Param("ground", True, "collide with the ground y = 0"),
        Param("walls", True, "collide with walls at x = ±box_width/2"),
        Param("box_width", 8.0, "distance between the walls; the stairs start at the left one", "m",
              low=0.1, high=1e5),
        Param("stairs", 0, "number of steps, descending to the right from the left wall", low=0,
              high=100_000),
        Param("step_height", 0.3, "height of a step", "m", low=0.0, high=100.0, low_open=True),
        Param("step_depth", 0.6, "depth of a step", "m", low=0.0, high=100.0, low_open=True),
        Param("obstacles", "", "circular obstacles 'x,y,r;x,y,r'", "m"),
    )
    PRESETS = {
        "default": dict(stairs=6, start_x=-3.3, start_y=2.6, speed=1.5, launch_angle=0.3,
                        obstacles="2.2,0.35,0.35"),
        "limp": dict(angle_constraints=False, tilt=0.05, box_width=4.0),
        "standing": dict(angle_limit=0.15, tilt=0.05, box_width=4.0),
        "heavy_head": dict(stairs=6, start_x=-3.3, start_y=2.6, speed=1.5, launch_angle=0.3,
                           head_mass=1000.0, obstacles="2.2,0.35,0.35"),
        "thrown": dict(start_x=-2.5, start_y=0.6, speed=50.0, launch_angle=0.1, box_width=8.0),
        "crowd": dict(ragdolls=1000, box_width=100.0, stairs=50, step_height=0.3, step_depth=2.0,
                      start_x=-40.0, start_y=16.0, jitter=2.0),
        "rope": dict(body="rope", links=100, link_length=0.05, min_stretch=0.0, iterations=16,
                     walls=False, start_x=-2.5, start_y=5.0, obstacles="0.5,2.5,0.5"),
    }
    PRESET_DOCS = {
        "default": "the lecture's ragdoll dropped on stairs, with a round obstacle at the bottom",
        "limp": "released on the ground, tilted 0.05 rad, without angle constraints: a pile of spaghetti",
        "standing": "the same with tight angle constraints (±0.15 rad): it can almost stand by itself",
        "heavy_head": "the default drop with a head 1000 times heavier than a hand",
        "thrown": "launched at 50 m/s into a wall: no tunnelling, no explosion",
        "crowd": "1,000 ragdolls (11,000 particles, 10,000 sticks) raining on a staircase and piling up "
                 "on each other",
        "rope": "a pinned rope of 100 max-distance links swinging onto an obstacle",
    }
    METRICS = {
        "time": "simulated seconds",
        "energy.kinetic": "Σ m |v|²/2 with Verlet's v = (x - x*)/dt (J)",
        "energy.potential": "Σ m g y (J)",
        "energy.total": "kinetic + potential (J)",
        "momentum.x": "Σ m v_x (kg m/s)",
        "momentum.y": "Σ m v_y (kg m/s)",
        "contact.count": "pairs of particles of different bodies that touch (body_contacts)",
        "contact.max_overlap": "deepest overlap of two particles of different bodies, "
                               "contact_scale·(r_i + r_j) - |x_i - x_j| (m; body_contacts)",
        "constraint.max_rel_error": "max over joints of the distance outside [d_min, d_max], over the rest length",
        "constraint.rms_rel_error": "root mean square of the same",
        "angle.max_violation": "max over chains of the radians outside rest angle ± angle_limit",
        "penetration.max": "deepest particle inside a surface, counting its radius (m)",
    }
    energy_growth = 0.5
    grab_radius = 0.3

    # -- set-up --
    def validate(self, p):
        if p.min_stretch > p.max_stretch:
            raise ParamError(f"min_stretch={p.min_stretch:g} is above max_stretch={p.max_stretch:g}: "
                             "a joint's minimum distance may not exceed its maximum")
        if p.body == "rope" and (p.extra_joints or p.ragdolls != 1):
            raise ParamError("extra_joints and ragdolls apply to body=ragdoll only; the rope is one chain")
        model.parse_joints(p.extra_joints)
        model.parse_obstacles(p.obstacles)
        if p.stairs and p.stairs * p.step_depth > p.box_width * (1 + 1e-12):
            raise ParamError(f"stairs={p.stairs} of step_depth={p.step_depth:g} m do not fit between the "
                             f"walls (box_width={p.box_width:g} m); allowed: stairs·step_depth <= box_width")

    def build(self):
        p = self.p
        self.bodies = b = model.build_bodies(p, sandbox.settings()["seed"])
        n, ns, na = len(b.x), len(b.sticks), len(b.chains)
        self.x = self.array("x", n, "vec2")
        self.x_prev = self.array("x_prev", n, "vec2")
        self.v0 = self.array("v0", n, "vec2")
        self.mass = self.array("mass", n)
        self.inv_mass = self.array("inv_mass", n)
        self.radius = self.array("radius", n)
        self.body_start = self.array("body_start", b.n_bodies + 1, "int")
        self.sticks = self.array("sticks", (ns, 2), "int")
        self.rest = self.array("rest", ns)
        self.stick_limits = self.array("stick_limits", (ns, 2))
        self.stick_start = self.array("stick_start", b.n_bodies + 1, "int")
        self.particle_terms = self.array("particle_terms", (n, 3))
        self.stick_terms = self.array("stick_terms", ns)
        if p.solver == "jacobi":
            start, entries = model.incidence(n, b.sticks)
            self.stick_inc_start = self.array("stick_inc_start", n + 1, "int")
            self.stick_inc = self.array("stick_inc", entries.shape, "int")
            self.stick_delta = self.array("stick_delta", (ns, 2), "vec2")
            self.stick_active = self.array("stick_active", ns, "int")
            self.share = self.array("share", n, "int")
            self.stick_inc_start.from_numpy(start.astype(np.int32))
            self.stick_inc.from_numpy(entries.astype(np.int32))
        if p.angle_constraints and na:
            self.chains = self.array("chains", (na, 3), "int")
            self.chain_limits = self.array("chain_limits", (na, 5))
            self.chain_start = self.array("chain_start", b.n_bodies + 1, "int")
            self.chain_terms = self.array("chain_terms", na)
            self.chains.from_numpy(b.chains.astype(np.int32))
            self.chain_limits.from_numpy(b.chain_limits.astype(self.np_float))
            self.chain_start.from_numpy(b.chain_start.astype(np.int32))
            if p.solver == "jacobi":
                start, entries = model.incidence(n, b.chains)
                self.chain_inc_start = self.array("chain_inc_start", n + 1, "int")
                self.chain_inc = self.array("chain_inc", entries.shape, "int")
                self.chain_delta = self.array("chain_delta", (na, 3), "vec2")
                self.chain_active = self.array("chain_active", na, "int")
                self.chain_inc_start.from_numpy(start.astype(np.int32))
                self.chain_inc.from_numpy(entries.astype(np.int32))
        if self.contacts_on:
            self.body_of = self.array("body_of", n, "int")
            self.cell_of = self.array("cell_of", n, "ivec4")
            self.bucket_start = self.array("bucket_start", self.grid_buckets + 1, "int")
            self.bucket_items = self.array("bucket_items", n, "int")
            self.partners = self.array("partners", (n, MOST_PARTNERS + 1), "int")
            self.contact_share = self.array("contact_share", n, "int")
            self.contact_delta = self.array("contact_delta", n, "vec2")
            self.contact_terms = self.array("contact_terms", (n, 2))
            self.body_of.from_numpy(np.repeat(np.arange(b.n_bodies), np.diff(b.body_start)).astype(np.int32))
        circles = model.parse_obstacles(p.obstacles)
        if len(circles):
            self.circles = self.array("circles", len(circles), "vec3")
            self.circles.from_numpy(circles.astype(self.np_float))
        for name, values in (("v0", b.v), ("mass", b.mass), ("inv_mass", b.inv_mass), ("radius", b.radius),
                             ("rest", b.rest), ("stick_limits", b.stick_limits)):
            getattr(self, name).from_numpy(values.astype(self.np_float))
        for name, values in (("body_start", b.body_start), ("sticks", b.sticks), ("stick_start", b.stick_start)):
            getattr(self, name).from_numpy(values.astype(np.int32))

    @property
    def np_float(self):
        return sandbox.runtime.np_float()

    @property
    def contacts_on(self):
        """Body contacts are projected: switched on and more than one body."""
        return self.p.body_contacts and self.bodies.n_bodies > 1

    @property
    def grid_buckets(self):
        """T, the hash table's size: the power of two at or above 2N (few shared buckets)."""
        return 1 << max(4, int(2 * len(self.bodies.x) - 1).bit_length())

    @property
    def cell_size(self):
        """h, the grid's spacing: twice the largest reach, 2 · contact_scale · 2 max r."""
        return float(4.0 * self.p.contact_scale * self.bodies.radius.max())

    @property
    def angles_on(self):
        return self.p.angle_constraints and len(self.bodies.chains) > 0

    def initialize(self):
        self.x.from_numpy(self.bodies.x.astype(self.np_float))
        start_verlet(self.x, self.v0, self.x_prev, self.p.dt, self.p.gravity)

    def load_state(self, x, x_prev=None):
        """Put the particles at ``x`` (N, 2), with previous positions ``x_prev`` (default: at rest);
        the guard then measures energy growth from this state."""
        x = np.asarray(x, dtype=self.np_float)
        self.x.from_numpy(x)
        self.x_prev.from_numpy(x if x_prev is None else np.asarray(x_prev, dtype=self.np_float))
        self.state_changed()

    # -- stepping --
    def _stand_in(self, name, fallback):
        """The array ``name``, or ``fallback`` where the feature that needs it is off (the kernel's
        static branch never reads it)."""
        return getattr(self, name, fallback)

    def _geometry(self):
        p = self.p
        return (p.ground, p.walls, hasattr(self, "circles"))

    def _shapes(self):
        p = self.p
        return (p.box_width / 2, p.stairs, p.step_depth, p.step_height)

    def advance(self):
        p = self.p
        jacobi = p.solver == "jacobi"
        stand = self.sticks
        if self.contacts_on:
            parts = self.contact_parts()
            dt, substeps = p.dt / parts, p.substeps * parts
            if parts > 1:
                rescale_verlet(self.x, self.x_prev, 1.0 / parts)
            for step in range(substeps):
                advance_with_contacts(
                    self.x, self.x_prev, self.inv_mass, self.radius, self.body_start,
                    self.sticks, self.stick_limits, self.stick_start,
                    self._stand_in("stick_inc_start", stand), self._stand_in("stick_inc", stand),
                    self._stand_in("stick_delta", stand), self._stand_in("stick_active", stand),
                    self._stand_in("share", stand),
                    self._stand_in("chains", stand), self._stand_in("chain_limits", stand),
                    self._stand_in("chain_start", stand), self._stand_in("chain_inc_start", stand),
                    self._stand_in("chain_inc", stand), self._stand_in("chain_delta", stand),
                    self._stand_in("chain_active", stand), self._stand_in("circles", stand),
                    self.body_of, self.cell_of, self.bucket_start, self.bucket_items, self.partners,
                    self.contact_share, self.contact_delta,
                    not jacobi, self.angles_on, *self._geometry(), p.contact_passes,
                    p.iterations, dt, p.gravity, p.damping, p.friction, *self._shapes(),
                    self.drag_index, float(self.drag_target[0]), float(self.drag_target[1]), substeps - step,
                    p.contact_scale, self.cell_size, self.grid_buckets - 1)
            if parts > 1:
                rescale_verlet(self.x, self.x_prev, float(parts))
            return p.substeps * p.dt
        advance_bodies(
            self.x, self.x_prev, self.inv_mass, self.radius, self.body_start,
            self.sticks, self.stick_limits, self.stick_start,
            self._stand_in("stick_inc_start", stand), self._stand_in("stick_inc", stand),
            self._stand_in("stick_delta", stand), self._stand_in("stick_active", stand),
            self._stand_in("share", stand),
            self._stand_in("chains", stand), self._stand_in("chain_limits", stand),
            self._stand_in("chain_start", stand), self._stand_in("chain_inc_start", stand),
            self._stand_in("chain_inc", stand), self._stand_in("chain_delta", stand),
            self._stand_in("chain_active", stand), self._stand_in("circles", stand),
            not jacobi, self.angles_on, *self._geometry(),
            p.substeps, p.iterations, p.dt, p.gravity, p.damping, p.friction, *self._shapes(),
            self.drag_index, float(self.drag_target[0]), float(self.drag_target[1]))
        return p.substeps * p.dt

    def approach_speed(self):
        """A bound on how fast two particles can close in on each other this frame: the diagonal
        of the box that holds every particle's velocity (|v_i - v_j| can be no larger; the held
        hand counted at the speed that takes it to the mouse in one frame), plus g T_frame, as
        much as gravity can add between a body the ground has stopped and one still falling."""
        p = self.p
        x, x_prev = self.x.to_numpy().astype(np.float64), self.x_prev.to_numpy().astype(np.float64)
        v = (x - x_prev) / p.dt
        frame = p.substeps * p.dt
        if self.drag_index >= 0:
            v[self.drag_index] = (self.drag_target - x[self.drag_index]) / frame
        return float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)) + p.gravity * frame)

    def contact_parts(self):
        """Parts each substep of this frame is split into, so that no two particles close in by
        more than half the smallest reach in one part: ⌈2 u dt / min reach⌉, at most contact_split.
        That keeps one part's overlaps shallow enough for the passes, and no disc can cross
        another between two searches."""
        p = self.p
        smallest_reach = 2.0 * p.contact_scale * float(self.bodies.radius.min())
        need = math.ceil(2.0 * self.approach_speed() * p.dt / smallest_reach)
        return int(min(max(need, 1), p.contact_split))

    # -- measuring --
    def measure(self):
        p = self.p
        stand = self.sticks
        measure_terms(self.x, self.x_prev, self.mass, self.radius, self.sticks, self.rest, self.stick_limits,
                      self._stand_in("chains", stand), self._stand_in("chain_limits", stand),
                      self._stand_in("circles", stand), self.particle_terms, self.stick_terms,
                      self._stand_in("chain_terms", self.stick_terms), self.angles_on, *self._geometry(),
                      p.dt, p.gravity, *self._shapes())
        terms = self.particle_terms.to_numpy().astype(np.float64)
        errors = self.stick_terms.to_numpy().astype(np.float64)
        x, x_prev = self.x.to_numpy().astype(np.float64), self.x_prev.to_numpy().astype(np.float64)
        momentum = self.bodies.mass @ ((x - x_prev) / p.dt)
        kinetic, potential = terms[:, 0].sum(), terms[:, 1].sum()
        out = {
            "energy.kinetic": kinetic, "energy.potential": potential, "energy.total": kinetic + potential,
            "momentum.x": momentum[0], "momentum.y": momentum[1],
            "constraint.max_rel_error": errors.max(initial=0.0),
            "constraint.rms_rel_error": math.sqrt(np.mean(errors ** 2)) if len(errors) else 0.0,
            "penetration.max": terms[:, 2].max(initial=0.0),
        }
        if self.angles_on:
            out["angle.max_violation"] = self.chain_terms.to_numpy().astype(np.float64).max()
        if self.contacts_on:
            self._survey(MEASURE, self.partners)
            terms = self.contact_terms.to_numpy().astype(np.float64)
            out["contact.count"] = terms[:, 0].sum() / 2
            out["contact.max_overlap"] = terms[:, 1].max(initial=0.0)
        return out

    def _survey(self, mode, listing):
        survey_contacts(self.x, self.radius, self.body_start, self.body_of, self.cell_of, self.bucket_start,
                        self.bucket_items, self.contact_terms, listing, mode, self.p.contact_scale, self.cell_size,
                        self.grid_buckets - 1)

    def contact_pairs(self, most=32):
        """The touching pairs (i, j), i < j, of particles of different bodies as the grid finds
        them, sorted, (P, 2); at most ``most`` partners a particle (tests, inspection)."""
        if not self.contacts_on:
            return np.zeros((0, 2), dtype=np.int64)
        n = len(self.bodies.x)
        listing = ti.ndarray(dtype=ti.i32, shape=(n, most + 1))
        self._survey(LIST, listing)
        partners = listing.to_numpy()
        pairs = [(i, j) for i in range(n) for j in partners[i, 1:1 + min(partners[i, 0], most)] if i < j]
        return np.array(sorted(pairs), dtype=np.int64).reshape(-1, 2)

    def energy_scale(self):
        """The energy the mouse can give the bodies: lifting all of them through the view's height H
        and sweeping them across it in one frame, Σm (g H + (H / T_frame)² / 2). Energy growing past
        this is not the mouse's doing but an explosion."""
        x0, y0, x1, y1 = self.view
        height, frame = y1 - y0, self.p.substeps * self.p.dt
        return float(self.bodies.mass.sum() * (max(self.p.gravity, 1.0) * height + 0.5 * (height / frame) ** 2))

    def stability_limit(self):
        x, x_prev = self.x.to_numpy(), self.x_prev.to_numpy()
        step = float(np.linalg.norm(x - x_prev, axis=1).max())
        r = float(self.bodies.radius.min())
        return (f"largest move per substep |x - x*| = {step:.3g} m against the smallest particle radius "
                f"{r:.3g} m ({'below' if step <= r else 'above'}: thin surfaces could be stepped through)")

    def state(self):
        x, x_prev = self.x.to_numpy(), self.x_prev.to_numpy()
        return {"x": x, "x_prev": x_prev, "v": (x - x_prev) / self.p.dt}

    # -- drawing --
    @property
    def view(self):
        w = self.p.box_width / 2
        top = max(1.5 * w, float(self.bodies.x[:, 1].max()) + 1.0, self.p.stairs * self.p.step_height + 1.0)
        if self.p.body == "rope":
            span = self.p.links * self.p.link_length
            return (self.p.start_x - 0.2 * span, self.p.start_y - 1.1 * span,
                    self.p.start_x + 1.2 * span, self.p.start_y + 0.2 * span)
        return (-w, -0.05 * top, w, top)

    def draw(self, canvas):
        p = self.p
        canvas.clear((0.96, 0.96, 0.94))
        x0, y0, x1, y1 = self.view
        solid = (0.55, 0.5, 0.45)
        if p.ground:
            canvas.polygon(np.array([[x0 - 1, y0 - 1], [x1 + 1, y0 - 1], [x1 + 1, 0.0], [x0 - 1, 0.0]]), solid)
        if p.stairs:
            left = -p.box_width / 2
            k = np.arange(p.stairs)
            edges = left + np.stack([k, k + 1], axis=1).reshape(-1) * p.step_depth   # each step's two x
            tops = np.repeat((p.stairs - k) * p.step_height, 2)
            canvas.polygon(np.vstack([[left, 0.0], np.stack([edges, tops], axis=1),
                                      [edges[-1], 0.0]]), solid)
        if hasattr(self, "circles"):
            c = model.parse_obstacles(p.obstacles)
            canvas.discs(c[:, :2], c[:, 2], solid)
        if p.walls:
            w = p.box_width / 2
            canvas.lines(np.array([[-w, 0.0], [w, 0.0]]), np.array([[-w, y1], [w, y1]]), 0.02 * (y1 - y0) / 8,
                         (0.3, 0.3, 0.3))
        x = self.x.to_numpy()
        width = float(self.bodies.radius.min()) * 1.2
        canvas.segments(x, self.bodies.sticks.astype(np.int32), width, (0.2, 0.2, 0.25))
        canvas.discs(x, self.bodies.radius, (0.15, 0.35, 0.75))
