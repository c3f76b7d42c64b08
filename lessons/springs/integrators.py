"""The mass-spring lesson's kernels: five integrators, each a loop over the points that gathers
forces through the adjacency list (no float atomics: bit-identical on any thread count), plus
the implicit step's assembly and what measuring and the stability guard need.

A kernel takes the network's arrays as one argument pack (:data:`Model`), the integrator's state
and buffers as another, and the substep's scalars in one small array ``c`` (indices K_S, K_D, ...
below; Springs.coefficients fills it): each kernel argument costs launch time, and the CPU
backend reads such an array in place.
"""
import taichi as ti

import sandbox
from sandbox.cg import diagonal_block, neighbour_block

from .formulas import (cell_area, explicit_euler_step, external_acceleration, ground_contact, obstacle_contact,
                       spring_damping, spring_energy, spring_force, spring_stiffness, symplectic_euler_step)

vec2 = sandbox.vec2
mat2 = sandbox.mat2

#: Substeps per kernel launch in the parallel path: four parallel loops per launch.
UNROLL = {"explicit_euler": 4, "symplectic_euler": 4, "verlet": 2, "rk4": 1}

# The substep's scalars, by their index in the coefficient array.
K_S, K_D, MASS, GRAVITY, DRAG, FRICTION, DT, T0, OB_X, OB_Y, OB_SPEED, OB_STOP, OB_RADIUS = range(13)

_array = ti.types.ndarray()
#: The network: which points are kinematic, and per point its springs (CSR: adj_start, then the
#: other end and the rest length of each).
Model = ti.types.argpack(kinematic=_array, adj_start=_array, adj_other=_array, adj_rest=_array)
#: Euler's state and the state it writes (the two swap roles from launch to launch).
EulerState = ti.types.argpack(x=_array, v=_array, x_next=_array, v_next=_array)
#: Velocity Verlet's state, its predicted end velocity ṽ and its acceleration.
VerletState = ti.types.argpack(x=_array, v=_array, v_predicted=_array, a=_array)
#: RK4's state, its two stage states and the weighted sums of the stage derivatives.
RK4State = ti.types.argpack(x=_array, v=_array, xa=_array, va=_array, xb=_array, vb=_array, kx=_array, kv=_array)


# -- what the kernels share ------------------------------------------------------------------------
@ti.func
def is_kinematic(i, net: ti.template(), drag_index: int):
    """Pinned points and the one the mouse drags move at their own velocity; no force acts on them."""
    return net.kinematic[i] != 0 or i == drag_index


@ti.func
def internal_force(i, x: ti.template(), v: ti.template(), net: ti.template(), k_s: float, k_d: float):
    """f_i = Σ over the springs (i, j) of spring_force(x_i - x_j, v_i - v_j, r_ij), gathered."""
    f = vec2(0.0, 0.0)
    xi, vi = x[i], v[i]
    for e in range(net.adj_start[i], net.adj_start[i + 1]):
        j = net.adj_other[e]
        f += spring_force(xi - x[j], vi - v[j], net.adj_rest[e], k_s, k_d)
    return f


@ti.func
def acceleration(i, x: ti.template(), v: ti.template(), net: ti.template(), c: ti.template(), drag_index: int):
    """a_i = f_i/m + (0, -g) - c v_i; zero for kinematic points."""
    a = vec2(0.0, 0.0)
    if not is_kinematic(i, net, drag_index):
        a = internal_force(i, x, v, net, c[K_S], c[K_D]) / c[MASS] + external_acceleration(v[i], c[GRAVITY], c[DRAG])
    return a


@ti.func
def contacts(x, v, t, ground: ti.template(), obstacle: ti.template(), c: ti.template()):
    """The obstacle (its centre at time t comes down at OB_SPEED until OB_STOP), then the ground."""
    if ti.static(obstacle):
        y = c[OB_Y] - c[OB_SPEED] * t
        vy = -c[OB_SPEED]
        if y <= c[OB_STOP]:
            y, vy = ti.min(c[OB_Y], c[OB_STOP]), 0.0
        x, v = obstacle_contact(x, v, vec2(c[OB_X], y), vec2(0.0, vy), c[OB_RADIUS])
    if ti.static(ground):
        x, v = ground_contact(x, v, c[FRICTION])
    return x, v


# -- the integrators, one point at a time ------------------------------------------------------------
@ti.func
def euler_point(i, x: ti.template(), v: ti.template(), net: ti.template(), c: ti.template(), drag_index: int, t,
                symplectic: ti.template(), ground: ti.template(), obstacle: ti.template()):
    """Explicit Euler   x' = x + dt v,   v' = v + dt a(x, v);
    symplectic Euler v' = v + dt a(x, v),   x' = x + dt v'   (the new velocity moves the point)."""
    dt = c[DT]
    xi, vi = x[i], v[i]
    if is_kinematic(i, net, drag_index):
        xi += dt * vi
    else:
        a = acceleration(i, x, v, net, c, drag_index)
        if ti.static(symplectic):
            xi, vi = symplectic_euler_step(xi, vi, a, dt)
        else:
            xi, vi = explicit_euler_step(xi, vi, a, dt)
        xi, vi = contacts(xi, vi, t + dt, ground, obstacle, c)
    return xi, vi


