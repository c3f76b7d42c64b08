"""The 3D FEM lesson's kernels: a symplectic Euler substep (the elements' forces into their own
slots, then each vertex gathers its corners': no atomic scatter, so a run is bit-identical on any
number of threads), the implicit Euler step's assembly and finish, and the measurements.

A kernel takes the mesh's arrays as one argument pack (:data:`Mesh`), the state as another, and
the substep's scalars in one small array ``c`` (indices MU, LAM, ... below; Fem3d.coefficients
fills it): each kernel argument costs launch time, and the CPU backend reads such an array in place.
"""
import taichi as ti

import sandbox
from sandbox.mechanics import kinetic_energy, potential_energy

from .contacts import contacts
from .elements import (corner_force, deformation_gradient, element_forces, external_acceleration, held_position,
                       shape_gradient, symplectic_euler_step)
from .materials import LINEAR, energy_density, piola_stress, polar_rotation

# The substep's scalars, by their index in the coefficient array.
(MU, LAM, DT, GRAVITY, DAMPING, FRICTION, OB_X, OB_Y, OB_Z, OB_RADIUS, PLATE_Y, PLATE_VY, TWIST_ANGLE, AXIS_Y,
 AXIS_Z, DRAG_X, DRAG_Y, DRAG_Z) = range(18)

_array = ti.types.ndarray()
#: The mesh: rest positions, tetrahedra, their rest D_m⁻¹ and volumes V, each tetrahedron's slot
#: for its corner forces H (rewritten every substep), the vertex → (tetrahedron, corner) list
#: (CSR: adjacency_start, then codes e·4 + c), the lumped masses and the pin codes.
Mesh = ti.types.argpack(rest=_array, tets=_array, rest_inverse=_array, rest_volume=_array, H=_array,
                        adjacency_start=_array, adjacency=_array, mass=_array, pinned=_array)
#: Symplectic Euler's state and the state it writes (the two swap roles every substep).
State = ti.types.argpack(x=_array, v=_array, x_next=_array, v_next=_array)
#: The implicit step's system: the tetrahedra's stiffness blocks, where each lands in the matrix
#: (corner_blocks), the matrix (row_start, blocks), the right-hand side and the unknown Δv.
System = ti.types.argpack(stiffness=_array, corner_blocks=_array, row_start=_array, blocks=_array, rhs=_array,
                          dv=_array)


@ti.func
def store_element_forces(x: ti.template(), mesh: ti.template(), material: ti.template(), mu: float, lam: float):
    """H_e of every tetrahedron: P evaluated once per element (its own slot: no race)."""
    for e in range(mesh.tets.shape[0]):
        F = deformation_gradient(x, mesh.tets[e], mesh.rest_inverse[e])
        mesh.H[e] = element_forces(piola_stress(F, material, mu, lam), mesh.rest_inverse[e], mesh.rest_volume[e])


