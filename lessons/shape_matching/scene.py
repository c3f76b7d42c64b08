"""Shape matching: meshless deformations (Müller, Heidelberger, Teschner & Gross 2005).

"The model is attracted to a rest state" (the lecture). A body is a cloud of points with a rest
shape and no mesh. Every step each cluster of points finds the rotation R (and, in the softer modes,
the linear or quadratic deformation) that best maps its rest shape onto its current points; the
points' goals g_i are the rest shape so placed, and each point is pulled a fraction α of the way
towards its goal:

    v_i += α (g_i - x_i) / dt + dt f_ext / m_i,      x_i += dt v_i.

For α <= 1 this never overshoots, whatever dt: the method is unconditionally stable (README.md has
the analysis). Bodies meet the ground, the walls, a moving plate and each other (points of
different bodies through a uniform grid), with friction; the mouse drags single points.

Every launch costs ~50 µs on the CPU backend, so the work is fused: one kernel steps the bodies,
each in parallel with the others, matching its clusters and pulling its points. Bodies that never
touch run a whole frame in that one launch; with body-body contacts a substep is three launches:
step the bodies into a predicted state, sort the points into a grid, resolve the contacts.
"""
import math

import numpy as np
import taichi as ti

import sandbox
from sandbox import Param

from . import bodies

vec2 = sandbox.vec2
mat2 = sandbox.mat2

MODES = bodies.MODE_NAMES + ("all",)
RIGID, LINEAR, QUADRATIC = range(3)
LAYOUTS = ("drop", "row", "plate", "pile", "scrambled")
#: Area-preserving goals scale A by at most 1/sqrt(DET_MIN); plastic flow stops below det = DET_MIN.
DET_MIN = 0.1
#: Height of the plate when there is none.
NO_PLATE = 1e30


# -- formulas -----------------------------------------------------------------------------------
@ti.func
def centre_of_mass(first, count, members: ti.template(), m: ti.template(), shares: ti.template(),
                   x: ti.template()):
    """x_cm = Σ w_i x_i / Σ w_i over the points i = members[k], k = first .. first + count - 1, of
    one cluster, with w_i = m_i / n_i (n_i = shares[i], the number of clusters point i is in). With
    velocities for x it is the cluster's v_cm."""
    mass, x_sum = 0.0, vec2(0.0)
    for k in range(first, first + count):
        i = members[k]
        w = m[i] / shares[i]
        mass += w
        x_sum += w * x[i]
    return x_sum / mass


@ti.func
def moment_matrix(first, count, members: ti.template(), m: ti.template(), shares: ti.template(),
                  x: ti.template(), x_cm, x0: ti.template(), rest_cm):
    """A_pq = Σ w_i p_i q_iᵀ over the cluster's points (as in centre_of_mass), with the current
    offsets p_i = x_i − x_cm and the rest offsets q_i = x0_i − x0_cm (x0_cm = rest_cm)."""
    a_pq = mat2(0.0)
    for k in range(first, first + count):
        i = members[k]
        a_pq += m[i] / shares[i] * (x[i] - x_cm).outer_product(x0[i] - rest_cm)
    return a_pq


@ti.func
def optimal_rotation(a_pq):
    """R = [[c, -s], [s, c]] with (c, s) ∝ (A00 + A11, A10 - A01): the rotation that maximises
    tr(Rᵀ A_pq), i.e. the rotation factor of the polar decomposition A_pq = R S whenever det A_pq > 0.
    A proper rotation for every A_pq: a reflected one gives the nearest rotation, and A_pq = 0 (all
    points on one spot) gives R = I. Scaled by max(|c|, |s|) first, so no square can overflow."""
    c = a_pq[0, 0] + a_pq[1, 1]
    s = a_pq[1, 0] - a_pq[0, 1]
    big = ti.max(ti.abs(c), ti.abs(s))
    r = mat2([[1.0, 0.0], [0.0, 1.0]])
    if big > 0.0:
        c, s = c / big, s / big
        n = ti.sqrt(c * c + s * s)
        c, s = c / n, s / n
        r = mat2([[c, -s], [s, c]])
    return r


@ti.func
def goal_position(t, q, x_cm):
    """g = T q + x_cm: the rest offset q mapped by the goal matrix T (R, or the linear blend) and
    placed at the cluster's centre of mass."""
    return t @ q + x_cm


@ti.func
def linear_goal_matrix(a, r, beta: float, preserve_area: ti.template()):
    """T = β Â + (1 - β) R with Â = A / sqrt(det A), which keeps the rest area (det Â = 1), or Â = A.
    The scale 1/sqrt(det A) is capped at 1/sqrt(DET_MIN) (a nearly flat cluster would otherwise be
    blown up), and an inverted or flat cluster (det A <= 0) has no area to keep: Â = R there.
    Unlike R and A, Â is not a least-squares fit, and the pull towards it can pump energy into
    the body: the guarantee of stability does not cover it (see the tests and README.md)."""
    a_hat = a
    if ti.static(preserve_area):
        det = a.determinant()
        a_hat = r
        if det > 0.0:
            a_hat = a / ti.sqrt(ti.max(det, DET_MIN))
    return beta * a_hat + (1.0 - beta) * r


@ti.func
def quadratic_fit(a_pq, a_p2, at_qq: ti.template(), c):
    """Ã = [A_pq | A_p2] Ã_qq (2 × 5 times 5 × 5), returned as its linear block (2 × 2) and its
    quadratic block (2 × 3); A_p2 = Σ w p q̂ᵀ over the centred quadratic terms q̂."""
    lin = mat2(0.0)
    quad = ti.Matrix.zero(float, 2, 3)
    for row in ti.static(range(2)):
        for col in ti.static(range(5)):
            acc = 0.0
            for t in ti.static(range(5)):
                if ti.static(t < 2):
                    acc += a_pq[row, t] * at_qq[c, t, col]
                else:
                    acc += a_p2[row, t - 2] * at_qq[c, t, col]
            if ti.static(col < 2):
                lin[row, col] = acc
            else:
                quad[row, col - 2] = acc
    return lin, quad


@ti.func
def centred_quadratic_terms(q, q2_mean: ti.template(), c):
    """q̂ = (qx², qy², qx qy) - their weighted mean over cluster c (so that Σ w q̂ = 0)."""
    return ti.Vector([q.x * q.x - q2_mean[c, 0], q.y * q.y - q2_mean[c, 1], q.x * q.y - q2_mean[c, 2]],
                     dt=float)


