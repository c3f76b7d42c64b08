"""Shape matching's formulas (Müller, Heidelberger, Teschner & Gross 2005), each a ``@ti.func``
whose docstring states its equation: a cluster's centre of mass and moment matrix, the optimal
rotation, the goals of the rigid, linear and quadratic modes, plastic flow, the pull towards the
goals, damping, and the contact responses with the boundaries and between bodies. matching.py
loops over clusters and points with them."""
import taichi as ti

import sandbox

vec2 = sandbox.vec2
mat2 = sandbox.mat2

RIGID, LINEAR, QUADRATIC = range(3)
#: Area-preserving goals scale A by at most 1/sqrt(DET_MIN); plastic flow stops below det = DET_MIN.
DET_MIN = 0.1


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
def plastic_flow(a, r, s_p, dt: float, c_yield: float, c_creep: float, c_max: float):
    """The paper's plasticity on the plastic state S_p (rest offsets become S_p q): with the strain
    S = Rᵀ A (R = optimal_rotation(A), given), if |S - I| > c_yield then S_p ← (I + dt c_creep (S - I)) S_p;
    then |S_p - I| is clamped to c_max and det S_p normalised to 1 (plastic flow keeps the area).
    |·| is the Frobenius norm. A degenerate A (det <= DET_MIN) leaves S_p as it was."""
    eye = mat2([[1.0, 0.0], [0.0, 1.0]])
    out = s_p
    if a.determinant() > DET_MIN:
        strain = r.transpose() @ a - eye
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
def spin_velocity(omega, p):
    """ω ẑ × p = ω (-p_y, p_x): the velocity of offset p in a rotation at rate ω about ẑ."""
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

