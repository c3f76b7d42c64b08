"""The finite element method on linear triangles: "break the model down into tetrahedra" (triangles
in 2D). Unlike a mass-spring network, every triangle knows its own area and orientation, so it
cannot be turned inside out without the energy noticing.

Per triangle (rest positions X, current positions x, corners 0, 1, 2):

    D_m = [X₁ − X₀, X₂ − X₀]   (precomputed: D_m⁻¹ and the rest area W = det D_m / 2)
    D_s = [x₁ − x₀, x₂ − x₀]
    F   = D_s D_m⁻¹            the deformation gradient
    P   = P(F)                 the first Piola–Kirchhoff stress of the material (materials.py)
    H   = −W P D_m⁻ᵀ = [f₁ f₂],  f₀ = −f₁ − f₂   the forces on the corners

The forces of the triangles are gathered at each vertex through a vertex → (triangle, corner) list
(no atomic scatter, so a run is bit-identical for any thread count). Two integrators: symplectic
Euler (explicit, stable for dt·ω_max < 2) and implicit Euler with one Newton step per time step,
its linear system assembled in 2×2 blocks and solved by the shared conjugate-gradient solver (sandbox/cg.py).
"""
import math

import numpy as np
import taichi as ti

import sandbox
from sandbox import Param, ParamError
from sandbox.mechanics import kinetic_energy, potential_energy
from sandbox.cg import BlockSparseMatrix, ConjugateGradient

from . import mesh as meshes
from .materials import (MATERIALS, definite_stress_differential, energy_density, lame, piola_stress)

vec2 = sandbox.vec2
mat2 = sandbox.mat2

INTEGRATORS = ("symplectic_euler", "implicit_euler")
MESHES = ("beam", "disc", "blob", "file")
PINS = ("none", "left")


# -- formulas ---------------------------------------------------------------------------------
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
def store_element_stiffness(stiffness: ti.template(), e, F, Dm_inv, W: float, material: ti.template(),
                            mu: float, lam: float):
    """K_ab = ∂f_a/∂x_b, the 2×2 blocks of triangle e's 6×6 stiffness matrix: column j of K_ab is
    −W dP ∇N_a for dF = e_j ⊗ ∇N_b, dP the definite differential (so that K is negative
    semi-definite). ∂P/∂F is evaluated once along the unit directions e_j ⊗ e_l and combined."""
    d00 = definite_stress_differential(F, mat2([[1.0, 0.0], [0.0, 0.0]]), material, mu, lam)
    d01 = definite_stress_differential(F, mat2([[0.0, 1.0], [0.0, 0.0]]), material, mu, lam)
    d10 = definite_stress_differential(F, mat2([[0.0, 0.0], [1.0, 0.0]]), material, mu, lam)
    d11 = definite_stress_differential(F, mat2([[0.0, 0.0], [0.0, 1.0]]), material, mu, lam)
    for b in ti.static(range(3)):
        gb = shape_gradient(Dm_inv, b)
        dP0, dP1 = gb.x * d00 + gb.y * d01, gb.x * d10 + gb.y * d11  # dP for dF = e_0 ⊗ ∇N_b, e_1 ⊗ ∇N_b
        for a in ti.static(range(3)):
            f0, f1 = corner_force(dP0, Dm_inv, W, a), corner_force(dP1, Dm_inv, W, a)
            stiffness[e, a, b] = mat2([[f0.x, f1.x], [f0.y, f1.y]])


@ti.func
def vertex_force(x: ti.template(), triangles: ti.template(), rest_inverse: ti.template(),
                 rest_area: ti.template(), adjacency_start: ti.template(), adjacency: ti.template(), i,
                 material: ti.template(), mu: float, lam: float):
    """f_i = Σ over the triangles e at vertex i (corner c) of f_c(e). ``adjacency`` holds e·3 + c,
    sorted, so the sum has the same order on any number of threads; each vertex evaluates P of
    its own triangles (3 evaluations per triangle, and one parallel loop instead of two)."""
    f = vec2(0.0)
    for k in range(adjacency_start[i], adjacency_start[i + 1]):
        e, c = adjacency[k] // 3, adjacency[k] % 3
        tri = triangles[e]
        F = deformation_gradient(x[tri[0]], x[tri[1]], x[tri[2]], rest_inverse[e])
        f += corner_force(piola_stress(F, material, mu, lam), rest_inverse[e], rest_area[e], c)
    return f