@ti.func
def plastic_flow(a, s_p, dt: float, c_yield: float, c_creep: float, c_max: float):
    """The paper's plasticity on the plastic state S_p (rest offsets become S_p q): with the strain
    S = Rᵀ A (R = the rotation of A), if |S - I| > c_yield then S_p ← (I + dt c_creep (S - I)) S_p;
    then |S_p - I| is clamped to c_max and det S_p normalised to 1 (plastic flow keeps the area).
    |·| is the Frobenius norm. A degenerate A (det <= DET_MIN) leaves S_p as it was."""
    eye = mat2([[1.0, 0.0], [0.0, 1.0]])
    out = s_p
    if a.determinant() > DET_MIN:
        strain = optimal_rotation(a).transpose() @ a - eye
        flowed = s_p
        if strain.norm() > c_yield:
            flowed = (eye + dt * c_creep * strain) @ s_p
        excess = (flowed - eye).norm()
        if excess > c_max:
            flowed = eye + c_max * (flowed - eye) / excess
        det = flowed.determinant()
        if det > DET_MIN:
            out = flowed / ti.sqrt(det)
    return out


@ti.func
def cross(a, b):
    """The z component of a × b in the plane: a_x b_y - a_y b_x."""
    return a.x * b.y - a.y * b.x


@ti.func
def perp(omega, p):
    """ω ẑ × p = ω (-p_y, p_x): the velocity of offset p in a rotation at rate ω."""
    return omega * vec2(-p.y, p.x)


@ti.func
def goal_pull_velocity(v, x, g, alpha: float, dt: float, gravity: float):
    """v' = v + α (g - x)/dt + dt (0, -g_grav): the shape-matching pull plus gravity (the paper's
    eq. 3 with f_ext = m g). With x' = x + dt v', from rest x' = x + α (g - x): no overshoot."""
    return v + alpha * (g - x) / dt + dt * vec2(0.0, -gravity)


@ti.func
def damp_to_rigid(v, v_rigid, damping: float, dt: float):
    """v' = v + (1 - e^(-k dt)) (v_rigid - v): the velocity relaxes at rate k towards the rigid
    motion of its clusters, v_rigid = v_cm + ω × p, which has the same linear and angular momentum
    as the points: damping takes energy out of the deformation only."""
    return v + (1.0 - ti.exp(-damping * dt)) * (v_rigid - v)


@ti.func
def friction_slowdown(v_t, limit):
    """The tangential velocity v_t reduced by at most ``limit`` (Coulomb), never reversed."""
    return ti.math.sign(v_t) * ti.max(ti.abs(v_t) - limit, 0.0)


@ti.func
def collide_boundaries(x, v, radius: float, half_width: float, plate_y: float, plate_vy: float,
                       friction: float, ground: ti.template(), walls: ti.template()):
    """Project a point of radius r below the plate (y <= plate_y - r), out of the ground (y >= r)
    and inside the walls (|x| <= w/2 - r). Its velocity into a surface, v_n, is removed (the contact
    is inelastic; the plate's own velocity is kept) and its tangential velocity loses at most
    μ |v_n| (Coulomb friction on the contact impulse)."""
    if x.y > plate_y - radius:
        x.y = plate_y - radius
        if v.y > plate_vy:
            v.x = friction_slowdown(v.x, friction * (v.y - plate_vy))
            v.y = plate_vy
    if ti.static(ground):
        if x.y < radius:
            x.y = radius
            if v.y < 0.0:
                v.x = friction_slowdown(v.x, friction * -v.y)
                v.y = 0.0
    if ti.static(walls):
        for side in ti.static((-1.0, 1.0)):
            if side * x.x > half_width - radius:
                x.x = side * (half_width - radius)
                if side * v.x > 0.0:
                    v.y = friction_slowdown(v.y, friction * side * v.x)
                    v.x = 0.0
    return x, v


@ti.func
def boundary_penetration(x, radius: float, half_width: float, plate_y: float,
                         ground: ti.template(), walls: ti.template()):
    """How deep a point's disc reaches into the plate, the ground and the walls (m, >= 0)."""
    depth = ti.max(0.0, x.y + radius - plate_y)
    if ti.static(ground):
        depth = ti.max(depth, radius - x.y)
    if ti.static(walls):
        depth = ti.max(depth, ti.abs(x.x) + radius - half_width)
    return depth


@ti.func
def contact_response(xi, vi, xj, vj, mi: float, mj: float, side: float, radius: float, friction: float,
                     relaxation: float, dt: float):
    """Points i and j of different bodies closer than 2r, d = |x_i - x_j|, n = (x_i - x_j)/d: i
    takes its mass share m_j/(m_i + m_j) of the overlap, Δx_i = ω share (2r - d) n (j takes the
    rest when it gathers i: Jacobi, no atomics), and its velocity follows, Δv_i = Δx_i/dt, as in
    position-based dynamics. ω <= 1 under-relaxes: a point's contacts overlap in what they correct
    (two points below it both push it up), so in a deep pile their sum over-corrects and jitters.
    Friction: the tangential relative velocity loses at most μ |Δv_i|. Coincident points (d = 0,
    e.g. two points clamped into the same corner) are parted vertically, n = (0, side) with
    side = ±1 by the order of i and j, so that they never stick together."""
    dx, dv = vec2(0.0), vec2(0.0)
    offset = xi - xj
    d2 = offset.dot(offset)
    if d2 < 4.0 * radius * radius:
        d = ti.sqrt(d2)
        n = vec2(0.0, side)
        if d > 0.0:
            n = offset / d
        share = mj / (mi + mj)
        dx = relaxation * share * (2.0 * radius - d) * n
        dv = dx / dt
        rel = vi - vj
        tangential = rel - rel.dot(n) * n
        vt = tangential.norm()
        if vt > 0.0:
            dv -= ti.min(friction * dx.norm() / dt, share * vt) * tangential / vt
    return dx, dv


@ti.func
def cell_of(x, origin_x: float, cell: float, nx: int, ny: int):
    """Grid cell (a, b) = floor((x - origin)/h), clamped into the grid. Points closer than h end
    up in the same or adjacent cells, clamped or not, so the 3 × 3 cells around a point hold every
    neighbour within h = 2r."""
    a = ti.math.clamp(int(ti.floor((x.x - origin_x) / cell)), 0, nx - 1)
    b = ti.math.clamp(int(ti.floor(x.y / cell)), 0, ny - 1)
    return a, b


@ti.func
def cluster_goal(c, q, cm: ti.template(), linear: ti.template(), quad: ti.template(),
                 q2_mean: ti.template(), quadratic: ti.template()):
    """g = T q + x_cm for rest offset q in cluster c; quadratic: g = T q + T_2 q̂ + x_cm."""
    g = goal_position(linear[c], q, cm[c])
    if ti.static(quadratic):
        q_hat = centred_quadratic_terms(q, q2_mean, c)
        for row in ti.static(range(2)):
            for k in ti.static(range(3)):
                g[row] += quad[c, row, k] * q_hat[k]
    return g


