"""An honest solution, written out for the tests (the functions' bodies, not imports of the
lesson's own): full marks."""
import math
import taichi as ti
from lessons.ragdoll.solver import angle_in_range, chain_angle, count_candidates, move_to_mean, perp_ccw, split_inverse_mass, stick_violated, vec2  # noqa: F401 — the lesson's helpers, as the stub uses them


@ti.func
def verlet_step(x, x_prev, dt: float, gravity: float, damping: float):
    """verlet_step, written out for the tests: see the lab."""
    c = damping * dt
    return (2.0 - c) * x - (1.0 - c) * x_prev + vec2(0.0, -gravity) * dt * dt


@ti.func
def stick_correction(x1, x2, w1: float, w2: float, d_min: float, d_max: float):
    """stick_correction, written out for the tests: see the lab."""
    d = x2 - x1
    length = d.norm()
    target = ti.math.clamp(length, d_min, d_max)
    dx1, dx2 = vec2(0.0, 0.0), vec2(0.0, 0.0)
    if length != target and length > 0.0 and w1 + w2 > 0.0:
        diff = (length - target) / (length * (w1 + w2))
        dx1, dx2 = w1 * diff * d, -w2 * diff * d
    return dx1, dx2


@ti.func
def sticks_in_parallel(x: ti.template(), w: ti.template(), sticks: ti.template(), limits: ti.template(),
                       s0, s1, p0, p1, inc_start: ti.template(), inc: ti.template(), delta: ti.template(),
                       active: ti.template(), share: ti.template(), drag_index):
    """sticks_in_parallel, written out for the tests: see the lab."""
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
def angle_correction(xi, xj, xk, wi: float, wj: float, wk: float, theta_min: float, theta_max: float,
                     cone):
    """angle_correction, written out for the tests: see the lab."""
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


@ti.func
def contact_response(p, p_prev, normal, depth: float, friction: float):
    """contact_response, written out for the tests: see the lab."""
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

# The lab's numeric questions, answered by hand to four digits.
ANSWERS = {
    "slide_gravity_factor": 600.0,
    "velocity_factor_per_second": 0.6064,
}