@ti.func
def vertex_force(mesh: ti.template(), i):
    """f_i = Σ over the tetrahedra e at vertex i (corner c) of f_c(e), in the sorted order of
    ``adjacency`` (codes e·4 + c): the same sum on any number of threads."""
    f = ti.Vector([0.0, 0.0, 0.0])
    for k in range(mesh.adjacency_start[i], mesh.adjacency_start[i + 1]):
        f += corner_force(mesh.H[mesh.adjacency[k] // 4], mesh.adjacency[k] % 4)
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
def contacts_of(x, v, c: ti.template(), ground: ti.template(), obstacle: ti.template(), plate: ti.template()):
    """The contacts (contacts.py) with the substep's sphere and plate."""
    return contacts(x, v, ground, obstacle, plate, c[FRICTION], ti.Vector([c[OB_X], c[OB_Y], c[OB_Z]]), c[OB_RADIUS],
                    c[PLATE_Y], c[PLATE_VY])


@ti.func
def held_target(i, mesh: ti.template(), c: ti.template(), drag_index: int):
    """Where a held vertex goes this substep: to the mouse if dragged, else where its pin holds it."""
    target = ti.Vector([c[DRAG_X], c[DRAG_Y], c[DRAG_Z]])
    if i != drag_index:
        target = held_position(mesh.rest[i], mesh.pinned[i], c[TWIST_ANGLE], c[AXIS_Y], c[AXIS_Z])
    return target


# -- kernels -------------------------------------------------------------------------------------
@ti.kernel
def symplectic_substep(s: State, mesh: Mesh, c: ti.types.ndarray(), drag_index: int, material: ti.template(),
                       ground: ti.template(), obstacle: ti.template(), plate: ti.template()):
    """(x, v) → (x_next, v_next): the forces read the old positions only (Jacobi style); the
    elements' forces first, then each vertex gathers its own."""
    store_element_forces(s.x, mesh, material, c[MU], c[LAM])
    for i in range(s.x.shape[0]):
        dt = c[DT]
        xi, vi = s.x[i], s.v[i]
        if i == drag_index or mesh.pinned[i] != 0:
            target = held_target(i, mesh, c, drag_index)
            xi, vi = target, (target - xi) / dt
        else:
            xi, vi = symplectic_euler_step(xi, vi, vertex_force(mesh, i), mesh.mass[i], dt, c[GRAVITY], c[DAMPING])
            xi, vi = contacts_of(xi, vi, c, ground, obstacle, plate)
        s.x_next[i], s.v_next[i] = xi, vi


@ti.kernel
def implicit_system(x: ti.types.ndarray(), v: ti.types.ndarray(), mesh: Mesh, system: System,
                    c: ti.types.ndarray(), drag_index: int, material: ti.template()):
    """One linearised step of implicit Euler (Baraff & Witkin 1998):
    (M (1 + c dt) − dt² K) Δv = dt (f + M a_ext(v) + dt K v),  K = ∂f/∂x in 3×3 blocks from each
    tetrahedron's K_ab (``store_element_stiffness``): row i gathers −dt² K_cb of every tetrahedron
    at i (corner c) into the block of its vertex b (``corner_blocks``), in the adjacency's order.
    Held vertices (pinned, dragged) keep Δv = 0: their rows are the identity, the other rows drop
    their columns."""
    I = sandbox.mat3([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    for e in range(mesh.tets.shape[0]):
        F = deformation_gradient(x, mesh.tets[e], mesh.rest_inverse[e])
        mesh.H[e] = element_forces(piola_stress(F, material, c[MU], c[LAM]), mesh.rest_inverse[e],
                                   mesh.rest_volume[e])
        store_element_stiffness(system.stiffness, e, F, mesh.rest_inverse[e], mesh.rest_volume[e], material, c[MU],
                                c[LAM])
    for i in range(x.shape[0]):
        dt = c[DT]
        for k in range(system.row_start[i], system.row_start[i + 1]):
            system.blocks[k] = I * 0.0
        if mesh.pinned[i] != 0 or i == drag_index:
            system.rhs[i], system.dv[i] = ti.Vector([0.0, 0.0, 0.0]), ti.Vector([0.0, 0.0, 0.0])
            system.blocks[system.row_start[i]] = I
        else:
            kv = ti.Vector([0.0, 0.0, 0.0])
            for k in range(mesh.adjacency_start[i], mesh.adjacency_start[i + 1]):
                e, corner = mesh.adjacency[k] // 4, mesh.adjacency[k] % 4
                for b in range(4):
                    j = mesh.tets[e][b]
                    kv += system.stiffness[e, corner, b] @ v[j]
                    if mesh.pinned[j] == 0 and j != drag_index:
                        slot = system.corner_blocks[k, b]  # (a plain store: only this row's thread writes it)
                        system.blocks[slot] = system.blocks[slot] - dt * dt * system.stiffness[e, corner, b]
            system.blocks[system.row_start[i]] += mesh.mass[i] * (1.0 + c[DAMPING] * dt) * I
            f = vertex_force(mesh, i)
            system.rhs[i] = dt * (f + mesh.mass[i] * external_acceleration(v[i], c[GRAVITY], c[DAMPING]) + dt * kv)


@ti.kernel
def implicit_finish(x: ti.types.ndarray(), v: ti.types.ndarray(), dv: ti.types.ndarray(), mesh: Mesh,
                    c: ti.types.ndarray(), drag_index: int, ground: ti.template(), obstacle: ti.template(),
                    plate: ti.template()):
    """v' = v + Δv;  x' = x + dt v'; then the contacts. Held vertices go where they are held."""
    for i in range(x.shape[0]):
        dt = c[DT]
        xi, vi = x[i], v[i]
        if i == drag_index or mesh.pinned[i] != 0:
            target = held_target(i, mesh, c, drag_index)
            xi, vi = target, (target - xi) / dt
        else:
            vi = vi + dv[i]
            xi = xi + dt * vi
            xi, vi = contacts_of(xi, vi, c, ground, obstacle, plate)
        x[i], v[i] = xi, vi


@ti.kernel
def elastic_forces(x: ti.types.ndarray(), mesh: Mesh, out: ti.types.ndarray(), material: ti.template(), mu: float,
                   lam: float):
    """The elastic force on every vertex (what the integrator uses), for tests and plots."""
    store_element_forces(x, mesh, material, mu, lam)
    for i in range(x.shape[0]):
        out[i] = vertex_force(mesh, i)


@ti.kernel
def measure_terms(x: ti.types.ndarray(), v: ti.types.ndarray(), mesh: Mesh, element_terms: ti.types.ndarray(),
                  vertex_terms: ti.types.ndarray(), material: ti.template(), mu: float, lam: float, gravity: float):
    """Per tetrahedron: V Ψ(F) and the signed volume V det F; per vertex: E_k and E_p."""
    for e in range(mesh.tets.shape[0]):
        F = deformation_gradient(x, mesh.tets[e], mesh.rest_inverse[e])
        element_terms[e, 0] = mesh.rest_volume[e] * energy_density(F, material, mu, lam)
        element_terms[e, 1] = mesh.rest_volume[e] * F.determinant()
    for i in range(x.shape[0]):
        vertex_terms[i, 0] = kinetic_energy(mesh.mass[i], v[i])
        vertex_terms[i, 1] = potential_energy(mesh.mass[i], x[i], gravity)
