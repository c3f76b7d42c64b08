"""Contacts between bodies: the particles of different bodies push each other apart.

Each substep the particles are sorted into sandbox.grid's uniform grid, of cells at least as
wide as the largest reach s (r_i + r_j), over the box that holds them (the grid clamps what lies
outside into its edge cells): every particle that touches particle i lies in the 3 × 3 cells
around i's. The search lists each particle's partners once a substep, gathering them in the
grid's fixed order; ``contact_passes`` Jacobi passes with split masses then project them
(contact_correction). Nothing is scattered with atomics outside the grid's deterministic sort.
"""
import functools

import taichi as ti

import sandbox
from sandbox import grid
from sandbox.types import argpack

from .formulas import contact_correction, in_contact
from .solver import Coefficients, bodies_pack, body_substep, collide, inverse_mass, split_inverse_mass

vec2 = sandbox.vec2

MEASURE, LIST = 0, 1     # what contacts_of does with each contact it finds
MOST_PARTNERS = 32       # partners a particle's list holds in a substep (more than a dense pile gives)

#: The contacts' arrays and the grid's geometry (origin, cell, cells per axis) for this frame.
Contacts = argpack(body_of=ti.types.ndarray(), point_cell=ti.types.ndarray(), cell_count=ti.types.ndarray(),
                   cell_start=ti.types.ndarray(), order=ti.types.ndarray(), partners=ti.types.ndarray(),
                   contact_share=ti.types.ndarray(), contact_delta=ti.types.ndarray(), x0=float, y0=float, h=float,
                   nx=ti.i32, ny=ti.i32)


@ti.func
def sort_particles(b: ti.template(), g: ti.template()):
    """The grid of the current positions: each particle's cell, then the counting sort in one
    serial pass (call at the top level of a kernel)."""
    for i in b.x:
        g.point_cell[i] = grid.cell_at(b.x[i], g.x0, g.y0, g.h, g.nx, g.ny)
    grid.sort_by_cell_serially(g.point_cell, g.cell_count, g.cell_start, g.order)


@ti.func
def contacts_of(i, b: ti.template(), g: ti.template(), listing: ti.template(), scale, mode: ti.template()):
    """The grid search: particle i's contacts with the particles of other bodies, gathered from
    the 3 × 3 cells around it in the grid's order. Returns their number and their deepest
    overlap max (reach - L); with mode LIST it also writes them, the first listing.shape[1] - 1 of
    them, to listing[i, 1:] and their number to listing[i, 0]. The test |x_i - x_j|² < reach² is
    symmetric, so j is i's partner exactly when i is j's. (Nested ifs: Taichi's ``and``
    evaluates both sides, and each test reads more of j than the one before.)"""
    count, deepest = 0, 0.0
    xi, ri = b.x[i], b.radius[i]
    p0, p1 = b.body_start[g.body_of[i]], b.body_start[g.body_of[i] + 1]   # i's body: particles p0 .. p1 - 1
    i0, i1, j0, j1 = grid.window(xi, g.x0, g.y0, g.h, g.nx, g.ny)
    for a in range(i0, i1):
        first, last = grid.column_slots(g.cell_start, a, j0, j1, g.ny)
        for e in range(first, last):
            j = g.order[e]
            if j < p0 or j >= p1:
                reach = scale * (ri + b.radius[j])
                if in_contact(xi, b.x[j], reach):
                    if ti.static(mode == MEASURE):
                        deepest = ti.max(deepest, reach - (xi - b.x[j]).norm())
                    if ti.static(mode == LIST):
                        if count + 1 < listing.shape[1]:
                            listing[i, count + 1] = j
                    count += 1
    if ti.static(mode == LIST):
        listing[i, 0] = count
    return count, deepest


@ti.func
def listed_contacts(i, b: ti.template(), g: ti.template(), scale, drag_index, push: ti.template()):
    """A Jacobi pass over the substep's contacts, which the grid search listed: of particle i's
    listed partners, those it still touches — K_i of them — or (push) the sum of its corrections
    Σ_c Δx_ic with split inverse masses K w, the K of both ends counted before. A pair is
    skipped where either end has more partners than its list holds, so that i uses j exactly
    when j uses i."""
    count, total = 0, vec2(0.0, 0.0)
    if g.partners[i, 0] < g.partners.shape[1]:
        for c in range(g.partners[i, 0]):
            j = g.partners[i, c + 1]
            reach = scale * (b.radius[i] + b.radius[j])
            if g.partners[j, 0] < g.partners.shape[1] and in_contact(b.x[i], b.x[j], reach):
                count += 1
                if ti.static(push):
                    total += contact_correction(b.x[i], b.x[j], split_inverse_mass(b.inv_mass, i, drag_index,
                                                                                   g.contact_share),
                                                split_inverse_mass(b.inv_mass, j, drag_index, g.contact_share),
                                                reach)
    return count, total


@functools.cache
def kernels(lay):
    """The contact kernels of a solver Layout: a namespace with advance_with_contacts and
    survey_contacts."""
    Bodies = bodies_pack(lay.jacobi, lay.angles, lay.obstacles)

    @ti.kernel
    def advance_with_contacts(b: Bodies, g: Contacts, k: Coefficients, steps_left: int):
        """One substep of bodies that touch: body_substep for every body in parallel; the grid and
        the search, which lists each particle's partners; then ``contact_passes`` Jacobi passes
        over the listed contacts — count each particle's K_i, gather its corrections with split
        masses, move it to their mean and out of the surfaces again."""
        for body in range(b.body_start.shape[0] - 1):
            body_substep(body, b, k, steps_left, lay)
        sort_particles(b, g)
        for i in b.x:
            contacts_of(i, b, g, g.partners, k.contact_scale, LIST)
        for _ in ti.static(range(lay.contact_passes)):
            for i in b.x:
                count, _total = listed_contacts(i, b, g, k.contact_scale, k.drag_index, False)
                g.contact_share[i] = count
            for i in b.x:
                if g.contact_share[i] > 0:
                    _count, total = listed_contacts(i, b, g, k.contact_scale, k.drag_index, True)
                    g.contact_delta[i] = total / g.contact_share[i]
            for i in b.x:
                if g.contact_share[i] > 0:
                    b.x[i] += g.contact_delta[i]
                    if inverse_mass(b.inv_mass, i, k.drag_index) > 0.0:
                        b.x[i] = collide(b.x[i], b.x_prev[i], b.radius[i], b, k, lay)

    @ti.kernel
    def survey_contacts(b: Bodies, g: Contacts, out: ti.types.ndarray(), listing: ti.types.ndarray(),
                        scale: float, mode: ti.template()):
        """The grid of the current positions, then per particle its number of contacts and
        deepest overlap (into out[i, 0 and 1]) and, mode LIST, its partners (into listing)."""
        sort_particles(b, g)
        for i in b.x:
            count, deepest = contacts_of(i, b, g, listing, scale, mode)
            out[i, 0] = count
            out[i, 1] = deepest

    return type("Kernels", (), dict(advance_with_contacts=advance_with_contacts, survey_contacts=survey_contacts))