@ti.func
def vertex_stiffness_product(p: ti.template(), triangles: ti.template(), stiffness: ti.template(),
                             adjacency_start: ti.template(), adjacency: ti.template(), i):
    """(K p)_i = Σ over the triangles e at vertex i (corner c) of Σ_b K_cb(e) p_b: the change of
    the force on i when the vertices move by p."""
    kp = vec2(0.0)
    for k in range(adjacency_start[i], adjacency_start[i + 1]):
        e, c = adjacency[k] // 3, adjacency[k] % 3
        for b in ti.static(range(3)):
            kp += stiffness[e, c, b] @ p[triangles[e][b]]
    return kp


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
            vt_len = vt.norm()
            keep = ti.max(0.0, 1.0 - friction * -vn / ti.max(vt_len, 1e-30))
            v = v_surface + keep * vt
    return x, v


@ti.func
def contacts(x, v, ground: ti.template(), obstacle: ti.template(), plate: ti.template(), friction: float,
             obstacle_x: float, obstacle_y: float, obstacle_radius: float, plate_y: float, plate_vy: float):
    """The ground y >= 0, a round obstacle (centre, radius) and the crushing plate y <= plate_y
    (moving at plate_vy), each by :func:`resolve_contact`."""
    if ti.static(ground):
        x, v = resolve_contact(x, v, vec2(0.0, 1.0), -x.y, vec2(0.0), friction)
    if ti.static(obstacle):
        d = x - vec2(obstacle_x, obstacle_y)
        dist = ti.max(d.norm(), 1e-30)
        x, v = resolve_contact(x, v, d / dist, obstacle_radius - dist, vec2(0.0), friction)
    if ti.static(plate):
        x, v = resolve_contact(x, v, vec2(0.0, -1.0), x.y - plate_y, vec2(0.0, plate_vy), friction)
    return x, v


@ti.func
def is_held(i, pinned: ti.template(), drag_index: int):
    """Pinned vertices and the one the mouse drags move as they are told, not by the forces."""
    return pinned[i] != 0 or i == drag_index


@ti.func
def external_acceleration(v, gravity: float, damping: float):
    """a_ext = (0, −g) − c v: gravity and mass-proportional drag of rate c."""
    return vec2(0.0, -gravity) - damping * v


@ti.func
def symplectic_euler_step(x, v, f, m: float, dt: float, gravity: float, damping: float):
    """v' = v + dt (f/m + a_ext(v));  x' = x + dt v'."""
    v_new = v + dt * (f / m + external_acceleration(v, gravity, damping))
    return x + dt * v_new, v_new


# -- kernels: one parallel loop per substep (each launch has a fixed cost: waking the threads) -----
@ti.kernel
def symplectic_substep(x: ti.types.ndarray(), v: ti.types.ndarray(), x_next: ti.types.ndarray(),
                       v_next: ti.types.ndarray(), triangles: ti.types.ndarray(),
                       rest_inverse: ti.types.ndarray(), rest_area: ti.types.ndarray(),
                       adjacency_start: ti.types.ndarray(), adjacency: ti.types.ndarray(),
                       mass: ti.types.ndarray(), pinned: ti.types.ndarray(),
                       material: ti.template(), ground: ti.template(), obstacle: ti.template(),
                       plate: ti.template(), mu: float, lam: float, dt: float, gravity: float,
                       damping: float, friction: float, obstacle_x: float, obstacle_y: float,
                       obstacle_radius: float, plate_y: float, plate_vy: float,
                       drag_index: int, drag_x: float, drag_y: float):
    """(x, v) → (x_next, v_next): the forces read the old positions only (Jacobi style)."""
    for i in x:
        xi, vi = x[i], v[i]
        if i == drag_index:
            target = vec2(drag_x, drag_y)
            xi, vi = target, (target - xi) / dt
        elif pinned[i] == 0:
            f = vertex_force(x, triangles, rest_inverse, rest_area, adjacency_start, adjacency, i, material, mu, lam)
            xi, vi = symplectic_euler_step(xi, vi, f, mass[i], dt, gravity, damping)
            xi, vi = contacts(xi, vi, ground, obstacle, plate, friction, obstacle_x, obstacle_y,
                              obstacle_radius, plate_y, plate_vy)
        x_next[i], v_next[i] = xi, vi