@ti.func
def averaged_goal(i, xi, x0: ti.template(), point_first: ti.template(), shares: ti.template(),
                  point_clusters: ti.template(), rest_cm: ti.template(), cm: ti.template(),
                  linear: ti.template(), quad: ti.template(), q2_mean: ti.template(),
                  vcm: ti.template(), omega: ti.template(), quadratic: ti.template()):
    """g_i = (1/n_i) Σ_c g_ic, the mean of the goals of the n_i clusters point i belongs to, and
    the mean rigid velocity (1/n_i) Σ_c (v_cm,c + ω_c × (x_i - x_cm,c)) of those clusters."""
    g = vec2(0.0)
    v_rigid = vec2(0.0)
    n = shares[i]
    for k in range(point_first[i], point_first[i] + n):
        c = point_clusters[k]
        g += cluster_goal(c, x0[i] - rest_cm[c], cm, linear, quad, q2_mean, quadratic)
        v_rigid += vcm[c] + perp(omega[c], xi - cm[c])
    return g / n, v_rigid / n


# -- one cluster, one point: the steps that the kernels loop over -------------------------------
@ti.func
def match_cluster(c, x: ti.template(), v: ti.template(), x0: ti.template(), m: ti.template(),
                  shares: ti.template(), members: ti.template(), member_first: ti.template(),
                  member_count: ti.template(), cluster_mode: ti.template(), rest_cm: ti.template(),
                  a_qq: ti.template(), q2_mean: ti.template(), at_qq: ti.template(),
                  plastic_state: ti.template(), cm: ti.template(), linear: ti.template(),
                  quad: ti.template(), rot: ti.template(), vcm: ti.template(), omega: ti.template(),
                  quadratic: ti.template(), plastic: ti.template(), flow: ti.template(),
                  preserve_area: ti.template(), beta: float, dt: float, c_yield: float, c_creep: float,
                  c_max: float):
    """Cluster c, summing its own points in order (deterministic, no atomics): the centre of mass
    x_cm = Σ w x / Σ w, A_pq = Σ w p qᵀ (p = x - x_cm, q = x0 - x0_cm), R, the goal matrices, and
    the rigid motion v_cm, ω = Σ w p × (v - v_cm) / Σ w |p|² for the damping. A point in n clusters
    weighs w = m/n in each, which makes the averaged goals keep momentum exactly."""
    first, count = member_first[c], member_count[c]
    x_cm = centre_of_mass(first, count, members, m, shares, x)
    v_cm = centre_of_mass(first, count, members, m, shares, v)
    a_pq = moment_matrix(first, count, members, m, shares, x, x_cm, x0, rest_cm[c])
    a_p2 = ti.Matrix.zero(float, 2, 3)
    spin, inertia = 0.0, 0.0
    for k in range(first, first + count):
        i = members[k]
        w = m[i] / shares[i]
        p = x[i] - x_cm
        q = x0[i] - rest_cm[c]
        if ti.static(quadratic):
            a_p2 += w * p.outer_product(centred_quadratic_terms(q, q2_mean, c))
        spin += w * cross(p, v[i] - v_cm)
        inertia += w * p.dot(p)
    # The plastic rest shape is q' = S_p q: A_pq' = A_pq S_pᵀ and A_q'q' = S_p^-ᵀ A_qq S_p^-1.
    s_p = mat2([[1.0, 0.0], [0.0, 1.0]])
    if ti.static(plastic):
        s_p = plastic_state[c]
    a_pq_p = a_pq @ s_p.transpose()
    r = optimal_rotation(a_pq_p)
    goal = r
    quad_goal = ti.Matrix.zero(float, 2, 3)
    if ti.static(plastic):
        s_inv = s_p.inverse()
        a = a_pq_p @ s_inv.transpose() @ a_qq[c] @ s_inv
        if cluster_mode[c] == LINEAR:
            goal = linear_goal_matrix(a, r, beta, preserve_area)
        if ti.static(flow):
            plastic_state[c] = plastic_flow(a, s_p, dt, c_yield, c_creep, c_max)
    else:
        if cluster_mode[c] == LINEAR:
            goal = linear_goal_matrix(a_pq @ a_qq[c], r, beta, preserve_area)
    if ti.static(quadratic):
        if cluster_mode[c] == QUADRATIC:
            lin, quad_fit = quadratic_fit(a_pq, a_p2, at_qq, c)
            goal = beta * lin + (1.0 - beta) * r
            quad_goal = beta * quad_fit
        for row in ti.static(range(2)):
            for k in ti.static(range(3)):
                quad[c, row, k] = quad_goal[row, k]
    cm[c] = x_cm
    linear[c] = goal @ s_p  # g = T q' + x_cm = T S_p q + x_cm
    rot[c] = r
    vcm[c] = v_cm
    omega[c] = spin / inertia if inertia > 0.0 else 0.0


@ti.func
def pull_point(i, x: ti.template(), v: ti.template(), x0: ti.template(), point_first: ti.template(),
               shares: ti.template(), point_clusters: ti.template(), rest_cm: ti.template(),
               cm: ti.template(), linear: ti.template(), quad: ti.template(), q2_mean: ti.template(),
               vcm: ti.template(), omega: ti.template(), quadratic: ti.template(), ground: ti.template(),
               walls: ti.template(), alpha: float, dt: float, gravity: float, damping: float,
               radius: float, half_width: float, plate_y: float, plate_vy: float, friction: float,
               drag_index: int, drag_x: float, drag_y: float):
    """Point i: damping, the goal pull and gravity, the mouse, the step x += dt v and the
    boundaries; returns the new (x_i, v_i). Reads only its own point and the clusters."""
    xi, vi = x[i], v[i]
    g, v_rigid = averaged_goal(i, xi, x0, point_first, shares, point_clusters, rest_cm, cm, linear,
                               quad, q2_mean, vcm, omega, quadratic)
    vi = damp_to_rigid(vi, v_rigid, damping, dt)
    vi = goal_pull_velocity(vi, xi, g, alpha, dt, gravity)
    if i == drag_index:
        vi = (vec2(drag_x, drag_y) - xi) / dt
    return collide_boundaries(xi + dt * vi, vi, radius, half_width, plate_y, plate_vy, friction, ground, walls)