@ti.func
def verlet_drift(i, s: ti.template(), net: ti.template(), c: ti.template(), drag_index: int, t,
                 ground: ti.template(), obstacle: ti.template()):
    """Velocity Verlet, first half: v½ = v + dt/2 a;  x' = x + dt v½ (then the contacts). Also
    the predicted end velocity ṽ = v½ + dt/2 a, at which the kick takes the damping forces: that
    keeps the method second order with k_d > 0 (v½ would make it first order)."""
    dt = c[DT]
    xi, vi, ai = s.x[i], s.v[i], s.a[i]
    if is_kinematic(i, net, drag_index):
        ai = vec2(0.0, 0.0)  # (a point just grabbed still holds its last acceleration)
    vi += 0.5 * dt * ai
    xi += dt * vi
    if not is_kinematic(i, net, drag_index):
        xi, vi = contacts(xi, vi, t + dt, ground, obstacle, c)
    return xi, vi, vi + 0.5 * dt * ai


@ti.func
def verlet_kick(i, s: ti.template(), net: ti.template(), c: ti.template(), drag_index: int):
    """Velocity Verlet, second half: a' = a(x', ṽ);  v' = v½ + dt/2 a'."""
    a = acceleration(i, s.x, s.v_predicted, net, c, drag_index)
    return a, s.v[i] + 0.5 * c[DT] * a


@ti.func
def rk4_stage(i, s: ti.template(), xs: ti.template(), vs: ti.template(), x_next: ti.template(),
              v_next: ti.template(), net: ti.template(), c: ti.template(), drag_index: int, weight: ti.template(),
              step: ti.template()):
    """One RK4 stage at point i: the derivative k = (v_s, a(x_s, v_s)) of the stage state, added to
    the sum with ``weight`` (1, 2, 2: the first stage starts the sum), and the next stage state
    y + step dt k."""
    dx = vs[i]
    dv = acceleration(i, xs, vs, net, c, drag_index)
    if ti.static(weight == 1):
        s.kx[i], s.kv[i] = dx, dv
    else:
        s.kx[i] += weight * dx
        s.kv[i] += weight * dv
    x_next[i] = s.x[i] + step * c[DT] * dx
    v_next[i] = s.v[i] + step * c[DT] * dv


@ti.func
def rk4_last_stage(i, s: ti.template(), net: ti.template(), c: ti.template(), drag_index: int, t,
                   ground: ti.template(), obstacle: ti.template()):
    """RK4's last stage, from the stage state (xa, va): y' = y + dt (k1 + 2 k2 + 2 k3 + k4)/6, then
    the contacts."""
    dt = c[DT]
    dv = acceleration(i, s.xa, s.va, net, c, drag_index)
    xi = s.x[i] + dt / 6.0 * (s.kx[i] + s.va[i])
    vi = s.v[i] + dt / 6.0 * (s.kv[i] + dv)
    if not is_kinematic(i, net, drag_index):
        xi, vi = contacts(xi, vi, t + dt, ground, obstacle, c)
    return xi, vi


# -- kernels ---------------------------------------------------------------------------------------
# Each parallel loop is one task for the thread pool; what costs most on the CPU backend is the
# first of a launch (waking the threads and the Python call), while the loops after it are cheap.
# So a launch does `unroll` substeps, unrolled at compile time, the Euler state alternating between
# (x, v) and (x_next, v_next).
# serial=True instead runs all `substeps` of a frame on one thread in one launch — faster for small
# networks, and bit-identical, since each point's update reads only the previous state.
@ti.kernel
def euler_frame(s: EulerState, net: Model, c: ti.types.ndarray(), drag_index: int, substeps: int,
                symplectic: ti.template(), ground: ti.template(), obstacle: ti.template(), unroll: ti.template(),
                serial: ti.template()):
    """`unroll` substeps in parallel, (x, v) → (x_next, v_next) → (x, v) ..., or `substeps` serially
    ending in (x, v)."""
    if ti.static(serial):
        ti.loop_config(serialize=True)
        for k in range(substeps):
            t = c[T0] + k * c[DT]
            for i in range(s.x.shape[0]):
                s.x_next[i], s.v_next[i] = euler_point(i, s.x, s.v, net, c, drag_index, t, symplectic, ground,
                                                       obstacle)
            for i in range(s.x.shape[0]):
                s.x[i], s.v[i] = s.x_next[i], s.v_next[i]
    else:
        for k in ti.static(range(unroll)):
            if ti.static(k % 2 == 0):
                for i in s.x:
                    s.x_next[i], s.v_next[i] = euler_point(i, s.x, s.v, net, c, drag_index, c[T0] + k * c[DT],
                                                           symplectic, ground, obstacle)
            else:
                for i in s.x:
                    s.x[i], s.v[i] = euler_point(i, s.x_next, s.v_next, net, c, drag_index, c[T0] + k * c[DT],
                                                 symplectic, ground, obstacle)