@ti.kernel
def implicit_system(x: ti.types.ndarray(), v: ti.types.ndarray(), triangles: ti.types.ndarray(),
                    rest_inverse: ti.types.ndarray(), rest_area: ti.types.ndarray(),
                    stiffness: ti.types.ndarray(), adjacency_start: ti.types.ndarray(),
                    adjacency: ti.types.ndarray(), corner_blocks: ti.types.ndarray(), mass: ti.types.ndarray(),
                    pinned: ti.types.ndarray(), row_start: ti.types.ndarray(), blocks: ti.types.ndarray(),
                    rhs: ti.types.ndarray(), dv: ti.types.ndarray(), material: ti.template(),
                    mu: float, lam: float, dt: float, gravity: float, damping: float, drag_index: int):
    """The Newton step of implicit Euler, linearised at (x, v) (Baraff & Witkin 1998):
    (M (1 + c dt) − dt² K) Δv = dt (f + M a_ext(v) + dt K v),  K = ∂f/∂x assembled from each
    triangle's 6×6 stiffness (from the definite ∂P/∂F, kept as 3×3 blocks K_ab): row i of the
    matrix gathers −dt² K_cb of every triangle at i (corner c) into the block of its vertex b
    (``corner_blocks``), in the adjacency's order. Pinned and dragged vertices keep Δv = 0: their
    rows are the identity and the other rows drop their columns."""
    for e in triangles:
        tri = triangles[e]
        F = deformation_gradient(x[tri[0]], x[tri[1]], x[tri[2]], rest_inverse[e])
        store_element_stiffness(stiffness, e, F, rest_inverse[e], rest_area[e], material, mu, lam)
    for i in x:
        for k in range(row_start[i], row_start[i + 1]):
            blocks[k] = mat2(0.0)
        if is_held(i, pinned, drag_index):
            rhs[i], dv[i] = vec2(0.0), vec2(0.0)
            blocks[row_start[i]] = mat2([[1.0, 0.0], [0.0, 1.0]])
        else:
            for k in range(adjacency_start[i], adjacency_start[i + 1]):
                e, c = adjacency[k] // 3, adjacency[k] % 3
                for b in ti.static(range(3)):
                    if not is_held(triangles[e][b], pinned, drag_index):
                        slot = corner_blocks[k, b]  # (a plain store: only this row's thread writes it)
                        blocks[slot] = blocks[slot] - dt * dt * stiffness[e, c, b]
            blocks[row_start[i]] += mass[i] * (1.0 + damping * dt) * mat2([[1.0, 0.0], [0.0, 1.0]])
            f = vertex_force(x, triangles, rest_inverse, rest_area, adjacency_start, adjacency, i, material, mu, lam)
            kv = vertex_stiffness_product(v, triangles, stiffness, adjacency_start, adjacency, i)
            rhs[i] = dt * (f + mass[i] * external_acceleration(v[i], gravity, damping) + dt * kv)


@ti.kernel
def implicit_finish(x: ti.types.ndarray(), v: ti.types.ndarray(), dv: ti.types.ndarray(),
                    pinned: ti.types.ndarray(), ground: ti.template(), obstacle: ti.template(),
                    plate: ti.template(), dt: float, friction: float, obstacle_x: float, obstacle_y: float,
                    obstacle_radius: float, plate_y: float, plate_vy: float, drag_index: int):
    """v' = v + Δv;  x' = x + dt v'; then the contacts."""
    for i in x:
        if pinned[i] == 0 or i == drag_index:
            vi = v[i] + dv[i]
            xi = x[i] + dt * vi
            if i != drag_index:
                xi, vi = contacts(xi, vi, ground, obstacle, plate, friction, obstacle_x, obstacle_y,
                                  obstacle_radius, plate_y, plate_vy)
            x[i], v[i] = xi, vi


@ti.kernel
def elastic_forces(x: ti.types.ndarray(), triangles: ti.types.ndarray(), rest_inverse: ti.types.ndarray(),
                   rest_area: ti.types.ndarray(), adjacency_start: ti.types.ndarray(),
                   adjacency: ti.types.ndarray(), out: ti.types.ndarray(), material: ti.template(),
                   mu: float, lam: float):
    """The elastic force on every vertex (what the integrators use), for tests and plots."""
    for i in x:
        out[i] = vertex_force(x, triangles, rest_inverse, rest_area, adjacency_start, adjacency, i, material, mu, lam)


@ti.kernel
def measure_terms(x: ti.types.ndarray(), v: ti.types.ndarray(), triangles: ti.types.ndarray(),
                  rest_inverse: ti.types.ndarray(), rest_area: ti.types.ndarray(), mass: ti.types.ndarray(),
                  element_terms: ti.types.ndarray(), vertex_terms: ti.types.ndarray(),
                  material: ti.template(), mu: float, lam: float, gravity: float):
    """Per triangle: W Ψ(F) and the signed area det(D_s)/2; per vertex: E_k and E_p."""
    for e in triangles:
        Ds = shape_matrix(x, triangles[e])
        element_terms[e, 0] = rest_area[e] * energy_density(Ds @ rest_inverse[e], material, mu, lam)
        element_terms[e, 1] = 0.5 * Ds.determinant()
    for i in x:
        vertex_terms[i, 0] = kinetic_energy(mass[i], v[i])
        vertex_terms[i, 1] = potential_energy(mass[i], x[i], gravity)


