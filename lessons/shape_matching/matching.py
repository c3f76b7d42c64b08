"""Shape matching's kernels: every cluster matched to its points, every point pulled towards the
mean of its clusters' goals, body by body (formulas.py has the equations).

A kernel takes the bodies' arrays as one argument pack (``bodies_pack``: the rest shape, the
clusters in both directions of the membership relation, and the per-cluster results of the
matching) and the scalar coefficients as another (``Coefficients``). The pack's members depend on
the scene — the quadratic terms only where a cluster is quadratic, the plastic state only with
plasticity — so the kernels are made once per such layout (``kernels``) and compiled once per
process, as a ``ti.template()`` switch would be.

Every launch costs tens of µs on the CPU backend, so the work is fused: one kernel steps the
bodies, each in parallel with the others, matching its clusters and pulling its points. Bodies
that never touch run a whole frame in one launch; with body-body contacts a substep is three
launches: step the bodies into a predicted state, sort the points into the grid, resolve the
contacts (contacts.py).
"""
import functools

import taichi as ti

import sandbox
from sandbox.types import argpack

from .formulas import (  # noqa: F401  (the exercises are looked up here: sandbox.submission.install)
    LINEAR, QUADRATIC, boundary_penetration, centre_of_mass, centred_quadratic_terms, collide_boundaries,
    cross, damp_to_rigid, goal_position, goal_pull_velocity, linear_goal_matrix, moment_matrix,
    optimal_rotation, plastic_flow, quadratic_fit, spin_velocity)

vec2 = sandbox.vec2
mat2 = sandbox.mat2

#: The arrays of the bodies' model and of the matching's per-cluster results, in every scene.
BODY_ARRAYS = ("x0", "m", "shares", "point_first", "point_clusters", "members", "member_first", "member_count",
               "cluster_mode", "rest_cm", "a_qq", "body_point_first", "body_point_count", "body_cluster_first",
               "body_cluster_count", "cm", "linear", "rot", "vcm", "omega")
QUADRATIC_ARRAYS = ("q2_mean", "at_qq", "quad")
PLASTIC_ARRAYS = ("plastic_state",)

#: The scalar coefficients of a step.
Coefficients = argpack(beta=float, dt=float, c_yield=float, c_creep=float, c_max=float, alpha=float,
                       gravity=float, damping=float, radius=float, half_width=float, friction=float,
                       relaxation=float, drag_index=ti.i32, drag_x=float, drag_y=float)


def body_arrays(quadratic, plastic):
    """The names of the bodies pack's arrays for a scene with (or without) quadratic clusters and
    plasticity."""
    return BODY_ARRAYS + (QUADRATIC_ARRAYS if quadratic else ()) + (PLASTIC_ARRAYS if plastic else ())


@functools.cache
def bodies_pack(quadratic, plastic):
    """The argument pack type of the bodies' arrays (body_arrays)."""
    return argpack(**{name: ti.types.ndarray() for name in body_arrays(quadratic, plastic)})


# -- one cluster, one point: the steps that the kernels loop over -------------------------------
@ti.func
def cluster_goal(c, q, b: ti.template(), quadratic: ti.template()):
    """g = T q + x_cm for rest offset q in cluster c; quadratic: g = T q + T_2 q̂ + x_cm."""
    g = goal_position(b.linear[c], q, b.cm[c])
    if ti.static(quadratic):
        q_hat = centred_quadratic_terms(q, b.q2_mean, c)
        for row in ti.static(range(2)):
            for k in ti.static(range(3)):
                g[row] += b.quad[c, row, k] * q_hat[k]
    return g


@ti.func
def averaged_goal(i, xi, b: ti.template(), quadratic: ti.template()):
    """g_i = (1/n_i) Σ_c g_ic, the mean of the goals of the n_i clusters point i belongs to, and
    the mean rigid velocity (1/n_i) Σ_c (v_cm,c + ω_c ẑ × (x_i - x_cm,c)) of those clusters."""
    g = vec2(0.0)
    v_rigid = vec2(0.0)
    n = b.shares[i]
    for k in range(b.point_first[i], b.point_first[i] + n):
        c = b.point_clusters[k]
        g += cluster_goal(c, b.x0[i] - b.rest_cm[c], b, quadratic)
        v_rigid += b.vcm[c] + spin_velocity(b.omega[c], xi - b.cm[c])
    return g / n, v_rigid / n


