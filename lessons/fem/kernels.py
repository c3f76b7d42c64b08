"""The FEM lesson's kernels: a symplectic Euler substep (each vertex gathers its triangles' corner
forces: no atomic scatter, so a run is bit-identical on any number of threads), the implicit
Euler step's assembly and finish, and the measurements.

A kernel takes the mesh's arrays as one argument pack (:data:`Mesh`), the state as another, and
the substep's scalars in one small array ``c`` (indices MU, LAM, ... below; Fem.coefficients fills
it): each kernel argument costs launch time, and the CPU backend reads such an array in place.
"""
import taichi as ti

import sandbox
from sandbox.mechanics import kinetic_energy, potential_energy

from .contacts import contacts
from .elements import (corner_force, deformation_gradient, external_acceleration, shape_gradient, shape_matrix,
                       symplectic_euler_step)
from .materials import definite_stress_differential, energy_density, piola_stress

vec2 = sandbox.vec2
mat2 = sandbox.mat2

# The substep's scalars, by their index in the coefficient array.
MU, LAM, DT, GRAVITY, DAMPING, FRICTION, OB_X, OB_Y, OB_RADIUS, PLATE_Y, PLATE_VY, DRAG_X, DRAG_Y = range(13)

_array = ti.types.ndarray()
#: The mesh: triangles, their rest D_m⁻¹ and areas W, the vertex → (triangle, corner) list
#: (CSR: adjacency_start, then codes e·3 + c), the lumped masses and which vertices are pinned.
Mesh = ti.types.argpack(triangles=_array, rest_inverse=_array, rest_area=_array, adjacency_start=_array,
                        adjacency=_array, mass=_array, pinned=_array)
#: Symplectic Euler's state and the state it writes (the two swap roles every substep).
State = ti.types.argpack(x=_array, v=_array, x_next=_array, v_next=_array)
#: The implicit step's system: the triangles' stiffness blocks, where each lands in the matrix
#: (corner_blocks), the matrix (row_start, blocks), the right-hand side and the unknown Δv.
System = ti.types.argpack(stiffness=_array, corner_blocks=_array, row_start=_array, blocks=_array, rhs=_array,
                          dv=_array)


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
def vertex_force(x: ti.template(), mesh: ti.template(), i, material: ti.template(), mu: float, lam: float):
    """f_i = Σ over the triangles e at vertex i (corner c) of f_c(e). ``adjacency`` holds e·3 + c,
    sorted, so the sum has the same order on any number of threads; each vertex evaluates P of
    its own triangles (3 evaluations per triangle, and one parallel loop instead of two)."""
    f = vec2(0.0)
    for k in range(mesh.adjacency_start[i], mesh.adjacency_start[i + 1]):
        e, c = mesh.adjacency[k] // 3, mesh.adjacency[k] % 3
        tri = mesh.triangles[e]
        F = deformation_gradient(x[tri[0]], x[tri[1]], x[tri[2]], mesh.rest_inverse[e])
        f += corner_force(piola_stress(F, material, mu, lam), mesh.rest_inverse[e], mesh.rest_area[e], c)
    return f


@ti.func
def vertex_stiffness_product(p: ti.template(), mesh: ti.template(), stiffness: ti.template(), i):
    """(K p)_i = Σ over the triangles e at vertex i (corner c) of Σ_b K_cb(e) p_b: the change of
    the force on i when the vertices move by p."""
    kp = vec2(0.0)
    for k in range(mesh.adjacency_start[i], mesh.adjacency_start[i + 1]):
        e, c = mesh.adjacency[k] // 3, mesh.adjacency[k] % 3
        for b in ti.static(range(3)):
            kp += stiffness[e, c, b] @ p[mesh.triangles[e][b]]
    return kp


@ti.func
def is_held(i, pinned: ti.template(), drag_index: int):
    """Pinned vertices and the one the mouse drags move as they are told, not by the forces."""
    return pinned[i] != 0 or i == drag_index


@ti.func
def contacts_of(x, v, c: ti.template(), ground: ti.template(), obstacle: ti.template(), plate: ti.template()):
    """The contacts (contacts.py) with the substep's obstacle and plate."""
    return contacts(x, v, ground, obstacle, plate, c[FRICTION], c[OB_X], c[OB_Y], c[OB_RADIUS], c[PLATE_Y],
                    c[PLATE_VY])


# -- kernels: one parallel loop per substep (each launch has a fixed cost: waking the threads) -----
@ti.kernel
def symplectic_substep(s: State, mesh: Mesh, c: ti.types.ndarray(), drag_index: int, material: ti.template(),
                       ground: ti.template(), obstacle: ti.template(), plate: ti.template()):
    """(x, v) → (x_next, v_next): the forces read the old positions only (Jacobi style)."""
    for i in s.x:
        dt = c[DT]
        xi, vi = s.x[i], s.v[i]
        if i == drag_index:
            target = vec2(c[DRAG_X], c[DRAG_Y])
            xi, vi = target, (target - xi) / dt
        elif mesh.pinned[i] == 0:
            f = vertex_force(s.x, mesh, i, material, c[MU], c[LAM])
            xi, vi = symplectic_euler_step(xi, vi, f, mesh.mass[i], dt, c[GRAVITY], c[DAMPING])
            xi, vi = contacts_of(xi, vi, c, ground, obstacle, plate)
        s.x_next[i], s.v_next[i] = xi, vi