# -- model data in NumPy ------------------------------------------------------------------------
def rest_geometry(X, triangles):
    """D_m⁻¹ (T, 2, 2) and the rest areas W = det(D_m)/2 (T,)."""
    Dm = np.stack([X[triangles[:, 1]] - X[triangles[:, 0]], X[triangles[:, 2]] - X[triangles[:, 0]]], axis=2)
    return np.linalg.inv(Dm), 0.5 * np.linalg.det(Dm)


def lumped_masses(n, triangles, area, density):
    """m_i = Σ over the triangles at i of ρ W / 3."""
    m = np.zeros(n)
    np.add.at(m, triangles.reshape(-1), np.repeat(density * area / 3.0, 3))
    return m


def vertex_adjacency(n, triangles):
    """CSR list of (triangle, corner) codes e·3 + c per vertex: start (n + 1,) and codes (3T,)."""
    codes = np.arange(triangles.size)
    order = np.lexsort((codes, triangles.reshape(-1)))
    start = np.searchsorted(triangles.reshape(-1)[order], np.arange(n + 1))
    return start.astype(np.int32), codes[order].astype(np.int32)


def shape_gradients(Dm_inv):
    """∇N_a (T, 3, 2) of the linear shape functions: F = Σ_a x_a ⊗ ∇N_a; rows of D_m⁻¹ for
    corners 1, 2 and minus their sum for corner 0."""
    g1, g2 = Dm_inv[:, 0, :], Dm_inv[:, 1, :]
    return np.stack([-g1 - g2, g1, g2], axis=1)


def linear_stiffness_product(u, triangles, grads, area, mu, lam):
    """K u of linear elasticity at rest (NumPy, for the stability limit):
    f_a = −W P(ε) ∇N_a with ε the small strain of the displacements u."""
    G = np.einsum("tai,taj->tij", u[triangles], grads)
    eps = 0.5 * (G + G.transpose(0, 2, 1))
    P = 2 * mu * eps + lam * np.trace(eps, axis1=1, axis2=2)[:, None, None] * np.eye(2)
    f = -area[:, None, None] * np.einsum("tij,taj->tai", P, grads)
    out = np.zeros_like(u)
    np.add.at(out, triangles.reshape(-1), f.reshape(-1, 2))
    return out


