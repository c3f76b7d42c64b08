"""The linear triangle's formulas, one ``@ti.func`` each: the shape matrix D_s, the deformation
gradient F = D_s D_m⁻¹, the shape-function gradients ∇N_c, a corner's force f_c = −W P ∇N_c,
and the symplectic Euler step of a vertex. The material's stress P(F) is in materials.py.
"""
import taichi as ti

import sandbox

vec2 = sandbox.vec2
mat2 = sandbox.mat2


@ti.func
def shape_matrix(x: ti.template(), tri):
    """D_s = [x₁ − x₀, x₂ − x₀] (columns) of the triangle with vertex indices ``tri``."""
    a, b, c = x[tri[0]], x[tri[1]], x[tri[2]]
    return mat2([[b.x - a.x, c.x - a.x], [b.y - a.y, c.y - a.y]])


@ti.func
def deformation_gradient(x0, x1, x2, Dm_inv):
    """F = D_s D_m⁻¹ with D_s = [x₁ − x₀, x₂ − x₀] (columns) from the corners' positions."""
    Ds = mat2([[x1.x - x0.x, x2.x - x0.x], [x1.y - x0.y, x2.y - x0.y]])
    return Ds @ Dm_inv


@ti.func
def shape_gradient(Dm_inv, corner):
    """∇N_c of the linear shape functions (F = Σ_c x_c ⊗ ∇N_c): the rows of D_m⁻¹ for corners 1
    and 2, minus their sum for corner 0."""
    g = -vec2(Dm_inv[0, 0] + Dm_inv[1, 0], Dm_inv[0, 1] + Dm_inv[1, 1])
    if corner == 1:
        g = vec2(Dm_inv[0, 0], Dm_inv[0, 1])
    elif corner == 2:
        g = vec2(Dm_inv[1, 0], Dm_inv[1, 1])
    return g


@ti.func
def corner_force(P, Dm_inv, W: float, corner):
    """f_c = −W P ∇N_c: corner c's column of H = −W P D_m⁻ᵀ (f₀ = −f₁ − f₂, so the forces of a
    triangle sum to zero). With P replaced by dP the same map gives df = K dx."""
    return -W * (P @ shape_gradient(Dm_inv, corner))


@ti.func
def external_acceleration(v, gravity: float, damping: float):
    """a_ext = (0, −g) − c v: gravity and mass-proportional drag of rate c."""
    return vec2(0.0, -gravity) - damping * v


@ti.func
def symplectic_euler_step(x, v, f, m: float, dt: float, gravity: float, damping: float):
    """v' = v + dt (f/m + a_ext(v));  x' = x + dt v'."""
    v_new = v + dt * (f / m + external_acceleration(v, gravity, damping))
    return x + dt * v_new, v_new
