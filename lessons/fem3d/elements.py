"""The linear tetrahedron's formulas, one ``@ti.func`` each: the deformation gradient
F = D_s D_m⁻¹, the shape-function gradients ∇N_c, the corner forces H = −V P D_m⁻ᵀ, where a
pinned vertex is held, and the symplectic Euler step of a vertex. The material's stress P(F) is
in materials.py.
"""
import taichi as ti

import sandbox


@ti.func
def deformation_gradient(x: ti.template(), tet, Dm_inv):
    """F = D_s D_m⁻¹ with D_s = [x₁ − x₀, x₂ − x₀, x₃ − x₀] (columns)."""
    a = x[tet[0]]
    d1, d2, d3 = x[tet[1]] - a, x[tet[2]] - a, x[tet[3]] - a
    Ds = sandbox.mat3([[d1.x, d2.x, d3.x], [d1.y, d2.y, d3.y], [d1.z, d2.z, d3.z]])
    return Ds @ Dm_inv


@ti.func
def shape_gradient(Dm_inv, corner):
    """∇N_c of the linear shape functions (F = Σ_c x_c ⊗ ∇N_c): row c − 1 of D_m⁻¹ for corners
    1 to 3, minus the sum of the rows for corner 0."""
    g = ti.Vector([0.0, 0.0, 0.0])
    if corner == 0:
        for r in ti.static(range(3)):
            g -= ti.Vector([Dm_inv[r, 0], Dm_inv[r, 1], Dm_inv[r, 2]])
    else:
        g = ti.Vector([Dm_inv[corner - 1, 0], Dm_inv[corner - 1, 1], Dm_inv[corner - 1, 2]])
    return g


@ti.func
def element_forces(P, Dm_inv, V: float):
    """H = −V P D_m⁻ᵀ = [f₁ f₂ f₃]: the forces on corners 1 to 3 of a tetrahedron (f_c = −V P ∇N_c)."""
    return -V * (P @ Dm_inv.transpose())


@ti.func
def corner_force(H, corner):
    """f_c, column c − 1 of H for corners 1 to 3, and f₀ = −f₁ − f₂ − f₃: the forces of a
    tetrahedron sum to zero, so momentum is conserved."""
    f = -(ti.Vector([H[0, 0], H[1, 0], H[2, 0]]) + ti.Vector([H[0, 1], H[1, 1], H[2, 1]])
          + ti.Vector([H[0, 2], H[1, 2], H[2, 2]]))
    if corner > 0:
        f = ti.Vector([H[0, corner - 1], H[1, corner - 1], H[2, corner - 1]])
    return f


@ti.func
def held_position(X, pin_code, angle: float, axis_y: float, axis_z: float):
    """Where a pinned vertex is held: at rest, or (twist) turned about the bar's axis, the line
    y = axis_y, z = axis_z along x, by −angle at the left end (code 1) and +angle at the right (2)."""
    a = angle if pin_code == 2 else -angle
    c, s = ti.cos(a), ti.sin(a)
    dy, dz = X.y - axis_y, X.z - axis_z
    return ti.Vector([X.x, axis_y + c * dy - s * dz, axis_z + s * dy + c * dz])


@ti.func
def external_acceleration(v, gravity: float, damping: float):
    """a_ext = (0, −g, 0) − c v: gravity and mass-proportional drag of rate c."""
    return ti.Vector([0.0, -gravity, 0.0]) - damping * v


@ti.func
def symplectic_euler_step(x, v, f, m: float, dt: float, gravity: float, damping: float):
    """v' = v + dt (f/m + a_ext(v));  x' = x + dt v'."""
    v_new = v + dt * (f / m + external_acceleration(v, gravity, damping))
    return x + dt * v_new, v_new
