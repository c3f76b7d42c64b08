"""The ragdoll's kernels: a substep of every body — UpdateParticles, then ``iterations`` times
UpdateSticks (distance, then angle constraints) and the collisions with the surfaces — in the
lecture's parallel form (Jacobi) or one constraint after the other (Gauss–Seidel); formulas.py has
the equations, contacts.py the contacts between bodies.

A kernel takes the bodies' arrays as one argument pack (``bodies_pack``) and the scalar
coefficients as another (``Coefficients``). What a scene switches on decides the pack's members
(the incidence lists of the Jacobi solver, the angle constraints, the obstacles) and what the
kernels compile, so the kernels are made once per ``Layout`` (``kernels``) and compiled once per
process, as ``ti.template()`` switches would be. Every update is in a fixed order and nothing is
scattered with atomics: the results are bit-identical for any number of threads.
"""
import functools
from collections import namedtuple

import taichi as ti

import sandbox
from sandbox.mechanics import kinetic_energy, potential_energy
from sandbox.types import argpack

from .formulas import (  # noqa: F401  (the exercises are looked up here: sandbox.submission.install)
    angle_correction, angle_in_range, angle_violation, chain_angle, circle_contact, contact_response,
    half_plane_contact, perp_ccw, rescaled_previous, step_contact, step_range, stick_correction, stick_rel_error,
    verlet_step, verlet_velocity)

vec2 = sandbox.vec2
vec3 = sandbox.vec3

#: What a scene switches on: the kernels are made for each (kernels).
Layout = namedtuple("Layout", "jacobi angles obstacles ground walls contact_passes")

#: The scalar coefficients of a substep.
Coefficients = argpack(iterations=ti.i32, dt=float, gravity=float, damping=float, friction=float,
                       half_width=float, n_steps=ti.i32, step_depth=float, step_height=float,
                       drag_index=ti.i32, drag_x=float, drag_y=float, contact_scale=float)

BODY_ARRAYS = ("x", "x_prev", "inv_mass", "radius", "body_start", "sticks", "stick_limits", "stick_start")
JACOBI_ARRAYS = ("stick_inc_start", "stick_inc", "stick_delta", "stick_active", "share")
ANGLE_ARRAYS = ("chains", "chain_limits", "chain_start")
JACOBI_ANGLE_ARRAYS = ("chain_inc_start", "chain_inc", "chain_delta", "chain_active")
MEASURE_ARRAYS = ("mass", "rest", "particle_terms", "stick_terms")


def body_arrays(jacobi, angles, obstacles):
    """The names of the bodies pack's arrays: the particles and joints, the Jacobi solver's
    incidence lists and candidates, the angle constraints, the obstacles — those switched on."""
    return (BODY_ARRAYS + (JACOBI_ARRAYS if jacobi else ()) + (ANGLE_ARRAYS if angles else ())
            + (JACOBI_ANGLE_ARRAYS if jacobi and angles else ()) + (("circles",) if obstacles else ()))


@functools.cache
def bodies_pack(jacobi, angles, obstacles):
    """The argument pack type of the bodies' arrays (body_arrays)."""
    return argpack(**{name: ti.types.ndarray() for name in body_arrays(jacobi, angles, obstacles)})


@functools.cache
def measures_pack(angles):
    """The argument pack type of what measure_terms reads and writes besides the bodies."""
    names = MEASURE_ARRAYS + (("chain_terms",) if angles else ())
    return argpack(**{name: ti.types.ndarray() for name in names})


# -- the surfaces -----------------------------------------------------------------------------------
@ti.func
def collide(p, p_prev, r, b: ti.template(), k: ti.template(), lay: ti.template()):
    """Project a particle out of the stairs, the obstacles, the walls and the ground, in that
    order (the ground last, so nothing ends below it), with friction at each contact."""
    left = -k.half_width
    s0, s1 = step_range(p, k.n_steps, left, k.step_depth)
    for s in range(s0, s1):
        normal, depth = step_contact(p, r, left + (s + 1) * k.step_depth, (k.n_steps - s) * k.step_height)
        p = contact_response(p, p_prev, normal, depth, k.friction)
    if ti.static(lay.obstacles):
        for c in range(b.circles.shape[0]):
            o = b.circles[c]
            normal, depth = circle_contact(p, r, vec2(o[0], o[1]), o[2])
            p = contact_response(p, p_prev, normal, depth, k.friction)
    if ti.static(lay.walls):
        normal, depth = half_plane_contact(p, r, vec2(1.0, 0.0), -k.half_width)
        p = contact_response(p, p_prev, normal, depth, k.friction)
        normal, depth = half_plane_contact(p, r, vec2(-1.0, 0.0), -k.half_width)
        p = contact_response(p, p_prev, normal, depth, k.friction)
    if ti.static(lay.ground):
        normal, depth = half_plane_contact(p, r, vec2(0.0, 1.0), 0.0)
        p = contact_response(p, p_prev, normal, depth, k.friction)
    return p