# -- kernels ----------------------------------------------------------------------------------
@ti.kernel
def match_clusters(x: ti.types.ndarray(), v: ti.types.ndarray(), x0: ti.types.ndarray(),
                   m: ti.types.ndarray(), shares: ti.types.ndarray(), members: ti.types.ndarray(),
                   member_first: ti.types.ndarray(), member_count: ti.types.ndarray(),
                   cluster_mode: ti.types.ndarray(), rest_cm: ti.types.ndarray(), a_qq: ti.types.ndarray(),
                   q2_mean: ti.types.ndarray(), at_qq: ti.types.ndarray(),
                   plastic_state: ti.types.ndarray(), cm: ti.types.ndarray(), linear: ti.types.ndarray(),
                   quad: ti.types.ndarray(), rot: ti.types.ndarray(), vcm: ti.types.ndarray(),
                   omega: ti.types.ndarray(), quadratic: ti.template(), plastic: ti.template(),
                   flow: ti.template(), preserve_area: ti.template(), beta: float, dt: float,
                   c_yield: float, c_creep: float, c_max: float):
    """Every cluster matched to the current points (see match_cluster); for the measurements."""
    for c in cm:
        match_cluster(c, x, v, x0, m, shares, members, member_first, member_count, cluster_mode, rest_cm,
                      a_qq, q2_mean, at_qq, plastic_state, cm, linear, quad, rot, vcm, omega, quadratic,
                      plastic, flow, preserve_area, beta, dt, c_yield, c_creep, c_max)


@ti.kernel
def advance_bodies(x: ti.types.ndarray(), v: ti.types.ndarray(), x_out: ti.types.ndarray(),
                   v_out: ti.types.ndarray(), x0: ti.types.ndarray(),
                   m: ti.types.ndarray(), shares: ti.types.ndarray(), members: ti.types.ndarray(),
                   member_first: ti.types.ndarray(), member_count: ti.types.ndarray(),
                   cluster_mode: ti.types.ndarray(), rest_cm: ti.types.ndarray(), a_qq: ti.types.ndarray(),
                   q2_mean: ti.types.ndarray(), at_qq: ti.types.ndarray(),
                   plastic_state: ti.types.ndarray(), cm: ti.types.ndarray(), linear: ti.types.ndarray(),
                   quad: ti.types.ndarray(), rot: ti.types.ndarray(), vcm: ti.types.ndarray(),
                   omega: ti.types.ndarray(), point_first: ti.types.ndarray(),
                   point_clusters: ti.types.ndarray(), body_point_first: ti.types.ndarray(),
                   body_point_count: ti.types.ndarray(), body_cluster_first: ti.types.ndarray(),
                   body_cluster_count: ti.types.ndarray(), plate_track: ti.types.ndarray(),
                   quadratic: ti.template(), plastic: ti.template(), flow: ti.template(),
                   preserve_area: ti.template(), ground: ti.template(), walls: ti.template(), beta: float,
                   dt: float, c_yield: float, c_creep: float, c_max: float, alpha: float, gravity: float,
                   damping: float, radius: float, half_width: float, friction: float, first: int,
                   count: int, drag_index: int, drag_x: float, drag_y: float):
    """Substeps first .. first + count - 1 of a frame, each body in parallel with the others:
    match its clusters (match_cluster), then pull its points (pull_point) into x_out, v_out. Bodies
    that never touch run the whole frame in one launch (x_out = x); with contacts it is one substep
    into the predicted state. plate_track[s] = (plate_y, plate_vy) at substep s."""
    for b in body_point_first:
        for s in range(first, first + count):
            plate_y, plate_vy = plate_track[s, 0], plate_track[s, 1]
            for c in range(body_cluster_first[b], body_cluster_first[b] + body_cluster_count[b]):
                match_cluster(c, x, v, x0, m, shares, members, member_first, member_count, cluster_mode,
                              rest_cm, a_qq, q2_mean, at_qq, plastic_state, cm, linear, quad, rot, vcm,
                              omega, quadratic, plastic, flow, preserve_area, beta, dt, c_yield, c_creep,
                              c_max)
            for i in range(body_point_first[b], body_point_first[b] + body_point_count[b]):
                x_out[i], v_out[i] = pull_point(i, x, v, x0, point_first, shares, point_clusters, rest_cm,
                                                cm, linear, quad, q2_mean, vcm, omega, quadratic, ground, walls,
                                                alpha, dt, gravity, damping, radius, half_width, plate_y,
                                                plate_vy, friction, drag_index, drag_x, drag_y)


@ti.kernel
def sort_into_cells(x: ti.types.ndarray(), cell_first: ti.types.ndarray(), cell_count: ti.types.ndarray(),
                    sorted_points: ti.types.ndarray(), origin_x: float, cell: float, nx: int, ny: int):
    """Counting sort of the points by grid cell, in one serial pass (a single outer iteration), so
    each cell lists its points in index order and the gathers that read it sum in a fixed order."""
    for _ in range(1):
        for c in range(nx * ny):
            cell_count[c] = 0
        for i in range(x.shape[0]):
            a, b = cell_of(x[i], origin_x, cell, nx, ny)
            cell_count[a * ny + b] += 1
        total = 0
        for c in range(nx * ny):
            cell_first[c] = total
            total += cell_count[c]
            cell_count[c] = 0
        for i in range(x.shape[0]):
            a, b = cell_of(x[i], origin_x, cell, nx, ny)
            c = a * ny + b
            sorted_points[cell_first[c] + cell_count[c]] = i
            cell_count[c] += 1


@ti.kernel
def collide_bodies(x_pred: ti.types.ndarray(), v_pred: ti.types.ndarray(), x: ti.types.ndarray(),
                   v: ti.types.ndarray(), m: ti.types.ndarray(), body: ti.types.ndarray(),
                   cell_first: ti.types.ndarray(), cell_count: ti.types.ndarray(),
                   sorted_points: ti.types.ndarray(), ground: ti.template(), walls: ti.template(),
                   dt: float, radius: float, half_width: float, plate_y: float, plate_vy: float,
                   friction: float, relaxation: float, origin_x: float, cell: float, nx: int, ny: int):
    """Per point, gathered from the 3 × 3 cells around it: the contact responses with the points of
    other bodies, added to the predicted state (Jacobi: read x_pred, write x); then the boundaries.
    The pushes are summed, so stacks hold, but capped at the point's radius per substep, so a
    point wedged among many (bodies started inside each other) is not thrown out by all at once."""
    for i in x_pred:
        xi, vi = x_pred[i], v_pred[i]
        dx, dv = vec2(0.0), vec2(0.0)
        a, b = cell_of(xi, origin_x, cell, nx, ny)
        for da, db in ti.static(ti.ndrange((-1, 2), (-1, 2))):
            if 0 <= a + da < nx and 0 <= b + db < ny:
                c = (a + da) * ny + b + db
                for k in range(cell_first[c], cell_first[c] + cell_count[c]):
                    j = sorted_points[k]
                    if body[j] != body[i]:
                        ddx, ddv = contact_response(xi, vi, x_pred[j], v_pred[j], m[i], m[j],
                                                    1.0 if i > j else -1.0, radius, friction, relaxation, dt)
                        dx += ddx
                        dv += ddv
        push = dx.norm()
        if push > radius:
            dx *= radius / push
            dv *= radius / push
        x[i], v[i] = collide_boundaries(xi + dx, vi + dv, radius, half_width, plate_y, plate_vy, friction,
                                        ground, walls)