@ti.kernel
def verlet_frame(s: VerletState, net: Model, c: ti.types.ndarray(), drag_index: int, substeps: int,
                 ground: ti.template(), obstacle: ti.template(), unroll: ti.template(), serial: ti.template()):
    """Drift, then kick, each point writing only its own x, v, ṽ and a: `unroll` substeps in
    parallel or `substeps` serially."""
    if ti.static(serial):
        ti.loop_config(serialize=True)
        for k in range(substeps):
            t = c[T0] + k * c[DT]
            for i in range(s.x.shape[0]):
                s.x[i], s.v[i], s.v_predicted[i] = verlet_drift(i, s, net, c, drag_index, t, ground, obstacle)
            for i in range(s.x.shape[0]):
                s.a[i], s.v[i] = verlet_kick(i, s, net, c, drag_index)
    else:
        for k in ti.static(range(unroll)):
            for i in s.x:
                s.x[i], s.v[i], s.v_predicted[i] = verlet_drift(i, s, net, c, drag_index, c[T0] + k * c[DT], ground,
                                                                obstacle)
            for i in s.x:
                s.a[i], s.v[i] = verlet_kick(i, s, net, c, drag_index)


@ti.kernel
def rk4_frame(s: RK4State, net: Model, c: ti.types.ndarray(), drag_index: int, substeps: int,
              ground: ti.template(), obstacle: ti.template(), unroll: ti.template(), serial: ti.template()):
    """Classical RK4 on (x, v): k1 at the state, k2 and k3 at the half steps, k4 at the full step;
    the stage states alternate between (xa, va) and (xb, vb). In place in (x, v)."""
    if ti.static(serial):
        ti.loop_config(serialize=True)
        for k in range(substeps):
            for i in range(s.x.shape[0]):
                rk4_stage(i, s, s.x, s.v, s.xa, s.va, net, c, drag_index, 1, 0.5)
            for i in range(s.x.shape[0]):
                rk4_stage(i, s, s.xa, s.va, s.xb, s.vb, net, c, drag_index, 2, 0.5)
            for i in range(s.x.shape[0]):
                rk4_stage(i, s, s.xb, s.vb, s.xa, s.va, net, c, drag_index, 2, 1.0)
            for i in range(s.x.shape[0]):
                s.x[i], s.v[i] = rk4_last_stage(i, s, net, c, drag_index, c[T0] + k * c[DT], ground, obstacle)
    else:
        for k in ti.static(range(unroll)):
            for i in s.x:
                rk4_stage(i, s, s.x, s.v, s.xa, s.va, net, c, drag_index, 1, 0.5)
            for i in s.x:
                rk4_stage(i, s, s.xa, s.va, s.xb, s.vb, net, c, drag_index, 2, 0.5)
            for i in s.x:
                rk4_stage(i, s, s.xb, s.vb, s.xa, s.va, net, c, drag_index, 2, 1.0)
            for i in s.x:
                s.x[i], s.v[i] = rk4_last_stage(i, s, net, c, drag_index, c[T0] + k * c[DT], ground, obstacle)