@ti.kernel
def implicit_system(x: ti.types.ndarray(), v: ti.types.ndarray(), mesh: Mesh, system: System,
                    c: ti.types.ndarray(), drag_index: int, material: ti.template()):
    """The Newton step of implicit Euler, linearised at (x, v) (Baraff & Witkin 1998):
    (M (1 + c dt) − dt² K) Δv = dt (f + M a_ext(v) + dt K v),  K = ∂f/∂x assembled from each
    triangle's 6×6 stiffness (from the definite ∂P/∂F, kept as 3×3 blocks K_ab): row i of the
    matrix gathers −dt² K_cb of every triangle at i (corner c) into the block of its vertex b
    (``corner_blocks``), in the adjacency's order. Pinned and dragged vertices keep Δv = 0: their
    rows are the identity and the other rows drop their columns."""
    for e in mesh.triangles:
        tri = mesh.triangles[e]
        F = deformation_gradient(x[tri[0]], x[tri[1]], x[tri[2]], mesh.rest_inverse[e])
        store_element_stiffness(system.stiffness, e, F, mesh.rest_inverse[e], mesh.rest_area[e], material, c[MU],
                                c[LAM])
    for i in x:
        dt = c[DT]
        for k in range(system.row_start[i], system.row_start[i + 1]):
            system.blocks[k] = mat2(0.0)
        if is_held(i, mesh.pinned, drag_index):
            system.rhs[i], system.dv[i] = vec2(0.0), vec2(0.0)
            system.blocks[system.row_start[i]] = mat2([[1.0, 0.0], [0.0, 1.0]])
        else:
            for k in range(mesh.adjacency_start[i], mesh.adjacency_start[i + 1]):
                e, corner = mesh.adjacency[k] // 3, mesh.adjacency[k] % 3
                for b in ti.static(range(3)):
                    if not is_held(mesh.triangles[e][b], mesh.pinned, drag_index):
                        slot = system.corner_blocks[k, b]  # (a plain store: only this row's thread writes it)
                        system.blocks[slot] = system.blocks[slot] - dt * dt * system.stiffness[e, corner, b]
            identity = mat2([[1.0, 0.0], [0.0, 1.0]])
            system.blocks[system.row_start[i]] += mesh.mass[i] * (1.0 + c[DAMPING] * dt) * identity
            f = vertex_force(x, mesh, i, material, c[MU], c[LAM])
            kv = vertex_stiffness_product(v, mesh, system.stiffness, i)
            system.rhs[i] = dt * (f + mesh.mass[i] * external_acceleration(v[i], c[GRAVITY], c[DAMPING]) + dt * kv)


@ti.kernel
def implicit_finish(x: ti.types.ndarray(), v: ti.types.ndarray(), dv: ti.types.ndarray(),
                    pinned: ti.types.ndarray(), c: ti.types.ndarray(), drag_index: int, ground: ti.template(),
                    obstacle: ti.template(), plate: ti.template()):
    """v' = v + Δv;  x' = x + dt v'; then the contacts."""
    for i in x:
        if pinned[i] == 0 or i == drag_index:
            vi = v[i] + dv[i]
            xi = x[i] + c[DT] * vi
            if i != drag_index:
                xi, vi = contacts_of(xi, vi, c, ground, obstacle, plate)
            x[i], v[i] = xi, vi


@ti.kernel
def elastic_forces(x: ti.types.ndarray(), mesh: Mesh, out: ti.types.ndarray(), material: ti.template(), mu: float,
                   lam: float):
    """The elastic force on every vertex (what the integrators use), for tests and plots."""
    for i in x:
        out[i] = vertex_force(x, mesh, i, material, mu, lam)


@ti.kernel
def measure_terms(x: ti.types.ndarray(), v: ti.types.ndarray(), mesh: Mesh, element_terms: ti.types.ndarray(),
                  vertex_terms: ti.types.ndarray(), material: ti.template(), mu: float, lam: float, gravity: float):
    """Per triangle: W Ψ(F) and the signed area det(D_s)/2; per vertex: E_k and E_p."""
    for e in mesh.triangles:
        Ds = shape_matrix(x, mesh.triangles[e])
        element_terms[e, 0] = mesh.rest_area[e] * energy_density(Ds @ mesh.rest_inverse[e], material, mu, lam)
        element_terms[e, 1] = 0.5 * Ds.determinant()
    for i in x:
        vertex_terms[i, 0] = kinetic_energy(mesh.mass[i], v[i])
        vertex_terms[i, 1] = potential_energy(mesh.mass[i], x[i], gravity)
