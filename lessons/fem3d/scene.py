"""The finite element method on linear tetrahedra: "break the model down into tetrahedra". Every
tetrahedron knows its rest shape, so its energy notices any deformation of it, including being
turned inside out.

Per tetrahedron (rest positions X, current positions x, corners 0..3):

    D_m = [X₁ − X₀, X₂ − X₀, X₃ − X₀]   (precomputed: D_m⁻¹ and the rest volume V = det D_m / 6)
    D_s = [x₁ − x₀, x₂ − x₀, x₃ − x₀]
    F   = D_s D_m⁻¹                     the deformation gradient
    P   = P(F)                          the first Piola–Kirchhoff stress (materials.py)
    H   = −V P D_m⁻ᵀ = [f₁ f₂ f₃],  f₀ = −f₁ − f₂ − f₃   the forces on the corners

Each substep evaluates H once per tetrahedron into its own slot, then each vertex gathers its
corners' forces through a vertex → (tetrahedron, corner) list (no atomic scatter, so a run is
bit-identical on any number of threads). Symplectic Euler integrates them, stable for
dt·ω_max < 2 with ω_max the mesh's highest frequency (power iteration on M⁻¹K); implicit Euler
solves one linearised step in 3×3 blocks with the shared conjugate-gradient solver.
"""
import math

import numpy as np
import taichi as ti

import sandbox
from sandbox import Param, ParamError
from sandbox.mechanics import kinetic_energy, potential_energy
from sandbox.cg import BlockSparseMatrix, ConjugateGradient
from sandbox.view3d import Camera

from . import mesh as meshes
from .materials import LINEAR, MATERIALS, energy_density, lame, piola_stress, polar_rotation

INTEGRATORS = ("symplectic_euler", "implicit_euler")
PINS = ("none", "left", "ends")


# -- formulas ---------------------------------------------------------------------------------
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
def store_element_forces(x: ti.template(), tets: ti.template(), rest_inverse: ti.template(),
                         rest_volume: ti.template(), H: ti.template(), material: ti.template(),
                         mu: float, lam: float):
    """H_e of every tetrahedron: P evaluated once per element (its own slot: no race)."""
    for e in range(tets.shape[0]):
        F = deformation_gradient(x, tets[e], rest_inverse[e])
        H[e] = element_forces(piola_stress(F, material, mu, lam), rest_inverse[e], rest_volume[e])