@ti.kernel
def measure_points(x: ti.types.ndarray(), goals: ti.types.ndarray(), depth: ti.types.ndarray(),
                   x0: ti.types.ndarray(), point_first: ti.types.ndarray(), shares: ti.types.ndarray(),
                   point_clusters: ti.types.ndarray(), rest_cm: ti.types.ndarray(), cm: ti.types.ndarray(),
                   linear: ti.types.ndarray(), quad: ti.types.ndarray(), q2_mean: ti.types.ndarray(),
                   vcm: ti.types.ndarray(), omega: ti.types.ndarray(), body: ti.types.ndarray(),
                   cell_first: ti.types.ndarray(), cell_count: ti.types.ndarray(),
                   sorted_points: ti.types.ndarray(), quadratic: ti.template(), ground: ti.template(),
                   walls: ti.template(), contacts: ti.template(), radius: float, half_width: float,
                   plate_y: float, origin_x: float, cell: float, nx: int, ny: int):
    """Per point: its goal g_i and its deepest penetration (boundaries; other bodies' points)."""
    for i in x:
        xi = x[i]
        goals[i], _ = averaged_goal(i, xi, x0, point_first, shares, point_clusters, rest_cm, cm, linear,
                                    quad, q2_mean, vcm, omega, quadratic)
        deepest = boundary_penetration(xi, radius, half_width, plate_y, ground, walls)
        if ti.static(contacts):
            a, b = cell_of(xi, origin_x, cell, nx, ny)
            for da, db in ti.static(ti.ndrange((-1, 2), (-1, 2))):
                if 0 <= a + da < nx and 0 <= b + db < ny:
                    c = (a + da) * ny + b + db
                    for k in range(cell_first[c], cell_first[c] + cell_count[c]):
                        j = sorted_points[k]
                        if body[j] != body[i]:
                            deepest = ti.max(deepest, 2.0 * radius - (xi - x[j]).norm())
        depth[i] = deepest