def vertex_neighbours(n, triangles):
    """CSR lists of the vertices that share a triangle with each vertex, sorted: start (n + 1,) and
    neighbours; the pattern of the implicit step's matrix (sandbox.cg.BlockSparseMatrix)."""
    edges = triangles[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    pairs = np.unique(np.concatenate([edges, edges[:, ::-1]]), axis=0)  # sorted by row, then column
    return np.searchsorted(pairs[:, 0], np.arange(n + 1)).astype(np.int32), pairs[:, 1].astype(np.int32)


def corner_blocks(triangles, adjacency_start, codes, neighbour_start, neighbours):
    """For adjacency entry k of vertex i (triangle e, corner c) and each corner b of e: the block
    of row i, column triangles[e, b] in the from_neighbours pattern (its diagonal when b = c)."""
    n = len(neighbour_start) - 1
    row = np.repeat(np.arange(n), np.diff(adjacency_start))  # the vertex of each adjacency entry
    column = triangles[codes // 3]  # (3T, 3): the vertices of each entry's triangle
    keys = np.repeat(np.arange(n), np.diff(neighbour_start)) * n + neighbours  # sorted: rows, then columns
    entry = np.searchsorted(keys, row[:, None] * n + column)
    blocks = np.where(column == row[:, None], neighbour_start[row][:, None] + row[:, None],
                      entry + row[:, None] + 1)
    return blocks.astype(np.int32)


@sandbox.register("fem")
class Fem(sandbox.Scene):
    """An elastic body of linear triangles: a cantilever, a dropped disc, a crushed block."""

    PARAMS = (
        Param("mesh", "beam", "the body: a rectangular beam, a disc, a blob from an outline, or a file", choices=MESHES),
        Param("nx", 16, "beam: cells along its length", low=1, high=1024),
        Param("ny", 4, "beam: cells across its height", low=1, high=256),
        Param("length", 2.0, "beam: length", "m", low=0.0, high=100.0, low_open=True),
        Param("height", 0.5, "beam: height", "m", low=0.0, high=100.0, low_open=True),
        Param("radius", 0.3, "disc: radius", "m", low=0.0, high=100.0, low_open=True),
        Param("cell", 0.06, "disc and blob: element size", "m", low=0.0, high=100.0, low_open=True),
        Param("outline", "", "blob: polygon 'x,y; x,y; ...' (m), counter-clockwise; empty: a three-lobed blob"),
        Param("mesh_file", "", "file: an .npz with x (N, 2) rest positions (m) and triangles (T, 3)"),
        Param("elevation", 1.5, "height of the body's lowest rest point above the ground", "m", low=-100.0, high=100.0),
        Param("pin", "left", "pinned vertices: none, or those at the left end (a cantilever)", choices=PINS),
        Param("material", "corotated", "hyperelastic material (materials.py)", choices=MATERIALS),
        Param("youngs", 1e6, "Young's modulus E", "Pa", low=0.0, high=1e13, low_open=True, interactive=True),
        Param("poisson", 0.3, "Poisson's ratio ν", low=-1.0, high=0.5, low_open=True, high_open=True,
              interactive=True),
        Param("density", 1000.0, "mass per rest area ρ", "kg/m²", low=0.0, high=1e6, low_open=True),
        Param("integrator", "symplectic_euler", "time integrator", choices=INTEGRATORS),
        Param("dt", 1 / 600, "seconds per substep", "s", low=0.0, high=10.0, low_open=True),
        Param("substeps", 10, "substeps per frame", low=1, high=100_000),
        Param("iterations", 200, "implicit: most conjugate-gradient iterations per step", low=1, high=100_000),
        Param("tolerance", 1e-4, "implicit: CG stops at this relative residual", low=0.0, high=1.0, low_open=True),
        Param("gravity", 9.81, "gravitational acceleration (downward)", "m/s²", low=0.0, high=1000.0,
              interactive=True),
        Param("damping", 0.0, "mass-proportional drag rate c: a = g − c v", "1/s", low=0.0, high=1e4,
              interactive=True),
        Param("ground", False, "collide with the ground y = 0"),
        Param("friction", 0.5, "Coulomb friction coefficient of the contacts", low=0.0, high=10.0, interactive=True),
        Param("obstacle", False, "collide with a round obstacle"),
        Param("obstacle_x", 0.0, "obstacle centre x", "m", low=-100.0, high=100.0),
        Param("obstacle_y", 0.0, "obstacle centre y", "m", low=-100.0, high=100.0),
        Param("obstacle_radius", 0.2, "obstacle radius", "m", low=0.0, high=100.0, low_open=True),
        Param("plate", False, "a heavy plate comes down on the body, rests, and lifts off"),
        Param("plate_bottom", 0.1, "plate: lowest height it comes down to", "m", low=-100.0, high=100.0),
        Param("plate_speed", 2.0, "plate: speed down and up", "m/s", low=0.0, high=1e4, low_open=True),
        Param("plate_hold", 0.3, "plate: seconds it rests at its lowest", "s", low=0.0, high=1e4),
    )
    PRESETS = {
        "default": {},
        "beam": {},
        "drop": dict(mesh="disc", pin="none", elevation=1.0, ground=True, youngs=2e5, dt=1 / 1200, substeps=20),
        "crush": dict(mesh="beam", nx=8, ny=4, length=1.0, height=0.5, pin="none", elevation=0.0,
                      ground=True, plate=True, material="neo_hookean", youngs=1e5, dt=1 / 2400,
                      substeps=40, plate_bottom=0.02, plate_speed=10.0, plate_hold=0.3, damping=10.0),
        "stiff": dict(youngs=1e9),
        "incompressible": dict(mesh="disc", pin="none", elevation=1.0, ground=True, youngs=2e5, poisson=0.49,
                               dt=1 / 3000, substeps=50),
    }
    PRESET_DOCS = {
        "default": "the cantilever beam (same as beam)",
        "beam": "a cantilever, pinned at its left end, bending under gravity",
        "drop": "an elastic disc dropped on the ground",
        "crush": "a block crushed by a heavy plate until triangles invert, then released: it recovers",
        "stiff": "the beam with E 1000× higher: symplectic Euler is stopped by the guard; "
                 "integrator=implicit_euler is stable",
        "incompressible": "the dropped disc with ν = 0.49: its area barely changes",
    }
    METRICS = {
        "time": "simulated seconds",
        "energy.kinetic": "Σ m |v|²/2 (J; energies are per metre of depth)",
        "energy.potential": "Σ m g y (J)",
        "energy.elastic": "Σ W Ψ(F) (J)",
        "energy.total": "kinetic + potential + elastic (J)",
        "momentum.x": "Σ m v_x (kg m/s)",
        "momentum.y": "Σ m v_y (kg m/s)",
        "elements.inverted": "triangles with negative signed area",
        "area.rel_error": "(Σ signed area − Σ rest area) / Σ rest area",
        "tip.deflection": "beam: how far the tip (mid-height of the free end) has sunk below its rest height (m)",
        "solver.iterations": "implicit: CG iterations of the last step",
    }
    grab_radius = 0.1

    # -- parameters and mesh ------------------------------------------------------------------
    def validate(self, p):
        X, triangles = self.rest_mesh(p)
        meshes.check_mesh(X, triangles, where=f"mesh={p.mesh}")
        if p.plate and not p.ground:
            raise ParamError("plate=true needs ground=true: the plate crushes the body against the ground")
        self.X, self.triangles = X, meshes.counter_clockwise(X, triangles)

    @staticmethod
    def rest_mesh(p):
        """The rest mesh (X, triangles) of the parameters, lowest point at y = elevation."""
        if p.mesh == "beam":
            X, triangles = meshes.beam(p.length, p.height, p.nx, p.ny)
        elif p.mesh == "disc":
            X, triangles = meshes.disc(p.radius, p.cell)
        elif p.mesh == "blob":
            outline = meshes.parse_outline(p.outline) if p.outline.strip() else meshes.default_outline(1.0)
            X, triangles = meshes.blob(outline, p.cell)
        else:
            if not p.mesh_file:
                raise ParamError("mesh=file needs mesh_file=PATH.npz (arrays x and triangles)")
            X, triangles = meshes.load_npz(p.mesh_file)
            meshes.check_mesh(X, triangles, where=f"mesh_file={p.mesh_file}")
            X = X - [0.0, X[:, 1].min()]
        return X + [0.0, p.elevation], triangles

    @property
    def view(self):
        lo, hi = self.X.min(axis=0), self.X.max(axis=0)
        span = float((hi - lo).max())
        x0, x1 = lo[0] - 0.25 * span, hi[0] + 0.25 * span
        y0 = -0.05 * span if self.p.ground else lo[1] - (0.75 * span if self.p.pin == "left" else 0.25 * span)
        return (x0, y0, x1, max(hi[1] + 0.25 * span, y0 + 0.75 * (x1 - x0)))

    @property
    def energy_growth(self):
        """How far energy.total may rise, in energy_scale units: 0.5, plus for symplectic Euler the
        swing its E legitimately has below the limit, up to (1 + z/2)/(1 − z/2) at z = dt·ω_max (it
        conserves Q = E − (dt/2) ∇U·v, see sandbox/guard.py). The plate and the mouse do work on
        the body: no bound while they can."""
        if self.p.plate or self.drag_index >= 0:
            return None
        if self.p.integrator == "symplectic_euler":
            z = self.p.dt * self.omega_max()
            if z < 2.0:
                return 0.5 + (1 + z / 2) / (1 - z / 2) - 1
        return 0.5

    # -- allocation and state -------------------------------------------------------------------
    def build(self):
        p, X, triangles = self.p, self.X, self.triangles
        n, t = len(X), len(triangles)
        Dm_inv, area = rest_geometry(X, triangles)
        self.rest_area_np, self.grads = area, shape_gradients(Dm_inv)
        self.mass_np = lumped_masses(n, triangles, area, p.density)
        self.pinned_np = (X[:, 0] <= X[:, 0].min() + 1e-9 * max(1.0, np.ptp(X[:, 0]))) if p.pin == "left" \
            else np.zeros(n, bool)
        start, codes = vertex_adjacency(n, triangles)
        f = sandbox.runtime.np_float()
        self.x, self.v = self.array("x", n, "vec2"), self.array("v", n, "vec2")
        self.tri = self.array("triangles", t, "ivec3")
        self.rest_inverse, self.rest_area = self.array("rest_inverse", t, "mat2"), self.array("rest_area", t)
        self.mass, self.pinned = self.array("mass", n), self.array("pinned", n, "int")
        self.adjacency_start, self.adjacency = self.array("adjacency_start", n + 1, "int"), self.array("adjacency", 3 * t, "int")
        self.element_terms, self.vertex_terms = self.array("element_terms", (t, 2)), self.array("vertex_terms", (n, 2))
        self.tri.from_numpy(triangles.astype(np.int32))
        self.rest_inverse.from_numpy(Dm_inv.astype(f))
        self.rest_area.from_numpy(area.astype(f))
        self.mass.from_numpy(self.mass_np.astype(f))
        self.pinned.from_numpy(self.pinned_np.astype(np.int32))
        self.adjacency_start.from_numpy(start)
        self.adjacency.from_numpy(codes)
        if p.integrator == "symplectic_euler":  # the substep writes new buffers, then they swap
            self.x_next, self.v_next = self.array("x_next", n, "vec2"), self.array("v_next", n, "vec2")
        else:
            self.stiffness = self.array("stiffness", (t, 3, 3), "mat2")
            self.rhs, self.dv = self.array("rhs", n, "vec2"), self.array("dv", n, "vec2")
            neighbour_start, neighbours = vertex_neighbours(n, triangles)
            self.matrix = BlockSparseMatrix.from_neighbours(neighbour_start, neighbours, self.array)
            self.corner_blocks = self.array("corner_blocks", (3 * t, 3), "int")
            self.corner_blocks.from_numpy(corner_blocks(triangles, start, codes, neighbour_start, neighbours))
            self.solver = ConjugateGradient(n, self.array)
        self.tip = self.tip_vertex()
        self._omega_max = None

    def tip_vertex(self):
        """The cantilever's tip: the vertex at mid-height of the free end (None unless a pinned beam)."""
        if self.p.mesh != "beam" or self.p.pin != "left":
            return None
        X = self.X
        right = np.flatnonzero(X[:, 0] >= X[:, 0].max() - 1e-9)
        mid = 0.5 * (X[right, 1].min() + X[right, 1].max())
        return int(right[np.argmin(np.abs(X[right, 1] - mid))])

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

    # -- the plate's prescribed motion -----------------------------------------------------------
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

    # -- integrators ------------------------------------------------------------------------------
    def advance(self):
        p = self.p
        step = self.implicit_step if p.integrator == "implicit_euler" else self.symplectic_step
        t = self.time
        for _ in range(p.substeps):
            step(t)
            t += p.dt
        return p.substeps * p.dt

    def contact_args(self, t):
        p = self.p
        plate_y, plate_vy = self.plate_motion(t + p.dt) if p.plate else (0.0, 0.0)
        return (p.friction, p.obstacle_x, p.obstacle_y, p.obstacle_radius, plate_y, plate_vy)

    def symplectic_step(self, t):
        p = self.p
        mu, lam = lame(p.youngs, p.poisson)
        symplectic_substep(self.x, self.v, self.x_next, self.v_next, self.tri, self.rest_inverse, self.rest_area,
                           self.adjacency_start, self.adjacency, self.mass, self.pinned,
                           MATERIALS.index(p.material), p.ground, p.obstacle, p.plate, mu, lam, p.dt,
                           p.gravity, p.damping, *self.contact_args(t), self.drag_index,
                           float(self.drag_target[0]), float(self.drag_target[1]))
        self.x, self.x_next, self.v, self.v_next = self.x_next, self.x, self.v_next, self.v

    def implicit_step(self, t):
        p = self.p
        if self.drag_index >= 0:  # the dragged vertex moves to the mouse in this step
            v = self.v.to_numpy()
            v[self.drag_index] = (self.drag_target - self.x.to_numpy()[self.drag_index]) / p.dt
            self.v.from_numpy(v)
        self.assemble_system()
        # Warm start from the last step's Δv: in a steady motion it changes little.
        self.iterations, self.residual = self.solver.solve(self.matrix, self.rhs, self.dv, p.tolerance,
                                                           p.iterations)
        implicit_finish(self.x, self.v, self.dv, self.pinned, p.ground, p.obstacle, p.plate, p.dt,
                        *self.contact_args(t), self.drag_index)

    def assemble_system(self):
        """The implicit step's matrix (self.matrix) and right-hand side (self.rhs) at the current state."""
        p = self.p
        mu, lam = lame(p.youngs, p.poisson)
        implicit_system(self.x, self.v, self.tri, self.rest_inverse, self.rest_area, self.stiffness,
                        self.adjacency_start, self.adjacency, self.corner_blocks, self.mass, self.pinned,
                        self.matrix.row_start, self.matrix.blocks, self.rhs, self.dv, MATERIALS.index(p.material),
                        mu, lam, p.dt, p.gravity, p.damping, self.drag_index)

    # -- measuring ---------------------------------------------------------------------------------
    def measure(self):
        p = self.p
        mu, lam = lame(p.youngs, p.poisson)
        measure_terms(self.x, self.v, self.tri, self.rest_inverse, self.rest_area, self.mass,
                      self.element_terms, self.vertex_terms, MATERIALS.index(p.material), mu, lam, p.gravity)
        elem = self.element_terms.to_numpy().astype(np.float64)
        kinetic, potential = self.vertex_terms.to_numpy().astype(np.float64).sum(axis=0)
        elastic = float(elem[:, 0].sum())
        v = self.v.to_numpy().astype(np.float64)
        rest = float(self.rest_area_np.sum())
        out = {
            "energy.kinetic": kinetic, "energy.potential": potential, "energy.elastic": elastic,
            "energy.total": kinetic + potential + elastic,
            "momentum.x": float(self.mass_np @ v[:, 0]), "momentum.y": float(self.mass_np @ v[:, 1]),
            "elements.inverted": float(np.count_nonzero(elem[:, 1] < 0)),
            "area.rel_error": (float(elem[:, 1].sum()) - rest) / rest,
        }
        if self.tip is not None:
            out["tip.deflection"] = float(self.X[self.tip, 1] - self.x.to_numpy()[self.tip, 1])
        if p.integrator == "implicit_euler":
            out["solver.iterations"] = float(self.iterations)
        return out

    def elastic_forces(self):
        """The elastic vertex forces of the current positions, (N, 2) (what the integrators use)."""
        mu, lam = lame(self.p.youngs, self.p.poisson)
        if not hasattr(self, "forces"):  # allocated on first use: the integrators do not need it
            self.forces = self.array("forces", len(self.X), "vec2")
        elastic_forces(self.x, self.tri, self.rest_inverse, self.rest_area, self.adjacency_start,
                       self.adjacency, self.forces, MATERIALS.index(self.p.material), mu, lam)
        return self.forces.to_numpy().astype(np.float64)

    def omega_max(self):
        """The highest angular frequency of the mesh at rest, ω_max = sqrt(λ_max(M⁻¹ K)) of linear
        elasticity (every material linearises to it), K applied matrix-free to the free vertices:
        a Lanczos estimate (sandbox.guard.lanczos_top), which approaches λ_max from below."""
        if self._omega_max is None:
            mu, lam = lame(self.p.youngs, self.p.poisson)
            free = ~self.pinned_np[:, None]

            def apply(u):
                return -linear_stiffness_product(u, self.triangles, self.grads, self.rest_area_np, mu, lam) \
                    / self.mass_np[:, None] * free

            mass = np.where(self.pinned_np, 0.0, self.mass_np)
            lam_max, _ = sandbox.guard.lanczos_top(apply, mass, steps=60)
            self._omega_max = math.sqrt(max(lam_max, 0.0))
        return self._omega_max

    def stability_limit(self):
        if self.p.integrator != "symplectic_euler":
            return None
        return sandbox.guard.Limit(self.p.dt * self.omega_max(), 2.0, "Lanczos estimate, linear elasticity at rest",
                                   needs="symplectic Euler needs dt·ω_max < 2")

    def energy_scale(self):
        # The energy the body holds at the start, measured from the ground, or its weight times
        # its size where that is small.
        size = float(np.ptp(self.X, axis=0).max())
        weight = float(self.mass_np.sum()) * max(self.p.gravity, 1e-9) * size
        return max(abs(self._reference_energy or 0.0), weight, 1e-12)

    def state(self):
        return {"x": self.x.to_numpy(), "v": self.v.to_numpy()}

    def draw(self, canvas):
        canvas.clear((0.96, 0.96, 0.94))
        x0, y0, x1, y1 = self.view
        if self.p.ground:
            canvas.polygon(np.array([[x0 - 1, y0 - 1], [x1 + 1, y0 - 1], [x1 + 1, 0.0], [x0 - 1, 0.0]]),
                           (0.55, 0.5, 0.45))
        if self.p.obstacle:
            canvas.discs(np.array([[self.p.obstacle_x, self.p.obstacle_y]]), self.p.obstacle_radius, (0.45, 0.45, 0.5))
        x = self.x.to_numpy().astype(np.float64)
        corners = x[self.triangles]
        area = 0.5 * np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        ratio = np.clip(area / self.rest_area_np, 0.0, 2.0)[:, None]
        # Blue where compressed, orange where stretched, red where inverted.
        colors = np.where(ratio < 1, (1 - ratio) * [0.2, 0.4, 0.9] + ratio * [0.85, 0.85, 0.8],
                          (2 - ratio) * [0.85, 0.85, 0.8] + (ratio - 1) * [0.95, 0.6, 0.2])
        colors[area < 0] = [0.9, 0.1, 0.1]
        t = len(self.triangles)
        canvas.polygons(corners.reshape(-1, 2), np.arange(t) * 3, np.full(t, 3), colors)
        edges = np.concatenate([self.triangles[:, [0, 1]], self.triangles[:, [1, 2]], self.triangles[:, [2, 0]]])
        edges = np.unique(np.sort(edges, axis=1), axis=0)
        canvas.segments(x, edges, 0.004 * (x1 - x0), (0.25, 0.25, 0.3))
        if self.pinned_np.any():
            canvas.discs(x, 0.01 * (x1 - x0), (0.1, 0.1, 0.1), indices=np.flatnonzero(self.pinned_np).astype(np.int32))
        if self.p.plate:
            plate_y, _ = self.plate_motion(self.time)
            canvas.polygon(np.array([[x0 - 1, plate_y], [x1 + 1, plate_y], [x1 + 1, plate_y + 0.1 * (y1 - y0)],
                                     [x0 - 1, plate_y + 0.1 * (y1 - y0)]]), (0.35, 0.35, 0.4))