@ti.func
def vertex_force(H: ti.template(), adjacency_start: ti.template(), adjacency: ti.template(), i):
    """f_i = Σ over the tetrahedra e at vertex i (corner c) of f_c(e), in the sorted order of
    ``adjacency`` (codes e·4 + c): the same sum on any number of threads."""
    f = ti.Vector([0.0, 0.0, 0.0])
    for k in range(adjacency_start[i], adjacency_start[i + 1]):
        f += corner_force(H[adjacency[k] // 4], adjacency[k] % 4)
    return f


@ti.func
def store_element_stiffness(stiffness: ti.template(), e, F, Dm_inv, V: float, material: ti.template(),
                            mu: float, lam: float):
    """K_ab = ∂f_a/∂x_b of tetrahedron e, the corotated linear stiffness (stiffness warping,
    Müller & Gross 2004): K_ab = R K⁰_ab Rᵀ with R the polar rotation of F (I for the linear
    material) and K⁰ linear elasticity at rest,
    K⁰_ab = −V (μ (∇N_a·∇N_b) I + μ ∇N_b ⊗ ∇N_a + λ ∇N_a ⊗ ∇N_b).
    Negative semi-definite for every F, and exact for the linear material and at rest for all."""
    R = sandbox.mat3([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    if ti.static(material != LINEAR):
        R = polar_rotation(F)
    I = sandbox.mat3([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    for a in range(4):  # (run-time loops: unrolled, the kernel takes minutes to compile)
        ga = shape_gradient(Dm_inv, a)
        for b in range(4):
            gb = shape_gradient(Dm_inv, b)
            K0 = -V * (mu * ga.dot(gb) * I + mu * gb.outer_product(ga) + lam * ga.outer_product(gb))
            stiffness[e, a, b] = R @ K0 @ R.transpose()


@ti.func
def resolve_contact(x, v, n, depth: float, v_surface, friction: float):
    """Push a vertex ``depth`` > 0 inside a surface of outward normal n back onto it; its velocity
    relative to the surface loses its inward normal part v_n and, by Coulomb friction, at most
    μ |v_n| of its tangential part (never reversing it)."""
    if depth > 0.0:
        x += depth * n
        vr = v - v_surface
        vn = vr.dot(n)
        if vn < 0.0:
            vt = vr - vn * n
            keep = ti.max(0.0, 1.0 - friction * -vn / ti.max(vt.norm(), 1e-30))
            v = v_surface + keep * vt
    return x, v


@ti.func
def contacts(x, v, ground: ti.template(), obstacle: ti.template(), plate: ti.template(), friction: float,
             obstacle_c, obstacle_radius: float, plate_y: float, plate_vy: float):
    """The ground y >= 0, a kinematic sphere (centre, radius) and the crushing plate y <= plate_y
    (moving at plate_vy), each by :func:`resolve_contact`."""
    zero = ti.Vector([0.0, 0.0, 0.0])
    if ti.static(ground):
        x, v = resolve_contact(x, v, ti.Vector([0.0, 1.0, 0.0]), -x.y, zero, friction)
    if ti.static(obstacle):
        d = x - obstacle_c
        dist = ti.max(d.norm(), 1e-30)
        x, v = resolve_contact(x, v, d / dist, obstacle_radius - dist, zero, friction)
    if ti.static(plate):
        x, v = resolve_contact(x, v, ti.Vector([0.0, -1.0, 0.0]), x.y - plate_y, ti.Vector([0.0, plate_vy, 0.0]),
                               friction)
    return x, v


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


# -- kernels -------------------------------------------------------------------------------------
@ti.kernel
def symplectic_substep(x: ti.types.ndarray(), v: ti.types.ndarray(), x_next: ti.types.ndarray(),
                       v_next: ti.types.ndarray(), rest: ti.types.ndarray(), tets: ti.types.ndarray(),
                       rest_inverse: ti.types.ndarray(), rest_volume: ti.types.ndarray(), H: ti.types.ndarray(),
                       adjacency_start: ti.types.ndarray(), adjacency: ti.types.ndarray(),
                       mass: ti.types.ndarray(), pinned: ti.types.ndarray(),
                       material: ti.template(), ground: ti.template(), obstacle: ti.template(),
                       plate: ti.template(), mu: float, lam: float, dt: float, gravity: float,
                       damping: float, friction: float, obstacle_x: float, obstacle_y: float, obstacle_z: float,
                       obstacle_radius: float, plate_y: float, plate_vy: float, twist_angle: float,
                       twist_rate: float, axis_y: float, axis_z: float,
                       drag_index: int, drag_x: float, drag_y: float, drag_z: float):
    """(x, v) → (x_next, v_next): the forces read the old positions only (Jacobi style); the
    elements' forces first, then each vertex gathers its own."""
    store_element_forces(x, tets, rest_inverse, rest_volume, H, material, mu, lam)
    for i in range(x.shape[0]):
        xi, vi = x[i], v[i]
        if i == drag_index:
            target = ti.Vector([drag_x, drag_y, drag_z])
            xi, vi = target, (target - xi) / dt
        elif pinned[i] != 0:
            target = held_position(rest[i], pinned[i], twist_angle, axis_y, axis_z)
            xi, vi = target, (target - xi) / dt
        else:
            f = vertex_force(H, adjacency_start, adjacency, i)
            xi, vi = symplectic_euler_step(xi, vi, f, mass[i], dt, gravity, damping)
            xi, vi = contacts(xi, vi, ground, obstacle, plate, friction,
                              ti.Vector([obstacle_x, obstacle_y, obstacle_z]), obstacle_radius, plate_y, plate_vy)
        x_next[i], v_next[i] = xi, vi


@ti.kernel
def implicit_system(x: ti.types.ndarray(), v: ti.types.ndarray(), tets: ti.types.ndarray(),
                    rest_inverse: ti.types.ndarray(), rest_volume: ti.types.ndarray(), H: ti.types.ndarray(),
                    stiffness: ti.types.ndarray(), adjacency_start: ti.types.ndarray(),
                    adjacency: ti.types.ndarray(), corner_blocks: ti.types.ndarray(), mass: ti.types.ndarray(),
                    pinned: ti.types.ndarray(), row_start: ti.types.ndarray(), blocks: ti.types.ndarray(),
                    rhs: ti.types.ndarray(), dv: ti.types.ndarray(), material: ti.template(),
                    mu: float, lam: float, dt: float, gravity: float, damping: float, drag_index: int):
    """One linearised step of implicit Euler (Baraff & Witkin 1998):
    (M (1 + c dt) − dt² K) Δv = dt (f + M a_ext(v) + dt K v),  K = ∂f/∂x in 3×3 blocks from each
    tetrahedron's K_ab (``store_element_stiffness``): row i gathers −dt² K_cb of every tetrahedron
    at i (corner c) into the block of its vertex b (``corner_blocks``), in the adjacency's order.
    Held vertices (pinned, dragged) keep Δv = 0: their rows are the identity, the other rows drop
    their columns."""
    I = sandbox.mat3([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    for e in range(tets.shape[0]):
        F = deformation_gradient(x, tets[e], rest_inverse[e])
        H[e] = element_forces(piola_stress(F, material, mu, lam), rest_inverse[e], rest_volume[e])
        store_element_stiffness(stiffness, e, F, rest_inverse[e], rest_volume[e], material, mu, lam)
    for i in range(x.shape[0]):
        for k in range(row_start[i], row_start[i + 1]):
            blocks[k] = I * 0.0
        if pinned[i] != 0 or i == drag_index:
            rhs[i], dv[i] = ti.Vector([0.0, 0.0, 0.0]), ti.Vector([0.0, 0.0, 0.0])
            blocks[row_start[i]] = I
        else:
            kv = ti.Vector([0.0, 0.0, 0.0])
            for k in range(adjacency_start[i], adjacency_start[i + 1]):
                e, c = adjacency[k] // 4, adjacency[k] % 4
                for b in range(4):
                    j = tets[e][b]
                    kv += stiffness[e, c, b] @ v[j]
                    if pinned[j] == 0 and j != drag_index:
                        slot = corner_blocks[k, b]  # (a plain store: only this row's thread writes it)
                        blocks[slot] = blocks[slot] - dt * dt * stiffness[e, c, b]
            blocks[row_start[i]] += mass[i] * (1.0 + damping * dt) * I
            f = vertex_force(H, adjacency_start, adjacency, i)
            rhs[i] = dt * (f + mass[i] * external_acceleration(v[i], gravity, damping) + dt * kv)


@ti.kernel
def implicit_finish(x: ti.types.ndarray(), v: ti.types.ndarray(), dv: ti.types.ndarray(), rest: ti.types.ndarray(),
                    pinned: ti.types.ndarray(), ground: ti.template(), obstacle: ti.template(),
                    plate: ti.template(), dt: float, friction: float, obstacle_x: float, obstacle_y: float,
                    obstacle_z: float, obstacle_radius: float, plate_y: float, plate_vy: float,
                    twist_angle: float, axis_y: float, axis_z: float,
                    drag_index: int, drag_x: float, drag_y: float, drag_z: float):
    """v' = v + Δv;  x' = x + dt v'; then the contacts. Held vertices go where they are held."""
    for i in range(x.shape[0]):
        xi, vi = x[i], v[i]
        if i == drag_index or pinned[i] != 0:
            target = ti.Vector([drag_x, drag_y, drag_z])
            if i != drag_index:
                target = held_position(rest[i], pinned[i], twist_angle, axis_y, axis_z)
            xi, vi = target, (target - xi) / dt
        else:
            vi = vi + dv[i]
            xi = xi + dt * vi
            xi, vi = contacts(xi, vi, ground, obstacle, plate, friction,
                              ti.Vector([obstacle_x, obstacle_y, obstacle_z]), obstacle_radius, plate_y, plate_vy)
        x[i], v[i] = xi, vi


@ti.kernel
def elastic_forces(x: ti.types.ndarray(), tets: ti.types.ndarray(), rest_inverse: ti.types.ndarray(),
                   rest_volume: ti.types.ndarray(), H: ti.types.ndarray(), adjacency_start: ti.types.ndarray(),
                   adjacency: ti.types.ndarray(), out: ti.types.ndarray(), material: ti.template(),
                   mu: float, lam: float):
    """The elastic force on every vertex (what the integrator uses), for tests and plots."""
    store_element_forces(x, tets, rest_inverse, rest_volume, H, material, mu, lam)
    for i in range(x.shape[0]):
        out[i] = vertex_force(H, adjacency_start, adjacency, i)


@ti.kernel
def measure_terms(x: ti.types.ndarray(), v: ti.types.ndarray(), tets: ti.types.ndarray(),
                  rest_inverse: ti.types.ndarray(), rest_volume: ti.types.ndarray(), mass: ti.types.ndarray(),
                  element_terms: ti.types.ndarray(), vertex_terms: ti.types.ndarray(),
                  material: ti.template(), mu: float, lam: float, gravity: float):
    """Per tetrahedron: V Ψ(F) and the signed volume V det F; per vertex: E_k and E_p."""
    for e in range(tets.shape[0]):
        F = deformation_gradient(x, tets[e], rest_inverse[e])
        element_terms[e, 0] = rest_volume[e] * energy_density(F, material, mu, lam)
        element_terms[e, 1] = rest_volume[e] * F.determinant()
    for i in range(x.shape[0]):
        vertex_terms[i, 0] = kinetic_energy(mass[i], v[i])
        vertex_terms[i, 1] = potential_energy(mass[i], x[i], gravity)


# -- model data in NumPy ------------------------------------------------------------------------
def rest_geometry(X, tets):
    """D_m⁻¹ (T, 3, 3) and the rest volumes V = det(D_m)/6 (T,)."""
    Dm = np.stack([X[tets[:, k]] - X[tets[:, 0]] for k in (1, 2, 3)], axis=2)
    return np.linalg.inv(Dm), np.linalg.det(Dm) / 6.0


def lumped_masses(n, tets, volume, density):
    """m_i = Σ over the tetrahedra at i of ρ V / 4."""
    return np.bincount(tets.reshape(-1), weights=np.repeat(density * volume / 4.0, 4), minlength=n)


def vertex_adjacency(n, tets):
    """CSR list of (tetrahedron, corner) codes e·4 + c per vertex: start (n + 1,) and codes (4T,)."""
    codes = np.arange(tets.size)
    order = np.lexsort((codes, tets.reshape(-1)))
    start = np.searchsorted(tets.reshape(-1)[order], np.arange(n + 1))
    return start.astype(np.int32), codes[order].astype(np.int32)


def vertex_neighbours(n, tets):
    """CSR lists of the vertices that share a tetrahedron with each vertex, sorted: start (n + 1,)
    and neighbours; the pattern of the implicit step's matrix (sandbox.cg.BlockSparseMatrix)."""
    edges = tets[:, [0, 1, 0, 2, 0, 3, 1, 2, 1, 3, 2, 3]].reshape(-1, 2)
    pairs = np.unique(np.concatenate([edges, edges[:, ::-1]]), axis=0)  # sorted by row, then column
    return np.searchsorted(pairs[:, 0], np.arange(n + 1)).astype(np.int32), pairs[:, 1].astype(np.int32)


def corner_blocks(tets, adjacency_start, codes, neighbour_start, neighbours):
    """For adjacency entry k of vertex i (tetrahedron e, corner c) and each corner b of e: the block
    of row i, column tets[e, b] in the from_neighbours pattern (its diagonal when b = c)."""
    n = len(neighbour_start) - 1
    row = np.repeat(np.arange(n), np.diff(adjacency_start))  # the vertex of each adjacency entry
    column = tets[codes // 4]  # (4T, 4): the vertices of each entry's tetrahedron
    keys = np.repeat(np.arange(n), np.diff(neighbour_start)) * n + neighbours  # sorted: rows, then columns
    entry = np.searchsorted(keys, row[:, None] * n + column)
    blocks = np.where(column == row[:, None], neighbour_start[row][:, None] + row[:, None],
                      entry + row[:, None] + 1)
    return blocks.astype(np.int32)


def shape_gradients(Dm_inv):
    """∇N_a (T, 4, 3): rows of D_m⁻¹ for corners 1 to 3 and minus their sum for corner 0."""
    return np.concatenate([-Dm_inv.sum(axis=1, keepdims=True), Dm_inv], axis=1)


def linear_stiffness_product(u, tets, grads, volume, mu, lam):
    """K u of linear elasticity at rest (NumPy): f_a = −V P(ε) ∇N_a, ε the small strain of u."""
    G = np.einsum("tai,taj->tij", u[tets], grads)
    eps = 0.5 * (G + G.transpose(0, 2, 1))
    P = 2 * mu * eps + lam * np.trace(eps, axis1=1, axis2=2)[:, None, None] * np.eye(3)
    f = -volume[:, None, None] * np.einsum("tij,taj->tai", P, grads)
    out = np.zeros_like(u)
    for k in range(3):
        out[:, k] = np.bincount(tets.reshape(-1), weights=f[..., k].reshape(-1), minlength=len(u))
    return out


def linear_stiffness_triplets(tets, grads, volume, mu, lam):
    """K of linear elasticity at rest as COO triplets (rows, columns, values) over the 3N degrees
    of freedom (vertex a's component i is 3a + i):
    K_ab,ij = −V (μ (δ_ij ∇N_a·∇N_b + ∇N_a,j ∇N_b,i) + λ ∇N_a,i ∇N_b,j); duplicates add up."""
    g = grads  # (T, 4, 3)
    dots = np.einsum("tak,tbk->tab", g, g)
    K = mu * dots[:, :, :, None, None] * np.eye(3) + mu * np.einsum("taj,tbi->tabij", g, g) \
        + lam * np.einsum("tai,tbj->tabij", g, g)
    K = -volume[:, None, None, None, None] * K
    rows = 3 * tets[:, :, None, None, None] + np.arange(3)[None, None, None, :, None]
    cols = 3 * tets[:, None, :, None, None] + np.arange(3)[None, None, None, None, :]
    rows, cols = np.broadcast_to(rows, K.shape), np.broadcast_to(cols, K.shape)
    return rows.reshape(-1), cols.reshape(-1), K.reshape(-1)


@sandbox.register("fem3d")
class Fem3d(sandbox.Scene):
    """An elastic body of linear tetrahedra: a dropped jelly cube, a cantilever, a twisted bar."""

    PARAMS = (
        Param("nx", 4, "box: cells along x", low=1, high=256),
        Param("ny", 4, "box: cells along y", low=1, high=256),
        Param("nz", 4, "box: cells along z", low=1, high=256),
        Param("length", 0.5, "box: size along x", "m", low=0.0, high=100.0, low_open=True),
        Param("height", 0.5, "box: size along y", "m", low=0.0, high=100.0, low_open=True),
        Param("depth", 0.5, "box: size along z", "m", low=0.0, high=100.0, low_open=True),
        Param("split", 5, "tetrahedra per cubic cell: 5 (mirrored cell to cell) or 6 (around one main diagonal)",
              low=5, high=6),
        Param("elevation", 0.5, "height of the body's lowest rest point above the ground", "m", low=-100.0, high=100.0),
        Param("pin", "none", "pinned vertices: none, the left end x = 0 (a cantilever), or both ends", choices=PINS),
        Param("twist_rate", 0.0, "pin=ends: the ends turn about the bar's axis at ± this rate", "rad/s",
              low=-100.0, high=100.0),
        Param("twist_max", 1.5, "pin=ends: each end turns at most this far", "rad", low=0.0, high=100.0),
        Param("material", "neo_hookean", "hyperelastic material (materials.py)", choices=MATERIALS),
        Param("youngs", 5e4, "Young's modulus E", "Pa", low=0.0, high=1e13, low_open=True, interactive=True),
        Param("poisson", 0.3, "Poisson's ratio ν", low=-1.0, high=0.5, low_open=True, high_open=True,
              interactive=True),
        Param("density", 1000.0, "mass per rest volume ρ", "kg/m³", low=0.0, high=1e6, low_open=True),
        Param("integrator", "symplectic_euler", "time integrator", choices=INTEGRATORS),
        Param("dt", 1 / 1200, "seconds per substep", "s", low=0.0, high=10.0, low_open=True),
        Param("substeps", 20, "substeps per frame", low=1, high=100_000),
        Param("iterations", 200, "implicit: most conjugate-gradient iterations per step", low=1, high=100_000),
        Param("tolerance", 1e-3, "implicit: CG stops at this relative residual", low=0.0, high=1.0, low_open=True),
        Param("gravity", 9.81, "gravitational acceleration (downward)", "m/s²", low=0.0, high=1000.0,
              interactive=True),
        Param("damping", 1.0, "mass-proportional drag rate c: a = g − c v", "1/s", low=0.0, high=1e4,
              interactive=True),
        Param("ground", True, "collide with the ground y = 0"),
        Param("friction", 0.5, "Coulomb friction coefficient of the contacts", low=0.0, high=10.0, interactive=True),
        Param("obstacle", False, "collide with a fixed sphere"),
        Param("obstacle_x", 0.0, "obstacle centre x", "m", low=-100.0, high=100.0),
        Param("obstacle_y", 0.0, "obstacle centre y", "m", low=-100.0, high=100.0),
        Param("obstacle_z", 0.0, "obstacle centre z", "m", low=-100.0, high=100.0),
        Param("obstacle_radius", 0.2, "obstacle radius", "m", low=0.0, high=100.0, low_open=True),
        Param("plate", False, "a heavy plate comes down on the body, rests, and lifts off"),
        Param("plate_bottom", 0.05, "plate: lowest height it comes down to", "m", low=-100.0, high=100.0),
        Param("plate_speed", 2.0, "plate: speed down and up", "m/s", low=0.0, high=1e4, low_open=True),
        Param("plate_hold", 0.2, "plate: seconds it rests at its lowest", "s", low=0.0, high=1e4),
    )
    BEAM = dict(nx=8, ny=2, nz=2, length=1.0, height=0.125, depth=0.125, pin="left", ground=False,
                elevation=1.0, material="corotated", youngs=1e6, dt=1 / 3000, substeps=50, damping=2.0)
    PRESETS = {
        "default": {},
        "beam": BEAM,
        "twist": dict(nx=8, ny=2, nz=2, length=1.0, height=0.2, depth=0.2, pin="ends", ground=False,
                      elevation=1.0, gravity=0.0, twist_rate=1.5, twist_max=1.5, material="corotated",
                      youngs=1e5, dt=1 / 1200, substeps=20, damping=2.0),
        "crush": dict(split=6, nx=3, ny=3, nz=3, length=0.4, height=0.4, depth=0.4, elevation=0.0, plate=True,
                      material="neo_hookean", youngs=2e4, dt=1 / 1200, substeps=20, plate_bottom=0.01,
                      plate_speed=4.0, plate_hold=0.2, friction=2.0, damping=10.0),
        "stiff": dict(BEAM, youngs=1e9),
        "incompressible": dict(poisson=0.49, dt=1 / 3000, substeps=50),
    }
    PRESET_DOCS = {
        "default": "a jelly cube dropped on the ground, bouncing and settling",
        "beam": "a cantilever, pinned at its left end, bending under gravity",
        "twist": "a bar whose ends are turned in opposite directions about its axis",
        "crush": "a cube crushed by a heavy plate until tetrahedra invert, then released: it recovers",
        "stiff": "the beam with E 1000× higher: symplectic Euler is beyond its limit and the guard stops it; "
                 "integrator=implicit_euler is stable",
        "incompressible": "the jelly cube with ν = 0.49: its volume barely changes; linear tetrahedra "
                          "lock (too stiff in bending) as ν → 1/2",
    }
    METRICS = {
        "time": "simulated seconds",
        "energy.kinetic": "Σ m |v|²/2 (J)",
        "energy.potential": "Σ m g y (J)",
        "energy.elastic": "Σ V Ψ(F) (J)",
        "energy.total": "kinetic + potential + elastic (J)",
        "momentum.x": "Σ m v_x (kg m/s)",
        "momentum.y": "Σ m v_y (kg m/s)",
        "momentum.z": "Σ m v_z (kg m/s)",
        "elements.inverted": "tetrahedra with negative signed volume",
        "volume.rel_error": "(Σ signed volume − Σ rest volume) / Σ rest volume",
        "tip.deflection": "pin=left: how far the free end's centre has sunk below its rest height (m)",
        "solver.iterations": "implicit: CG iterations of the last step",
    }
    grab_radius = 0.1

    # -- parameters and mesh ------------------------------------------------------------------
    def validate(self, p):
        if p.plate and not p.ground:
            raise ParamError("plate=true needs ground=true: the plate crushes the body against the ground")
        X, tets = meshes.box((p.length, p.height, p.depth), (p.nx, p.ny, p.nz), p.split)
        meshes.check_mesh(X, tets, where="box")
        x0 = -0.5 * p.length if p.pin == "none" else 0.0
        self.X, self.tets = X + [x0, p.elevation, -0.5 * p.depth], tets

    @property
    def bounds(self):
        lo, hi = self.X.min(axis=0), self.X.max(axis=0)
        pad = 0.25 * float((hi - lo).max())
        lo, hi = lo - pad, hi + pad
        if self.p.ground:
            lo[1] = 0.0
        return tuple(lo), tuple(hi)

    @property
    def camera(self):
        return Camera.fit(self.bounds, yaw=0.6, pitch=0.3, margin=0.95)

    @property
    def ground_y(self):
        return 0.0 if self.p.ground else None

    @property
    def energy_growth(self):
        # The plate, the twisting ends and the mouse do work on the body; otherwise energy may not grow.
        moving = self.p.plate or (self.p.pin == "ends" and self.p.twist_rate != 0.0) or self.drag_index >= 0
        return None if moving else 0.5

    # -- allocation and state -------------------------------------------------------------------
    def build(self):
        p, X, tets = self.p, self.X, self.tets
        n, t = len(X), len(tets)
        Dm_inv, volume = rest_geometry(X, tets)
        self.rest_volume_np, self.grads = volume, shape_gradients(Dm_inv)
        self.mass_np = lumped_masses(n, tets, volume, p.density)
        span = max(1.0, float(np.ptp(X[:, 0])))
        left = X[:, 0] <= X[:, 0].min() + 1e-9 * span
        right = X[:, 0] >= X[:, 0].max() - 1e-9 * span
        self.pinned_np = np.zeros(n, np.int32)
        if p.pin in ("left", "ends"):
            self.pinned_np[left] = 1
        if p.pin == "ends":
            self.pinned_np[right] = 2
        self.axis = (float(X[:, 1].min() + 0.5 * p.height), float(X[:, 2].min() + 0.5 * p.depth))
        start, codes = vertex_adjacency(n, tets)
        self.faces, self.face_owner = meshes.boundary_faces(tets)
        f = sandbox.runtime.np_float()
        self.x, self.v = self.array("x", n, "vec3"), self.array("v", n, "vec3")
        self.rest = self.array("rest", n, "vec3")
        self.x_next, self.v_next = self.array("x_next", n, "vec3"), self.array("v_next", n, "vec3")
        self.tet = self.array("tets", t, "ivec4")
        self.rest_inverse, self.rest_volume = self.array("rest_inverse", t, "mat3"), self.array("rest_volume", t)
        self.H = self.array("element_forces", t, "mat3")  # −V P D_m⁻ᵀ of each tetrahedron, per substep
        self.mass, self.pinned = self.array("mass", n), self.array("pinned", n, "int")
        self.adjacency_start, self.adjacency = self.array("adjacency_start", n + 1, "int"), self.array("adjacency", 4 * t, "int")
        self.element_terms, self.vertex_terms = self.array("element_terms", (t, 2)), self.array("vertex_terms", (n, 2))
        self.rest.from_numpy(X.astype(f))
        self.tet.from_numpy(tets.astype(np.int32))
        self.rest_inverse.from_numpy(Dm_inv.astype(f))
        self.rest_volume.from_numpy(volume.astype(f))
        self.mass.from_numpy(self.mass_np.astype(f))
        self.pinned.from_numpy(self.pinned_np)
        self.adjacency_start.from_numpy(start)
        self.adjacency.from_numpy(codes)
        if p.integrator == "implicit_euler":
            self.stiffness = self.array("stiffness", (t, 4, 4), "mat3")
            self.rhs, self.dv = self.array("rhs", n, "vec3"), self.array("dv", n, "vec3")
            neighbour_start, neighbours = vertex_neighbours(n, tets)
            self.matrix = BlockSparseMatrix.from_neighbours(neighbour_start, neighbours, self.array, dim=3)
            self.corner_blocks = self.array("corner_blocks", (4 * t, 4), "int")
            self.corner_blocks.from_numpy(corner_blocks(tets, start, codes, neighbour_start, neighbours))
            self.solver = ConjugateGradient(n, self.array, dim=3)
        self.tip = self.tip_vertex()
        self._omega_max = None

    def tip_vertex(self):
        """The cantilever's tip: the vertex nearest the centre of the free end (None unless pin=left)."""
        if self.p.pin != "left":
            return None
        X = self.X
        right = np.flatnonzero(X[:, 0] >= X[:, 0].max() - 1e-9)
        centre = np.array([X[:, 1].min() + 0.5 * self.p.height, X[:, 2].min() + 0.5 * self.p.depth])
        return int(right[np.argmin(np.linalg.norm(X[right][:, 1:] - centre, axis=1))])

    def initialize(self):
        f = sandbox.runtime.np_float()
        self.x.from_numpy(self.X.astype(f))
        self.v.from_numpy(np.zeros_like(self.X, dtype=f))
        self.iterations = 0
        if self.p.integrator == "implicit_euler":
            self.dv.from_numpy(np.zeros_like(self.X, dtype=f))

    def set_param(self, name, value):
        super().set_param(name, value)
        self._omega_max = None

    # -- prescribed motions ---------------------------------------------------------------------
    def plate_motion(self, t):
        """Height and velocity of the plate at time t: down from the body's top at plate_speed to
        plate_bottom, resting plate_hold seconds, then up again and away."""
        p = self.p
        top = float(self.X[:, 1].max())
        travel = max(top - p.plate_bottom, 0.0) / p.plate_speed
        if t < travel:
            return top - p.plate_speed * t, -p.plate_speed
        if t < travel + p.plate_hold:
            return p.plate_bottom, 0.0
        return p.plate_bottom + p.plate_speed * (t - travel - p.plate_hold), p.plate_speed

    def twist_angle(self, t):
        """How far each end has turned at time t: twist_rate·t, at most twist_max."""
        p = self.p
        return math.copysign(min(abs(p.twist_rate) * t, p.twist_max), p.twist_rate) if p.pin == "ends" else 0.0

    # -- the integrator ----------------------------------------------------------------------------
    def advance(self):
        p = self.p
        mu, lam = lame(p.youngs, p.poisson)
        t = self.time
        for _ in range(p.substeps):
            plate_y, plate_vy = self.plate_motion(t + p.dt) if p.plate else (0.0, 0.0)
            contact = (p.friction, p.obstacle_x, p.obstacle_y, p.obstacle_z, p.obstacle_radius, plate_y, plate_vy)
            held = (self.twist_angle(t + p.dt), *self.axis, self.drag_index, *(float(c) for c in self.drag_target3()))
            if p.integrator == "implicit_euler":
                self.implicit_step(mu, lam, contact, held)
            else:
                symplectic_substep(self.x, self.v, self.x_next, self.v_next, self.rest, self.tet, self.rest_inverse,
                                   self.rest_volume, self.H, self.adjacency_start, self.adjacency, self.mass,
                                   self.pinned, MATERIALS.index(p.material), p.ground, p.obstacle, p.plate, mu, lam,
                                   p.dt, p.gravity, p.damping, *contact, held[0], p.twist_rate, *held[1:])
                self.x, self.x_next, self.v, self.v_next = self.x_next, self.x, self.v_next, self.v
            t += p.dt
        return p.substeps * p.dt

    def implicit_step(self, mu, lam, contact, held):
        p = self.p
        implicit_system(self.x, self.v, self.tet, self.rest_inverse, self.rest_volume, self.H, self.stiffness,
                        self.adjacency_start, self.adjacency, self.corner_blocks, self.mass, self.pinned,
                        self.matrix.row_start, self.matrix.blocks, self.rhs, self.dv, MATERIALS.index(p.material),
                        mu, lam, p.dt, p.gravity, p.damping, self.drag_index)
        # Warm start from the last step's Δv: in a steady motion it changes little.
        self.iterations, self.residual = self.solver.solve(self.matrix, self.rhs, self.dv, p.tolerance, p.iterations)
        implicit_finish(self.x, self.v, self.dv, self.rest, self.pinned, p.ground, p.obstacle, p.plate, p.dt,
                        *contact, held[0], *held[1:])

    def drag_target3(self):
        target = np.zeros(3)
        target[:len(self.drag_target)] = self.drag_target[:3]
        return target

    # -- measuring ---------------------------------------------------------------------------------
    def measure(self):
        p = self.p
        mu, lam = lame(p.youngs, p.poisson)
        measure_terms(self.x, self.v, self.tet, self.rest_inverse, self.rest_volume, self.mass,
                      self.element_terms, self.vertex_terms, MATERIALS.index(p.material), mu, lam, p.gravity)
        elem = self.element_terms.to_numpy().astype(np.float64)
        kinetic, potential = self.vertex_terms.to_numpy().astype(np.float64).sum(axis=0)
        elastic = float(elem[:, 0].sum())
        v = self.v.to_numpy().astype(np.float64)
        rest = float(self.rest_volume_np.sum())
        momentum = self.mass_np @ v
        out = {
            "energy.kinetic": kinetic, "energy.potential": potential, "energy.elastic": elastic,
            "energy.total": kinetic + potential + elastic,
            "momentum.x": float(momentum[0]), "momentum.y": float(momentum[1]), "momentum.z": float(momentum[2]),
            "elements.inverted": float(np.count_nonzero(elem[:, 1] < 0)),
            "volume.rel_error": (float(elem[:, 1].sum()) - rest) / rest,
        }
        if self.tip is not None:
            out["tip.deflection"] = float(self.X[self.tip, 1] - self.x.to_numpy()[self.tip, 1])
        if p.integrator == "implicit_euler":
            out["solver.iterations"] = float(self.iterations)
        return out

    def elastic_forces(self):
        """The elastic vertex forces of the current positions, (N, 3) (what the integrator uses)."""
        mu, lam = lame(self.p.youngs, self.p.poisson)
        if not hasattr(self, "forces"):  # allocated on first use: the integrator does not need it
            self.forces = self.array("forces", len(self.X), "vec3")
        elastic_forces(self.x, self.tet, self.rest_inverse, self.rest_volume, self.H, self.adjacency_start,
                       self.adjacency, self.forces, MATERIALS.index(self.p.material), mu, lam)
        return self.forces.to_numpy().astype(np.float64)

    def free(self):
        """Which vertices move by the forces (not pinned), (N,) bool."""
        return self.pinned_np == 0

    def omega_max(self):
        """The highest angular frequency of the mesh at rest, ω_max = sqrt(λ_max(M⁻¹ K)) of linear
        elasticity (every material linearises to it), by power iteration on the free vertices."""
        if self._omega_max is None:
            mu, lam = lame(self.p.youngs, self.p.poisson)
            free = self.free()[:, None]
            u = np.random.default_rng(0).standard_normal(self.X.shape) * free
            lam_max = 0.0
            for _ in range(300):
                u /= np.linalg.norm(u)
                w = -linear_stiffness_product(u, self.tets, self.grads, self.rest_volume_np, mu, lam) \
                    / self.mass_np[:, None] * free
                lam_max = float(np.vdot(u, w))
                u = w
            self._omega_max = math.sqrt(max(lam_max, 0.0))
        return self._omega_max

    def stability_limit(self):
        if self.p.integrator != "symplectic_euler":
            return None
        z = self.p.dt * self.omega_max()
        return f"dt·ω_max = {z:.3g} {'>' if z > 2 else '<='} 2 (symplectic Euler needs dt·ω_max < 2)"

    def energy_scale(self):
        # The energy the body holds at the start, measured from the ground, or its weight times
        # its size where that is small.
        size = float(np.ptp(self.X, axis=0).max())
        weight = float(self.mass_np.sum()) * max(self.p.gravity, 1e-9) * size
        return max(abs(self._reference_energy or 0.0), weight, 1e-12)

    def state(self):
        return {"x": self.x.to_numpy(), "v": self.v.to_numpy()}

    # -- drawing -------------------------------------------------------------------------------------
    def draw3d(self, view):
        x = self.x.to_numpy().astype(np.float64)
        corners = x[self.tets[self.face_owner]]
        volume = np.linalg.det(np.stack([corners[:, k] - corners[:, 0] for k in (1, 2, 3)], axis=2)) / 6.0
        ratio = np.clip(volume / self.rest_volume_np[self.face_owner], 0.0, 2.0)[:, None]
        # Blue where compressed, orange where stretched, red where inverted (as in the 2D lesson).
        colors = np.where(ratio < 1, (1 - ratio) * [0.2, 0.4, 0.9] + ratio * [0.85, 0.85, 0.8],
                          (2 - ratio) * [0.85, 0.85, 0.8] + (ratio - 1) * [0.95, 0.6, 0.2])
        colors[volume < 0] = [0.9, 0.1, 0.1]
        # Flat shading: the body's edges stay sharp.
        view.triangles(x, self.faces, colors, normals="flat")
        edges = np.unique(np.sort(self.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)
        view.lines(x, edges, 1.0, (0.25, 0.25, 0.3))
        if self.pinned_np.any():
            size = float(np.ptp(self.X, axis=0).max())
            view.spheres(x[self.pinned_np != 0], 0.012 * size, (0.15, 0.15, 0.15))
        if self.p.obstacle:
            view.spheres([[self.p.obstacle_x, self.p.obstacle_y, self.p.obstacle_z]], self.p.obstacle_radius,
                         (0.45, 0.45, 0.5))
        if self.p.plate:
            # Drawn a little above its contact plane, so that the body's top face stays beneath it.
            plate_y = self.plate_motion(self.time)[0] + 0.01 * float(np.ptp(self.X, axis=0).max())
            lo, hi = self.bounds
            quad = np.array([[lo[0], plate_y, lo[2]], [hi[0], plate_y, lo[2]], [hi[0], plate_y, hi[2]],
                             [lo[0], plate_y, hi[2]]])
            view.triangles(quad, [[0, 1, 2], [0, 2, 3]], (0.35, 0.35, 0.4))
