"""Lab exercises for the ragdoll lesson: write these five functions.

Each has the signature of the lesson's own function in ``lessons/ragdoll/formulas.py``; keep the
``@ti.func`` decorator and return what the docstring says. Check your work with

    sandbox grade ragdoll exercise.py            # unit checks, then scene checks
    sandbox render ragdoll --with exercise.py    # the ragdoll down the stairs, with your functions

Write ``float`` and ``vec2`` (below), never ``ti.f32``: the grader runs in f64. LAB.md has the tasks.
"""
import taichi as ti

import sandbox
from lessons.ragdoll.solver import (  # noqa: F401  (the helpers exercises 3 and 4 may call)
    angle_in_range, chain_angle, count_candidates, move_to_mean, perp_ccw, split_inverse_mass, stick_violated)
from sandbox.exercise import todo

vec2 = sandbox.vec2


@ti.func
def verlet_step(x, x_prev, dt: float, gravity: float, damping: float):
    """Exercise 1. Position Verlet: the new position from the current one x and the previous one
    x* (the velocity is implicit in x - x*), gravity a = (0, -g), and velocity damping c = k dt
    (k = damping, 1/s) that takes a fraction c of the velocity away each substep:

        x' = (2 - c) x - (1 - c) x* + a dt²

    (The lecture's slide writes acceleration*dt: position Verlet needs dt².) Returns a vec2."""
    todo("position Verlet with velocity damping c = damping · dt: the implicit velocity x - x* shrinks by (1 - "
         "c); the acceleration enters with dt²")
    return x


@ti.func
def stick_correction(x1, x2, w1: float, w2: float, d_min: float, d_max: float):
    """Exercise 2. Jakobsen's stick between x1 and x2, with inverse masses w1, w2 (w = 1/m; 0 for a
    point that may not move) and allowed distances [d_min, d_max]:

        d = x2 - x1,  L = |d|,  L* = clamp(L, d_min, d_max)
        diff = (L - L*) / (L (w1 + w2)),   Δx1 = +w1 diff d,   Δx2 = -w2 diff d

    so that |x2 + Δx2 - (x1 + Δx1)| = L* and m1 Δx1 + m2 Δx2 = 0. No correction (two zero
    vectors) when L is already in [d_min, d_max], and none where the formula divides by zero:
    coincident points (L = 0) or two immovable points (w1 + w2 = 0). Returns (Δx1, Δx2)."""
    todo("Jakobsen's projection: move both ends along d, in proportion to their inverse masses, until the length "
         "is in [d_min, d_max]; nothing for L = 0 or two immovable points")
    return x1, x2


@ti.func
def sticks_in_parallel(x: ti.template(), w: ti.template(), sticks: ti.template(), limits: ti.template(),
                       s0, s1, p0, p1, inc_start: ti.template(), inc: ti.template(), delta: ti.template(),
                       active: ti.template(), share: ti.template(), drag_index):
    """Exercise 3. One Jacobi sweep over the sticks s0 .. s1-1 of a body (its particles p0 .. p1-1):
    the lecture's *parallel* update. Every stick proposes corrections from the SAME old positions,
    and each point then moves to the mean of its candidates. In order:

    1. active[s] = ti.cast(stick_violated(x, sticks, limits, s), int) for every stick s;
    2. count_candidates(p0, p1, inc_start, inc, active, share): share[i] = K_i, the number of
       violated sticks that move particle i;
    3. for every stick s = (i, j) = (sticks[s, 0], sticks[s, 1]): delta[s, 0], delta[s, 1] =
       stick_correction(x[i], x[j], split_inverse_mass(w, i, drag_index, share), ... j ...,
       limits[s, 0], limits[s, 1]) if active[s], else two zero vectors. Do NOT write x here;
    4. move_to_mean(x, p0, p1, inc_start, inc, delta, share): x_i += Σ_c Δx_ic / K_i.

    The split inverse mass K_i w_i (mass splitting) makes the mean keep Σ m x. Returns nothing."""
    todo("Jacobi: every stick proposes its candidates from the old positions, then each point moves to their "
         "mean; x[i] += ... inside the loop over the sticks would be the sequential (Gauss–Seidel) update")


@ti.func
def angle_correction(xi, xj, xk, wi: float, wj: float, wk: float, theta_min: float, theta_max: float,
                     cone):
    """Exercise 4. Keep the angle θ = chain_angle(xi, xj, xk) at j (from u = xi - xj counter-
    clockwise to w = xk - xj, in [0, 2π)) in [θ_min, θ_max] by moving all three points:

        C = θ - clamp(θ, θ_min, θ_max)
        g_i = -perp_ccw(u) / |u|²,  g_k = perp_ccw(w) / |w|²,  g_j = -(g_i + g_k)      (the gradients of θ)
        λ = C / (w_i |g_i|² + w_j |g_j|² + w_k |g_k|²),   Δx_p = -λ w_p g_p

    Since Σ g_p = 0, Σ m_p Δx_p = 0: the chain's momentum is kept. No correction (three zero
    vectors) when θ is in range — test it first with angle_in_range(u, w, cone), which needs no
    atan2 — nor when an arm has zero length (|u| = 0 or |w| = 0: θ is undefined) or the
    denominator is 0 (all three immovable). Returns (Δx_i, Δx_j, Δx_k)."""
    todo("the angle constraint's gradients g_i, g_k (perpendicular to the arms, over their squared lengths) and "
         "g_j = -(g_i + g_k); a step λ along them weighted by the inverse masses")
    return xi, xj, xk


@ti.func
def contact_response(p, p_prev, normal, depth: float, friction: float):
    """Exercise 5. Collision by projection, with Coulomb friction on the position corrections. A
    particle at p (at p* = p_prev a substep ago) is ``depth`` deep inside a surface of outward unit
    normal n (depth <= 0: no contact, return p unchanged). Else:

        p ← p + depth n                                   (out of the surface)
        t = (p - p*) - ((p - p*)·n) n                     (the substep's tangential move)
        p ← p - t            if |t| <= μ depth            (static friction: it sticks)
        p ← p - t μ depth/|t|  otherwise                  (it slides, slowed by μ depth)

    with μ = friction. Returns the new p."""
    todo("project out along the normal by the depth, then Coulomb friction: the tangential move shrinks by at "
         "most μ·depth")
    return p

# The lab's numeric questions (LAB.md): replace each None by your number. The grader compares
# each with the value the lesson computes (within ±2% unless the line says otherwise).
ANSWERS = {
    "slide_gravity_factor":        None,  # how many times too strong the slide's gravity is at the default dt, task 1
    "velocity_factor_per_second":  None,  # the factor on the velocity per second with damping = 0.5, task 1
}
