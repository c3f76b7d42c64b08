"""The mass-spring lesson's formulas, one ``@ti.func`` each: the damped spring's force, energy
and Jacobians, the external acceleration, a cell's signed area, the two contacts and the one-point
Euler steps. The kernels (integrators.py) only loop over points and springs and call these.
"""
import taichi as ti

import sandbox

vec2 = sandbox.vec2
mat2 = sandbox.mat2


@ti.func
def spring_force(d, dv, rest: float, k_s: float, k_d: float):
    """f = -(k_s (|d| - r) + k_d (v_p - v_q)·d̂) d̂, the force on p from its spring to q, with
    d = p - q, d̂ = d/|d|. Coincident points have no direction: f = 0 there (never NaN)."""
    f = vec2(0.0, 0.0)
    length = d.norm()
    if length > 0.0:
        n = d / length
        f = -(k_s * (length - rest) + k_d * dv.dot(n)) * n
    return f


@ti.func
def spring_energy(d, rest: float, k_s: float):
    """E = k_s (|d| - r)² / 2, whose gradient with respect to p is -f (the elastic part)."""
    stretch = d.norm() - rest
    return 0.5 * k_s * stretch * stretch


@ti.func
def spring_stiffness(d, rest: float, k_s: float):
    """S = -∂f/∂p = k_s [d̂d̂ᵀ + max(0, 1 - r/|d|) (I - d̂d̂ᵀ)]: the spring's Jacobian (Baraff &
    Witkin), its transverse term clamped at 0 under compression so that S stays positive
    semi-definite and the implicit system stays SPD."""
    s = mat2([[0.0, 0.0], [0.0, 0.0]])
    length = d.norm()
    if length > 0.0:
        n = d / length
        nn = n.outer_product(n)
        s = k_s * (nn + ti.max(0.0, 1.0 - rest / length) * (mat2([[1.0, 0.0], [0.0, 1.0]]) - nn))
    return s


@ti.func
def spring_damping(d, k_d: float):
    """D = -∂f/∂v_p = k_d d̂d̂ᵀ."""
    dmat = mat2([[0.0, 0.0], [0.0, 0.0]])
    length = d.norm()
    if length > 0.0:
        n = d / length
        dmat = k_d * n.outer_product(n)
    return dmat


@ti.func
def external_acceleration(v, gravity: float, drag: float):
    """a = (0, -g) - c v: gravity and linear air drag of rate c."""
    return vec2(0.0, -gravity) - drag * v


@ti.func
def cell_area(a, b, c, d):
    """Signed area of the quadrilateral a b c d (shoelace): positive counter-clockwise, negative
    when the cell is turned inside out — which no spring notices (the lecture)."""
    return 0.5 * (a.cross(b) + b.cross(c) + c.cross(d) + d.cross(a))


@ti.func
def ground_contact(x, v, friction: float):
    """Projection onto the ground y >= 0: the approaching normal velocity is removed (inelastic)
    and the tangential speed shrinks by at most μ times that change (Coulomb friction)."""
    if x.y < 0.0:
        x.y = 0.0
        if v.y < 0.0:
            lost = -v.y
            v.y = 0.0
            v.x = ti.math.sign(v.x) * ti.max(ti.abs(v.x) - friction * lost, 0.0)
    return x, v


@ti.func
def obstacle_contact(x, v, centre, velocity, radius: float):
    """Projection out of the moving disc |x - c| < R: x = c + R n, n = (x - c)/|x - c|; the velocity
    relative to the disc loses its inward normal part."""
    d = x - centre
    dist = d.norm()
    if dist < radius:
        n = vec2(0.0, 1.0)
        if dist > 0.0:
            n = d / dist
        x = centre + radius * n
        approach = (v - velocity).dot(n)
        if approach < 0.0:
            v -= approach * n
    return x, v


@ti.func
def explicit_euler_step(x, v, a, dt: float):
    """x' = x + dt v,   v' = v + dt a: both from the old state."""
    return x + dt * v, v + dt * a


@ti.func
def symplectic_euler_step(x, v, a, dt: float):
    """v' = v + dt a,   x' = x + dt v': the new velocity moves the point."""
    v_new = v + dt * a
    return x + dt * v_new, v_new
