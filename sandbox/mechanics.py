"""The two energies every lesson with point masses reports, as Taichi functions.

They belong to no single technique, so they live here once; each lesson pairs its own forces
with its own energies.
"""
import taichi as ti


@ti.func
def kinetic_energy(m: float, v):
    """E_k = m |v|² / 2."""
    return 0.5 * m * v.dot(v)


@ti.func
def potential_energy(m: float, x, gravity: float):
    """E_p = m g y (zero at the ground, y = 0)."""
    return m * gravity * x.y