@ti.func
def penetration(p, r, b: ti.template(), k: ti.template(), lay: ti.template()):
    """How deep the disc (p, r) is inside the deepest surface, max(0, max depth)."""
    deepest = 0.0
    left = -k.half_width
    s0, s1 = step_range(p, k.n_steps, left, k.step_depth)
    for s in range(s0, s1):
        _, depth = step_contact(p, r, left + (s + 1) * k.step_depth, (k.n_steps - s) * k.step_height)
        deepest = ti.max(deepest, depth)
    if ti.static(lay.obstacles):
        for c in range(b.circles.shape[0]):
            o = b.circles[c]
            _, depth = circle_contact(p, r, vec2(o[0], o[1]), o[2])
            deepest = ti.max(deepest, depth)
    if ti.static(lay.walls):
        deepest = ti.max(deepest, r - (p.x + k.half_width), r - (k.half_width - p.x))
    if ti.static(lay.ground):
        deepest = ti.max(deepest, r - p.y)
    return deepest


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


@ti.func
def body_substep(body, b: ti.template(), k: ti.template(), steps_left, lay: ti.template()):
    """One substep of body ``body``: UpdateParticles, then ``iterations`` times UpdateSticks
    (distance, then angle constraints) and the collisions with the surfaces."""
    p0, p1 = b.body_start[body], b.body_start[body + 1]
    s0, s1 = b.stick_start[body], b.stick_start[body + 1]
    update_particles(b.x, b.x_prev, b.inv_mass, p0, p1, k.dt, k.gravity, k.damping, k.drag_index,
                     vec2(k.drag_x, k.drag_y), steps_left)
    for _ in range(k.iterations):
        if ti.static(not lay.jacobi):
            sticks_in_sequence(b.x, b.inv_mass, b.sticks, b.stick_limits, s0, s1, k.drag_index)
            if ti.static(lay.angles):
                chains_in_sequence(b.x, b.inv_mass, b.chains, b.chain_limits, b.chain_start[body],
                                   b.chain_start[body + 1], k.drag_index)
        else:
            sticks_in_parallel(b.x, b.inv_mass, b.sticks, b.stick_limits, s0, s1, p0, p1, b.stick_inc_start,
                               b.stick_inc, b.stick_delta, b.stick_active, b.share, k.drag_index)
            if ti.static(lay.angles):
                chains_in_parallel(b.x, b.inv_mass, b.chains, b.chain_limits, b.chain_start[body],
                                   b.chain_start[body + 1], p0, p1, b.chain_inc_start, b.chain_inc, b.chain_delta,
                                   b.chain_active, b.share, k.drag_index)
        for i in range(p0, p1):
            if inverse_mass(b.inv_mass, i, k.drag_index) > 0.0:
                b.x[i] = collide(b.x[i], b.x_prev[i], b.radius[i], b, k, lay)


# -- kernels -----------------------------------------------------------------------------------------
@functools.cache
def kernels(lay):
    """The kernels of a Layout: a namespace with advance_bodies (a frame of bodies that do not
    touch) and measure_terms."""
    Bodies = bodies_pack(lay.jacobi, lay.angles, lay.obstacles)
    Measures = measures_pack(lay.angles)

    @ti.kernel
    def advance_bodies(b: Bodies, k: Coefficients, substeps: int):
        """One frame of bodies that do not touch each other: for every body in parallel,
        ``substeps`` times body_substep."""
        for body in range(b.body_start.shape[0] - 1):
            for step in range(substeps):
                body_substep(body, b, k, substeps - step, lay)

    @ti.kernel
    def measure_terms(b: Bodies, m: Measures, k: Coefficients):
        """Per particle its kinetic and potential energy and its penetration, per joint its
        relative error, per chain its angle's violation."""
        for i in b.x:
            v = verlet_velocity(b.x[i], b.x_prev[i], k.dt)
            m.particle_terms[i, 0] = kinetic_energy(m.mass[i], v)
            m.particle_terms[i, 1] = potential_energy(m.mass[i], b.x[i], k.gravity)
            m.particle_terms[i, 2] = penetration(b.x[i], b.radius[i], b, k, lay)
        for s in m.stick_terms:
            m.stick_terms[s] = stick_rel_error(b.x[b.sticks[s, 0]], b.x[b.sticks[s, 1]], m.rest[s],
                                               b.stick_limits[s, 0], b.stick_limits[s, 1])
        if ti.static(lay.angles):
            for c in m.chain_terms:
                m.chain_terms[c] = angle_violation(b.x[b.chains[c, 0]], b.x[b.chains[c, 1]], b.x[b.chains[c, 2]],
                                                   b.chain_limits[c, 0], b.chain_limits[c, 1])

    return type("Kernels", (), dict(advance_bodies=advance_bodies, measure_terms=measure_terms))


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