# Implicit Euler (Baraff & Witkin): with K = ∂f/∂x and D = ∂f/∂v, one Newton step of backward Euler,
#     (M - dt D - dt² K) Δv = dt (f0 + dt K v0),   v' = v0 + Δv,   x' = x0 + dt v'.
# A spring s = (i, j) couples i and j through the block C_s = dt² S_s + dt D_s (S = -∂f/∂p):
#     (A p)_i = m (1 + dt c) p_i + Σ_s C_s (p_i - p_j),
# so A's diagonal block of i is m (1 + dt c) I + Σ_s C_s and its block (i, j) is -C_s: the matrix
# sandbox/cg.py solves, one block per spring end. Kinematic points keep Δv = 0: their rows are the
# identity and the free rows drop their columns, so A stays symmetric positive definite.
@ti.kernel
def implicit_assemble(x: ti.types.ndarray(), v: ti.types.ndarray(), net: Model, blocks: ti.types.ndarray(),
                      b: ti.types.ndarray(), c: ti.types.ndarray(), drag_index: int):
    """Per point: its row of A (the blocks C_s of its springs) and b = dt (f0 + dt K v0)."""
    for i in x:
        dt, k_s, k_d, mass = c[DT], c[K_S], c[K_D], c[MASS]
        xi, vi = x[i], v[i]
        f = mass * external_acceleration(vi, c[GRAVITY], c[DRAG])
        k_v = vec2(0.0, 0.0)
        diagonal = mass * (1.0 + dt * c[DRAG]) * mat2([[1.0, 0.0], [0.0, 1.0]])
        free = not is_kinematic(i, net, drag_index)
        for e in range(net.adj_start[i], net.adj_start[i + 1]):
            j = net.adj_other[e]
            d = xi - x[j]
            f += spring_force(d, vi - v[j], net.adj_rest[e], k_s, k_d)
            stiffness = spring_stiffness(d, net.adj_rest[e], k_s)
            k_v -= stiffness @ (vi - v[j])
            coupling = dt * dt * stiffness + dt * spring_damping(d, k_d)
            diagonal += coupling
            couples = free and not is_kinematic(j, net, drag_index)
            blocks[neighbour_block(e, i)] = -coupling if couples else mat2(0.0)
        if free:
            b[i] = dt * (f + dt * k_v)
            blocks[diagonal_block(net.adj_start, i)] = diagonal
        else:
            b[i] = vec2(0.0, 0.0)
            blocks[diagonal_block(net.adj_start, i)] = mat2([[1.0, 0.0], [0.0, 1.0]])


@ti.kernel
def implicit_finish(x: ti.types.ndarray(), v: ti.types.ndarray(), dv: ti.types.ndarray(), net: Model,
                    c: ti.types.ndarray(), drag_index: int, ground: ti.template(), obstacle: ti.template()):
    """v' = v0 + Δv,  x' = x0 + dt v', then the contacts."""
    for i in x:
        vi = v[i] + dv[i]
        xi = x[i] + c[DT] * vi
        if not is_kinematic(i, net, drag_index):
            xi, vi = contacts(xi, vi, c[T0] + c[DT], ground, obstacle, c)
        x[i], v[i] = xi, vi


@ti.kernel
def accelerations(x: ti.types.ndarray(), v: ti.types.ndarray(), a: ti.types.ndarray(), net: Model,
                  c: ti.types.ndarray(), drag_index: int):
    """a_i = a(x, v)_i: what velocity Verlet starts from."""
    for i in x:
        a[i] = acceleration(i, x, v, net, c, drag_index)


@ti.kernel
def set_velocity(v: ti.types.ndarray(), i: int, vx: float, vy: float):
    v[i] = vec2(vx, vy)


@ti.kernel
def measure_terms(x: ti.types.ndarray(), v: ti.types.ndarray(), springs: ti.types.ndarray(),
                  rest: ti.types.ndarray(), spring_terms: ti.types.ndarray(), point_terms: ti.types.ndarray(),
                  k_s: float, mass: float, gravity: float):
    """Per spring: elastic energy and |strain|; per point: kinetic and potential energy, momentum."""
    for s in springs:
        d = x[springs[s][0]] - x[springs[s][1]]
        spring_terms[s, 0] = spring_energy(d, rest[s], k_s)
        spring_terms[s, 1] = ti.abs(d.norm() - rest[s]) / rest[s]
    for i in x:
        point_terms[i, 0] = 0.5 * mass * v[i].dot(v[i])
        point_terms[i, 1] = mass * gravity * x[i].y


@ti.kernel
def measure_cells(x: ti.types.ndarray(), cells: ti.types.ndarray(), area: ti.types.ndarray()):
    for c in range(cells.shape[0]):
        area[c] = cell_area(x[cells[c, 0]], x[cells[c, 1]], x[cells[c, 2]], x[cells[c, 3]])


@ti.kernel
def spring_forces(x: ti.types.ndarray(), v: ti.types.ndarray(), out: ti.types.ndarray(), net: Model, k_s: float,
                  k_d: float):
    for i in x:
        out[i] = internal_force(i, x, v, net, k_s, k_d)


@ti.kernel
def stiffness_product(x: ti.types.ndarray(), u: ti.types.ndarray(), out: ti.types.ndarray(), net: Model,
                      k_s: float, mass: float):
    """out = M⁻¹K u at the current positions, K = -∂f/∂x of the elastic forces: out_i = Σ over the
    springs (i, j) of S_ij (u_i - u_j)/m for free i, u_j = 0 for pinned j; 0 for pinned i."""
    for i in x:
        w = vec2(0.0, 0.0)
        if net.kinematic[i] == 0:
            for e in range(net.adj_start[i], net.adj_start[i + 1]):
                j = net.adj_other[e]
                uj = u[j] if net.kinematic[j] == 0 else vec2(0.0, 0.0)
                w += spring_stiffness(x[i] - x[j], net.adj_rest[e], k_s) @ (u[i] - uj)
            w /= mass
        out[i] = w