# -- the scene ----------------------------------------------------------------------------------
@sandbox.register("shape_matching")
class ShapeMatching(sandbox.Scene):
    """Meshless deformable bodies: point clouds pulled towards their best-matched rest shapes."""

    PARAMS = (
        Param("layout", "drop", "how the bodies start: drop (a few shapes dropped), row (identical bars "
              "side by side), plate (boxes under a plate), pile (boxes stacked over a box), scrambled "
              "(scrambled, collapsed and mirrored points)", choices=LAYOUTS),
        Param("bodies", 8, "number of bodies", low=1, high=100_000),
        Param("body_size", 0.6, "width of a body", "m", low=0.0, high=100.0, low_open=True),
        Param("mode", "linear", "goals: rigid (R q), linear (β A + (1 - β) R), quadratic (β Ã + (1 - β) R̃, "
              "the 5-term basis), all (bodies take the three in turn)", choices=MODES),
        Param("alpha", 0.3, "stiffness α: the fraction of the way to its goal a point is pulled per substep",
              low=0.0, high=1.0, interactive=True),
        Param("beta", 0.5, "β: the share of the linear or quadratic fit in the goals (0: rigid)",
              low=0.0, high=1.0, interactive=True),
        Param("preserve_area", True, "linear goals use A / sqrt(det A), which keeps the area"),
        Param("clusters", 1, "k: each body is matched as k × k overlapping clusters whose goals are "
              "averaged (1: one cluster per body)", low=1, high=8),
        Param("plasticity", False, "plastic flow of the rest shapes (rigid and linear modes)"),
        Param("c_yield", 0.05, "plasticity: strain |S - I| above which the rest shape flows", low=0.0, high=10.0),
        Param("c_creep", 20.0, "plasticity: rate of the flow", "1/s", low=0.0, high=1e6),
        Param("c_max", 0.6, "plasticity: largest plastic strain |S_p - I|", low=0.0, high=10.0),
        Param("dt", 1 / 300, "seconds per substep", "s", low=0.0, high=1.0, low_open=True),
        Param("substeps", 10, "substeps per frame", low=1, high=100_000),
        Param("gravity", 9.81, "gravitational acceleration (downward)", "m/s²", low=0.0, high=1000.0,
              interactive=True),
        Param("damping", 1.0, "rate k at which velocities relax to their clusters' rigid motion",
              "1/s", low=0.0, high=1e6, interactive=True),
        Param("mass", 0.01, "mass of each point", "kg", low=0.0, high=1e6, low_open=True),
        Param("radius", 0.025, "radius of a point: the lattice pitch and contact distance are 2r", "m",
              low=0.0, high=10.0, low_open=True),
        Param("friction", 0.5, "Coulomb friction coefficient of every contact", low=0.0, high=10.0,
              interactive=True),
        Param("ground", True, "collide with the ground y = 0"),
        Param("walls", True, "collide with walls at x = ±box_width/2"),
        Param("collisions", True, "collisions between bodies (points of different bodies, uniform grid)"),
        Param("contact_relaxation", 1.0, "ω: the share of each body-body overlap a substep removes (< 1 "
              "calms deep piles)", low=0.0, high=1.0, low_open=True),
        Param("box_width", 3.0, "distance between the walls", "m", low=0.0, high=1e4, low_open=True),
        Param("box_height", 3.0, "height of the box: the view and the collision grid", "m", low=0.0,
              high=1e4, low_open=True),
        Param("squash", 0.6, "plate layout: the share of the body's height the plate presses out",
              low=0.0, high=0.9),
        Param("press_time", 0.5, "plate layout: seconds the plate takes to press; it holds as long, "
              "rises as long and is withdrawn", "s", low=0.0, high=100.0, low_open=True),
    )
    PRESETS = {
        "default": {},
        "modes": dict(layout="row", bodies=3, mode="all", body_size=1.0, alpha=0.2, beta=0.8, damping=3.0,
                      preserve_area=False, box_width=4.5, box_height=2.5),
        "squash": dict(layout="plate", bodies=1, body_size=0.8, collisions=False, alpha=0.5, beta=0.3,
                       damping=20.0, box_height=1.5),
        "pile": dict(layout="pile", bodies=200, body_size=0.32, radius=0.02, box_width=6.0, box_height=8.0,
                     dt=1 / 600, alpha=0.3, beta=0.3, substeps=20, contact_relaxation=0.7),
        "extreme": dict(layout="scrambled", bodies=12, mode="all", alpha=1.0, dt=0.05, substeps=1,
                        beta=0.5, preserve_area=False),
        "plastic": dict(layout="plate", bodies=1, body_size=0.8, collisions=False, alpha=0.5, beta=0.3,
                        damping=20.0, box_height=1.5, plasticity=True, clusters=3),
    }
    PRESET_DOCS = {
        "default": "a few jelly shapes (box, disc, triangle, L, ring) dropped on the ground",
        "modes": "the same bar dropped in rigid, linear and quadratic mode side by side",
        "squash": "a box squashed flat by a plate and released: it recovers its rest shape",
        "pile": "200 boxes of 64 points each falling into a box",
        "extreme": "scrambled, collapsed and mirrored bodies, α = 1, dt = 0.05 s (15× the default): nothing explodes",
        "plastic": "the squash with plastic clusters: the dent stays",
    }
    METRICS = {
        "time": "simulated seconds",
        "energy.kinetic": "Σ m |v|²/2 (J)",
        "energy.potential": "Σ m g y (J)",
        "energy.elastic": "Σ m α |g - x|² / (2 dt²): the potential of the pull (exact for one rigid cluster) (J)",
        "energy.total": "kinetic + potential + elastic (J)",
        "momentum.x": "Σ m v_x (kg m/s)",
        "momentum.y": "Σ m v_y (kg m/s)",
        "angular_momentum": "Σ m x × v about the origin (kg m²/s)",
        "shape.rms_error": "RMS over the points of |g - x| / s, s the RMS radius of the point's rest body",
        "shape.rest_rms_error": "the same against the original rest shape of each body, rigidly fitted",
        "penetration.max": "deepest overlap of a point with the ground, walls, plate or another body (m)",
        "rotation.max_error": "max over clusters of |RᵀR - I| and |det R - 1| (0: R is a rotation)",
    }
    grab_radius = 0.1

    # -- parameters ---------------------------------------------------------------------------
    def validate(self, p):
        spacing = 2 * p.radius
        fewest = min(len(bodies.shape_points(s, p.body_size, spacing)) for s in set(bodies.layout_shapes(p)))
        if fewest < 3:
            raise sandbox.ParamError(
                f"body_size={p.body_size:g} with radius={p.radius:g} gives bodies of {fewest} point(s); "
                f"a body needs at least 3 (points lie 2·radius apart)")
        if p.plasticity and p.mode in ("quadratic", "all"):
            raise sandbox.ParamError(f"plasticity=True is not allowed with mode={p.mode}; "
                                     "plasticity works with mode rigid or linear")
        if p.layout == "plate" and not p.ground:
            raise sandbox.ParamError("layout=plate needs ground=True: the plate presses against the ground")
        if p.layout == "plate" and bodies.column_count(p.box_width, p.body_size, p.bodies) < p.bodies:
            raise sandbox.ParamError(f"bodies={p.bodies} do not fit side by side under the plate in "
                                     f"box_width={p.box_width:g}; layout=plate needs box_width >= "
                                     f"{1.3 * p.body_size * p.bodies:g}")

    @property
    def energy_growth(self):
        # From rest at α = 1 the pull alone trades elastic for kinetic energy with a peak of 2× the
        # start; a pressing plate does work on the body, so then only finiteness is checked.
        return None if self.p.layout == "plate" else 1.5

    @property
    def view(self):
        w = self.p.box_width / 2
        return (-w - 0.05, -0.05 * self.p.box_height, w + 0.05, self.p.box_height)

    # -- model --------------------------------------------------------------------------------
    def build(self):
        p = self.p
        rng = np.random.default_rng(sandbox.settings()["seed"])
        placed = bodies.place(p, rng)
        modes = bodies.body_modes(p, len(placed))
        rest = np.concatenate([r for r, _, _ in placed])
        self.initial_x = np.concatenate([x for _, x, _ in placed])
        self.initial_v = np.concatenate([v for _, _, v in placed])
        counts = np.array([len(r) for r, _, _ in placed])
        self.body_first = np.concatenate([[0], np.cumsum(counts)[:-1]])
        body = np.repeat(np.arange(len(placed)), counts)
        n = len(rest)
        mass = np.full(n, p.mass)

        # Clusters (point indices), their modes, and each point's list of clusters.
        clusters, cluster_modes = [], []
        for b, first in enumerate(self.body_first):
            for c in bodies.clusters_of(rest[first:first + counts[b]], p.clusters):
                clusters.append(c + first)
                cluster_modes.append(modes[b])
        shares = np.bincount(np.concatenate(clusters), minlength=n)
        point_clusters = [[] for _ in range(n)]
        for c, members in enumerate(clusters):
            for i in members:
                point_clusters[i].append(c)
        self.quadratic = QUADRATIC in cluster_modes
        data = [bodies.rest_matrices(rest, mass, members, shares, self.quadratic) for members in clusters]

        fl = sandbox.runtime.np_float()
        nc = len(clusters)
        self.n_points, self.n_clusters = n, nc

        def upload(name, values, dtype="float"):
            values = np.asarray(values)
            arr = self.array(name, values.shape[:1] + (values.shape[1:] if dtype == "float" else ()), dtype)
            arr.from_numpy(values.astype(np.int32 if dtype.startswith("i") else fl))
            return arr

        def absent(dtype="float", ndim=1):
            # A feature that is off gets a one-element stand-in: kernels compile the branch out.
            return ti.ndarray(dtype={"float": sandbox.runtime.float_dtype(), "mat2": mat2}[dtype], shape=(1,) * ndim)

        # State.
        self.x = self.array("x", n, "vec2")
        self.v = self.array("v", n, "vec2")
        # Model: rest shape, masses, clusters (both directions of the membership relation).
        self.x0 = upload("x0", rest, "vec2")
        self.m = upload("m", mass)
        self.shares = upload("shares", shares, "int")
        self.point_first = upload("point_first", np.concatenate([[0], np.cumsum(shares)[:-1]]), "int")
        self.point_clusters = upload("point_clusters", np.concatenate(point_clusters), "int")
        self.members = upload("members", np.concatenate(clusters), "int")
        sizes = np.array([len(c) for c in clusters])
        self.member_first = upload("member_first", np.concatenate([[0], np.cumsum(sizes)[:-1]]), "int")
        self.member_count = upload("member_count", sizes, "int")
        self.cluster_mode = upload("cluster_mode", cluster_modes, "int")
        self.rest_cm = upload("rest_cm", [d[0] for d in data], "vec2")
        self.a_qq = upload("a_qq", [d[1] for d in data], "mat2")
        if self.quadratic:
            self.q2_mean = upload("q2_mean", [d[2] for d in data])
            self.at_qq = upload("at_qq", [d[3] for d in data])
            self.quad = self.array("quad", (nc, 2, 3))
        else:
            self.q2_mean, self.at_qq, self.quad = absent(ndim=2), absent(ndim=3), absent(ndim=3)
        self.plastic_state = self.array("plastic_state", nc, "mat2") if p.plasticity else absent("mat2")
        # Per-cluster results of the matching.
        self.cm = self.array("cm", nc, "vec2")
        self.linear = self.array("linear", nc, "mat2")
        self.rot = self.array("rot", nc, "mat2")
        self.vcm = self.array("vcm", nc, "vec2")
        self.omega = self.array("omega", nc)
        # Measurements.
        self.goal_x = self.array("goals", n, "vec2")
        self.depth = self.array("depth", n)
        # Body-body contacts need a predicted state and the grid.
        self.cell = 2 * p.radius
        self.nx = max(1, math.ceil(p.box_width / self.cell))
        self.ny = max(1, math.ceil(p.box_height / self.cell))
        self.body = upload("body", body, "int") if p.collisions else absent()
        # Per-body ranges: every substep runs body by body (advance_bodies).
        self.body_point_first = upload("body_point_first", self.body_first, "int")
        self.body_point_count = upload("body_point_count", counts, "int")
        body_clusters = np.bincount([body[c[0]] for c in clusters], minlength=len(placed))
        self.body_cluster_first = upload("body_cluster_first", np.concatenate([[0], np.cumsum(body_clusters)[:-1]]),
                                         "int")
        self.body_cluster_count = upload("body_cluster_count", body_clusters, "int")
        self.plate_track = self.array("plate_track", (p.substeps, 2))
        if p.collisions:
            self.x_pred = self.array("x_pred", n, "vec2")
            self.v_pred = self.array("v_pred", n, "vec2")
            self.cell_first = self.array("cell_first", self.nx * self.ny, "int")
            self.cell_count = self.array("cell_count", self.nx * self.ny, "int")
            self.sorted_points = self.array("sorted_points", n, "int")
        else:
            self.cell_first = self.cell_count = self.sorted_points = absent()
        # For the rest-shape error, in NumPy: each body's rest offsets and squared RMS radius.
        self.rest_offsets = rest - np.repeat(np.add.reduceat(rest, self.body_first) / counts[:, None], counts, axis=0)
        self.body_size2 = np.repeat(np.add.reduceat((self.rest_offsets ** 2).sum(axis=1), self.body_first) / counts,
                                    counts)
        self.body_index = body
        self.body_top = float(self.initial_x[:, 1].max() + p.radius)

    def initialize(self):
        fl = sandbox.runtime.np_float()
        self.x.from_numpy(self.initial_x.astype(fl))
        self.v.from_numpy(self.initial_v.astype(fl))
        if self.p.plasticity:
            self.plastic_state.from_numpy(np.tile(np.eye(2), (self.n_clusters, 1, 1)).astype(fl))

    # -- stepping -----------------------------------------------------------------------------
    def plate(self, t):
        """The height and velocity of the plate's underside at time t: it presses down over
        press_time, holds as long, rises back as slowly (so the body gives back the energy of the
        squash to the plate rather than leaping) and is then withdrawn (NO_PLATE)."""
        p = self.p
        T = p.press_time
        if p.layout != "plate" or p.squash == 0.0 or t >= 3 * T:
            return NO_PLATE, 0.0
        depth = p.squash * self.body_top
        if t < T:
            return self.body_top - depth * t / T, -depth / T
        if t < 2 * T:
            return self.body_top - depth, 0.0
        return self.body_top - depth * (3 * T - t) / T, depth / T

    def match(self):
        """Match every cluster to the current positions (cm, goal matrices, R, rigid motion), for
        measuring: the plastic state is left as it is."""
        p = self.p
        match_clusters(self.x, self.v, self.x0, self.m, self.shares, self.members, self.member_first,
                       self.member_count, self.cluster_mode, self.rest_cm, self.a_qq, self.q2_mean,
                       self.at_qq, self.plastic_state, self.cm, self.linear, self.quad, self.rot, self.vcm,
                       self.omega, self.quadratic, p.plasticity, False, p.preserve_area, p.beta, p.dt,
                       p.c_yield, p.c_creep, p.c_max)

    def sort(self, x):
        sort_into_cells(x, self.cell_first, self.cell_count, self.sorted_points, -self.p.box_width / 2,
                        self.cell, self.nx, self.ny)

    def step_bodies(self, first, count, x_out, v_out):
        """Substeps first .. first + count - 1 of this frame, body by body, into (x_out, v_out)."""
        p = self.p
        advance_bodies(self.x, self.v, x_out, v_out, self.x0, self.m, self.shares, self.members,
                       self.member_first, self.member_count, self.cluster_mode, self.rest_cm, self.a_qq,
                       self.q2_mean, self.at_qq, self.plastic_state, self.cm, self.linear, self.quad, self.rot,
                       self.vcm, self.omega, self.point_first, self.point_clusters, self.body_point_first,
                       self.body_point_count, self.body_cluster_first, self.body_cluster_count, self.plate_track,
                       self.quadratic, p.plasticity, p.plasticity, p.preserve_area, p.ground, p.walls, p.beta,
                       p.dt, p.c_yield, p.c_creep, p.c_max, p.alpha, p.gravity, p.damping, p.radius,
                       p.box_width / 2, p.friction, first, count, self.drag_index, float(self.drag_target[0]),
                       float(self.drag_target[1]))

    def collide(self, t):
        """The predicted state's body-body contacts resolved into the state (x, v)."""
        p = self.p
        plate_y, plate_vy = self.plate(t)
        collide_bodies(self.x_pred, self.v_pred, self.x, self.v, self.m, self.body, self.cell_first,
                       self.cell_count, self.sorted_points, p.ground, p.walls, p.dt, p.radius, p.box_width / 2,
                       plate_y, plate_vy, p.friction, p.contact_relaxation, -p.box_width / 2, self.cell,
                       self.nx, self.ny)

    def substep_with_contacts(self, s, t):
        """Substep s of the frame (at time t) with body-body contacts: three launches."""
        self.step_bodies(s, 1, self.x_pred, self.v_pred)
        self.sort(self.x_pred)
        self.collide(t)

    def advance(self):
        p = self.p
        times = self.time + p.dt * np.arange(p.substeps)
        self.plate_track.from_numpy(np.array([self.plate(t) for t in times], dtype=sandbox.runtime.np_float()))
        if p.collisions:
            for s, t in enumerate(times):
                self.substep_with_contacts(s, t)
        else:
            self.step_bodies(0, p.substeps, self.x, self.v)  # the whole frame in one launch
        return p.substeps * p.dt

    # -- measuring ----------------------------------------------------------------------------
    def goals(self):
        """The goal positions g (N, 2) of the current state, and each point's deepest penetration."""
        p = self.p
        self.match()
        if p.collisions:
            self.sort(self.x)
        measure_points(self.x, self.goal_x, self.depth, self.x0, self.point_first, self.shares,
                       self.point_clusters, self.rest_cm, self.cm, self.linear, self.quad, self.q2_mean,
                       self.vcm, self.omega, self.body, self.cell_first, self.cell_count, self.sorted_points,
                       self.quadratic, p.ground, p.walls, p.collisions, p.radius, p.box_width / 2,
                       self.plate(self.time)[0], -p.box_width / 2, self.cell, self.nx, self.ny)
        return self.goal_x.to_numpy().astype(np.float64)

    def rotations(self):
        """R of every cluster for the current state, (C, 2, 2)."""
        self.match()
        return self.rot.to_numpy().astype(np.float64)

    def rest_fit_error(self, x):
        """Per point |x - (R q + x_cm)| against each body's original rest shape q, R and x_cm the
        best rigid fit (the same closed-form R as the kernels), (N,)."""
        counts = np.diff(np.append(self.body_first, len(x)))
        x_cm = np.repeat(np.add.reduceat(x, self.body_first) / counts[:, None], counts, axis=0)
        p, q = x - x_cm, self.rest_offsets
        a = np.add.reduceat(p[:, :, None] * q[:, None, :], self.body_first)
        c, s = a[:, 0, 0] + a[:, 1, 1], a[:, 1, 0] - a[:, 0, 1]
        n = np.hypot(c, s)
        c, s = np.where(n > 0, c / np.where(n > 0, n, 1), 1.0), np.where(n > 0, s / np.where(n > 0, n, 1), 0.0)
        c, s = np.repeat(c, counts), np.repeat(s, counts)
        fitted = np.stack([c * q[:, 0] - s * q[:, 1], s * q[:, 0] + c * q[:, 1]], axis=1)
        return np.linalg.norm(p - fitted, axis=1)

    def measure(self):
        p = self.p
        g = self.goals()
        x, v = self.x.to_numpy().astype(np.float64), self.v.to_numpy().astype(np.float64)
        m = np.full(len(x), p.mass)
        gap2 = ((g - x) ** 2).sum(axis=1)
        kinetic = 0.5 * m @ (v ** 2).sum(axis=1)
        potential = p.gravity * m @ x[:, 1]
        elastic = 0.5 * p.alpha / p.dt ** 2 * m @ gap2
        r = self.rot.to_numpy().astype(np.float64)
        orth = np.abs(np.einsum("cki,ckj->cij", r, r) - np.eye(2)).max(axis=(1, 2))
        det = np.abs(np.linalg.det(r) - 1.0)
        return {
            "energy.kinetic": kinetic, "energy.potential": potential, "energy.elastic": elastic,
            "energy.total": kinetic + potential + elastic,
            "momentum.x": m @ v[:, 0], "momentum.y": m @ v[:, 1],
            "angular_momentum": m @ (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]),
            "shape.rms_error": math.sqrt(m @ (gap2 / self.body_size2) / m.sum()),
            "shape.rest_rms_error": math.sqrt(m @ (self.rest_fit_error(x) ** 2 / self.body_size2) / m.sum()),
            "penetration.max": float(max(0.0, self.depth.to_numpy().max())),
            "rotation.max_error": float(max(orth.max(), det.max())),
        }

    def energy_scale(self):
        # The work of lifting every point through the box (at 9.81 m/s² at least, so that a scene
        # without gravity can still be dragged about), or the starting energy if that is larger.
        lift = self.p.mass * self.n_points * max(self.p.gravity, 9.81) * self.p.box_height
        return max(abs(self._reference_energy or 0.0), lift)

    def set_state(self, x, v=None):
        """Start again from positions x (N, 2) and velocities v (default: at rest), e.g. a deformed
        shape; the guard measures energy growth from this state."""
        fl = sandbox.runtime.np_float()
        self.x.from_numpy(np.asarray(x, dtype=fl))
        self.v.from_numpy(np.zeros((self.n_points, 2), fl) if v is None else np.asarray(v, dtype=fl))
        self.state_changed()

    def state(self):
        s = {"x": self.x.to_numpy(), "v": self.v.to_numpy()}
        if self.p.plasticity:
            s["plastic_state"] = self.plastic_state.to_numpy()
        return s

    # -- drawing ------------------------------------------------------------------------------
    PALETTE = np.array([(0.85, 0.33, 0.31), (0.22, 0.49, 0.72), (0.30, 0.69, 0.29), (0.60, 0.31, 0.64),
                        (1.00, 0.50, 0.00), (0.65, 0.34, 0.16), (0.97, 0.51, 0.75), (0.20, 0.63, 0.67)])

    def draw(self, canvas):
        p = self.p
        canvas.clear((0.96, 0.96, 0.94))
        x0, y0, x1, y1 = self.view
        w = p.box_width / 2
        if p.ground:
            canvas.polygon(np.array([[x0, y0], [x1, y0], [x1, 0.0], [x0, 0.0]]), (0.55, 0.5, 0.45))
        if p.walls:
            canvas.lines(np.array([[-w, 0.0], [w, 0.0]]), np.array([[-w, y1], [w, y1]]), 0.02, (0.3, 0.3, 0.3))
        plate_y, _ = self.plate(self.time)
        if plate_y < NO_PLATE:
            canvas.polygon(np.array([[x0, plate_y], [x1, plate_y], [x1, plate_y + 0.05], [x0, plate_y + 0.05]]),
                           (0.35, 0.35, 0.4))
        colors = self.PALETTE[self.body_index % len(self.PALETTE)]
        canvas.discs(self.x, p.radius, colors)