@ti.func
def match_cluster(c, x: ti.template(), v: ti.template(), b: ti.template(), k: ti.template(),
                  quadratic: ti.template(), plastic: ti.template(), flow: ti.template(),
                  preserve_area: ti.template()):
    """Cluster c, summing its own points in order (deterministic, no atomics): the centre of mass
    x_cm = Σ w x / Σ w, A_pq = Σ w p qᵀ (p = x - x_cm, q = x0 - x0_cm), R, the goal matrices, and
    the rigid motion v_cm, ω = Σ w p × (v - v_cm) / Σ w |p|² for the damping. A point in n clusters
    weighs w = m/n in each, which makes the averaged goals keep momentum exactly."""
    first, count = b.member_first[c], b.member_count[c]
    x_cm = centre_of_mass(first, count, b.members, b.m, b.shares, x)
    v_cm = centre_of_mass(first, count, b.members, b.m, b.shares, v)
    a_pq = moment_matrix(first, count, b.members, b.m, b.shares, x, x_cm, b.x0, b.rest_cm[c])
    a_p2 = ti.Matrix.zero(float, 2, 3)
    spin, inertia = 0.0, 0.0
    for e in range(first, first + count):
        i = b.members[e]
        w = b.m[i] / b.shares[i]
        p = x[i] - x_cm
        q = b.x0[i] - b.rest_cm[c]
        if ti.static(quadratic):
            a_p2 += w * p.outer_product(centred_quadratic_terms(q, b.q2_mean, c))
        spin += w * cross(p, v[i] - v_cm)
        inertia += w * p.dot(p)
    # The plastic rest shape is q' = S_p q: A_pq' = A_pq S_pᵀ and A_q'q' = S_p^-ᵀ A_qq S_p^-1.
    s_p = mat2([[1.0, 0.0], [0.0, 1.0]])
    if ti.static(plastic):
        s_p = b.plastic_state[c]
    a_pq_p = a_pq @ s_p.transpose()
    r = optimal_rotation(a_pq_p)
    goal = r
    quad_goal = ti.Matrix.zero(float, 2, 3)
    if ti.static(plastic):
        s_inv = s_p.inverse()
        a = a_pq_p @ s_inv.transpose() @ b.a_qq[c] @ s_inv
        if b.cluster_mode[c] == LINEAR:
            goal = linear_goal_matrix(a, r, k.beta, preserve_area)
        if ti.static(flow):
            b.plastic_state[c] = plastic_flow(a, optimal_rotation(a), s_p, k.dt, k.c_yield, k.c_creep, k.c_max)
    else:
        if b.cluster_mode[c] == LINEAR:
            goal = linear_goal_matrix(a_pq @ b.a_qq[c], r, k.beta, preserve_area)
    if ti.static(quadratic):
        if b.cluster_mode[c] == QUADRATIC:
            lin, quad_fit = quadratic_fit(a_pq, a_p2, b.at_qq, c)
            goal = k.beta * lin + (1.0 - k.beta) * r
            quad_goal = k.beta * quad_fit
        for row in ti.static(range(2)):
            for col in ti.static(range(3)):
                b.quad[c, row, col] = quad_goal[row, col]
    b.cm[c] = x_cm
    b.linear[c] = goal @ s_p  # g = T q' + x_cm = T S_p q + x_cm
    b.rot[c] = r
    b.vcm[c] = v_cm
    b.omega[c] = spin / inertia if inertia > 0.0 else 0.0


@ti.func
def pull_point(i, x: ti.template(), v: ti.template(), b: ti.template(), k: ti.template(), plate_y, plate_vy,
               quadratic: ti.template(), ground: ti.template(), walls: ti.template()):
    """Point i: damping, the goal pull and gravity, the mouse, the step x += dt v and the
    boundaries; returns the new (x_i, v_i). Reads only its own point and the clusters."""
    xi, vi = x[i], v[i]
    g, v_rigid = averaged_goal(i, xi, b, quadratic)
    vi = damp_to_rigid(vi, v_rigid, k.damping, k.dt)
    vi = goal_pull_velocity(vi, xi, g, k.alpha, k.dt, k.gravity)
    if i == k.drag_index:
        vi = (vec2(k.drag_x, k.drag_y) - xi) / k.dt
    return collide_boundaries(xi + k.dt * vi, vi, k.radius, k.half_width, plate_y, plate_vy, k.friction, ground,
                              walls)


# -- kernels ----------------------------------------------------------------------------------
@functools.cache
def kernels(quadratic, plastic):
    """The kernels for a scene's layout of the bodies pack (bodies_pack): a namespace with
    match_clusters, advance_bodies and measure_points."""
    Bodies = bodies_pack(quadratic, plastic)

    @ti.kernel
    def match_clusters(b: Bodies, x: ti.types.ndarray(), v: ti.types.ndarray(), k: Coefficients,
                       preserve_area: ti.template()):
        """Every cluster matched to the current points (see match_cluster), the plastic state
        left as it is; for the measurements."""
        for c in b.cm:
            match_cluster(c, x, v, b, k, quadratic, plastic, False, preserve_area)

    @ti.kernel
    def advance_bodies(b: Bodies, x: ti.types.ndarray(), v: ti.types.ndarray(), x_out: ti.types.ndarray(),
                       v_out: ti.types.ndarray(), plate_track: ti.types.ndarray(), k: Coefficients, first: int,
                       count: int, preserve_area: ti.template(), ground: ti.template(), walls: ti.template()):
        """Substeps first .. first + count - 1 of a frame, each body in parallel with the others:
        match its clusters (match_cluster, with plastic flow), then pull its points (pull_point)
        into x_out, v_out. Bodies that never touch run the whole frame in one launch (x_out = x);
        with contacts it is one substep into the predicted state. plate_track[s] = (plate_y,
        plate_vy) at substep s."""
        for body in b.body_point_first:
            for s in range(first, first + count):
                plate_y, plate_vy = plate_track[s, 0], plate_track[s, 1]
                for c in range(b.body_cluster_first[body], b.body_cluster_first[body] + b.body_cluster_count[body]):
                    match_cluster(c, x, v, b, k, quadratic, plastic, plastic, preserve_area)
                for i in range(b.body_point_first[body], b.body_point_first[body] + b.body_point_count[body]):
                    x_out[i], v_out[i] = pull_point(i, x, v, b, k, plate_y, plate_vy, quadratic, ground, walls)

    @ti.kernel
    def measure_points(b: Bodies, x: ti.types.ndarray(), goals: ti.types.ndarray(), depth: ti.types.ndarray(),
                       k: Coefficients, plate_y: float, ground: ti.template(), walls: ti.template()):
        """Per point: its goal g_i and its deepest penetration of the boundaries."""
        for i in x:
            goals[i], _ = averaged_goal(i, x[i], b, quadratic)
            depth[i] = boundary_penetration(x[i], k.radius, k.half_width, plate_y, ground, walls)

    return type("Kernels", (), dict(match_clusters=match_clusters, advance_bodies=advance_bodies,
                                    measure_points=measure_points))
