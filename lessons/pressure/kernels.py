"""The pressure model's kernels: one symplectic Euler substep per launch (the balloons' shapes,
their neighbour lists, the contacts between balloons, then each point's forces and its step), the
energies and the self-intersection count.

A kernel takes the shells' arrays as one argument pack (:data:`Shells`), the contact records as
another (:data:`Contacts`) and the frame's coefficients as one table.
"""
import types

import taichi as ti

import sandbox
from sandbox.mechanics import potential_energy

from .contacts import circles_overlap, deepest_contact, edge_end, segments_cross, wall_contacts
from .formulas import (contact_energy, contact_force, drag_force, gas_pressure, pressure_energy, pressure_force,
                       shoelace_term, spring_energy, spring_force)

vec2 = sandbox.vec2

# A kernel launch has a fixed cost (more with every argument), so one substep is one
# launch of up to four passes, each needing the whole previous one done: the balloons' shapes, their
# neighbour lists, the contacts between balloons, the forces and the step. The coefficients travel
# in one table with a row per substep of the frame (written once per frame), not as two dozen
# scalar arguments.
COEFFICIENTS = ("dt", "mass", "gravity", "nRT", "area_floor", "rest_area", "rest", "rest_bend",
                "k_s", "k_d", "k_bend", "k_contact", "contact_damping", "friction", "half_width",
                "plate_low", "plate_high", "plate_speed", "drag_x", "drag_y")
C = types.SimpleNamespace(**{name: k for k, name in enumerate(COEFFICIENTS)})


@ti.func
def shell_shape(x: ti.template(), base: int, n_points: int):
    """A balloon's area A (shoelace), centroid c and reach r = max |x_j - c| (its bounding circle)."""
    a = 0.0
    c = vec2(0.0, 0.0)
    for j in range(n_points):
        a += shoelace_term(x[base + j], x[base + (j + 1) % n_points])
        c += x[base + j]
    c /= n_points
    r = 0.0
    for j in range(n_points):
        r = ti.max(r, (x[base + j] - c).norm())
    return a, c, r


#: The shells: the state (x, v), the state the step writes (x_out, v_out; the two swap roles from
#: substep to substep) and each balloon's area, centroid and bounding-circle radius.
Shells = ti.types.argpack(x=ti.types.ndarray(), v=ti.types.ndarray(), x_out=ti.types.ndarray(),
                          v_out=ti.types.ndarray(), area=ti.types.ndarray(), centre=ti.types.ndarray(),
                          reach=ti.types.ndarray())
#: Per point, the deepest contact with another balloon (edge, where on it, depth, the push), and per
#: balloon its neighbour list (count, then the balloons whose bounding circles overlap its own).
Contacts = ti.types.argpack(contact_edge=ti.types.ndarray(), contact_t=ti.types.ndarray(),
                            contact_depth=ti.types.ndarray(), contact_push=ti.types.ndarray(),
                            neighbours=ti.types.ndarray())


# -- the phases of a substep ----------------------------------------------------------------------
@ti.func
def measure_shells(sh: ti.template()):
    """Each balloon's area, centroid and bounding circle (shell_shape)."""
    for b in sh.area:
        n_points = sh.x.shape[0] // sh.area.shape[0]
        sh.area[b], sh.centre[b], sh.reach[b] = shell_shape(sh.x, b * n_points, n_points)


@ti.func
def find_neighbours(sh: ti.template(), ct: ti.template()):
    """neighbours[b] = (count, the balloons whose bounding circles overlap b's, in order)."""
    for b in sh.area:
        count = 0
        for c in range(sh.area.shape[0]):
            if c != b and circles_overlap(sh.centre, sh.reach, b, c):
                if count < ct.neighbours.shape[1] - 1:
                    ct.neighbours[b, count + 1] = c
                count += 1
        ct.neighbours[b, 0] = count


@ti.func
def find_contacts(sh: ti.template(), ct: ti.template(), coef: ti.template(), s: int):
    """Per point: the deepest other shell it is inside (deepest_contact) and the contact force
    that pushes it out, kept for the edge's two ends to gather."""
    for i in ct.contact_edge:
        n_points = sh.x.shape[0] // sh.area.shape[0]
        depth, edge, t, normal = deepest_contact(sh.x, sh.centre, sh.reach, ct.neighbours, i, n_points)
        push = vec2(0.0, 0.0)
        if edge >= 0:
            v_edge = (1.0 - t) * sh.v[edge] + t * sh.v[edge_end(edge, n_points)]
            push = contact_force(depth, normal, sh.v[i] - v_edge, coef[s, C.k_contact], coef[s, C.contact_damping],
                                 coef[s, C.friction], coef[s, C.mass], coef[s, C.dt])
        ct.contact_edge[i], ct.contact_t[i], ct.contact_depth[i], ct.contact_push[i] = edge, t, depth, push


@ti.func
def shell_force(i, sh: ti.template(), coef: ti.template(), s: int, drag_index: int, bend: ti.template(),
                ground: ti.template(), walls: ti.template(), plates: ti.template()):
    """f_i without the other balloons: gravity, the springs to i's neighbours on the ring (and the
    bend springs), the gas's push, the ground, walls and plates, and the mouse."""
    n_points = sh.x.shape[0] // sh.area.shape[0]
    dt, m, k_s, k_d = coef[s, C.dt], coef[s, C.mass], coef[s, C.k_s], coef[s, C.k_d]
    b, j = i // n_points, i % n_points
    base = b * n_points
    before, after = base + (j + n_points - 1) % n_points, base + (j + 1) % n_points
    xi, vi = sh.x[i], sh.v[i]
    f = vec2(0.0, -m * coef[s, C.gravity])
    f += spring_force(xi, sh.x[before], vi, sh.v[before], coef[s, C.rest], k_s, k_d)
    f += spring_force(xi, sh.x[after], vi, sh.v[after], coef[s, C.rest], k_s, k_d)
    if ti.static(bend):
        before2, after2 = base + (j + n_points - 2) % n_points, base + (j + 2) % n_points
        f += spring_force(xi, sh.x[before2], vi, sh.v[before2], coef[s, C.rest_bend], coef[s, C.k_bend], k_d)
        f += spring_force(xi, sh.x[after2], vi, sh.v[after2], coef[s, C.rest_bend], coef[s, C.k_bend], k_d)
    f += pressure_force(gas_pressure(coef[s, C.nRT], sh.area[b], coef[s, C.area_floor]), sh.x[before], sh.x[after])
    wall_f, _ = wall_contacts(xi, vi, coef[s, C.k_contact], coef[s, C.contact_damping], coef[s, C.friction],
                              m, dt, ground, walls, plates, coef[s, C.half_width], coef[s, C.plate_low],
                              coef[s, C.plate_high], coef[s, C.plate_speed])
    f += wall_f
    if i == drag_index:
        f += drag_force(xi, vi, vec2(coef[s, C.drag_x], coef[s, C.drag_y]), m, dt)
    return f


@ti.func
def balloon_contact_force(i, sh: ti.template(), ct: ti.template()):
    """Point i's own push out of another shell, minus the push back on its two edges from the points
    of other balloons inside this one (they can only be in balloons whose bounding circles overlap
    ours): each edge end takes its share (1 - t, t) of a contact at t along the edge."""
    n_points = sh.x.shape[0] // sh.area.shape[0]
    b, j = i // n_points, i % n_points
    before = b * n_points + (j + n_points - 1) % n_points
    f = ct.contact_push[i]
    for q in range(ti.min(ct.neighbours[b, 0], ct.neighbours.shape[1] - 1)):
        c = ct.neighbours[b, q + 1]
        for k in range(c * n_points, (c + 1) * n_points):
            if ct.contact_edge[k] == i:
                f -= (1.0 - ct.contact_t[k]) * ct.contact_push[k]
            elif ct.contact_edge[k] == before:
                f -= ct.contact_t[k] * ct.contact_push[k]
    return f


@ti.func
def step_point(i, sh: ti.template(), f, coef: ti.template(), s: int):
    """Symplectic Euler: v' = v + dt f/m, x' = x + dt v', into (x_out, v_out)."""
    dt = coef[s, C.dt]
    v_next = sh.v[i] + dt * f / coef[s, C.mass]
    sh.v_out[i] = v_next
    sh.x_out[i] = sh.x[i] + dt * v_next


# -- kernels: one substep per launch ----------------------------------------------------------------
@ti.kernel
def substep_kernel(sh: Shells, ct: Contacts, coef: ti.types.ndarray(), s: int, drag_index: int,
                   bend: ti.template(), ground: ti.template(), walls: ti.template(), plates: ti.template()):
    """One symplectic Euler step of balloons that touch each other, from (x, v) into (x_out, v_out)
    with the coefficients of row s: the shells, their neighbours, the contacts, then each point's
    force and step."""
    measure_shells(sh)
    find_neighbours(sh, ct)
    find_contacts(sh, ct, coef, s)
    for i in sh.x:
        f = shell_force(i, sh, coef, s, drag_index, bend, ground, walls, plates) + balloon_contact_force(i, sh, ct)
        step_point(i, sh, f, coef, s)


@ti.kernel
def substep_apart(sh: Shells, coef: ti.types.ndarray(), s: int, drag_index: int, bend: ti.template(),
                  ground: ti.template(), walls: ti.template(), plates: ti.template()):
    """The same step for balloons that do not touch each other (one balloon, or contacts off)."""
    measure_shells(sh)
    for i in sh.x:
        step_point(i, sh, shell_force(i, sh, coef, s, drag_index, bend, ground, walls, plates), coef, s)


@ti.kernel
def point_energies(sh: Shells, coef: ti.types.ndarray(), out: ti.types.ndarray(), bend: ti.template(),
                   ground: ti.template(), walls: ti.template(), plates: ti.template()):
    """Per point, with the coefficients of row 0: potential, elastic (its edge to i+1, its bend
    spring to i+2, the ground, walls and plates) and, on point 0 of each balloon, the balloon's gas
    energy. (Kinetic energy needs the synchronized velocity: see Pressure.synchronized_velocity.)"""
    for i in sh.x:
        n_points = sh.x.shape[0] // sh.area.shape[0]
        b, j = i // n_points, i % n_points
        base = b * n_points
        xi = sh.x[i]
        k_c = coef[0, C.k_contact]
        elastic = spring_energy(xi, sh.x[base + (j + 1) % n_points], coef[0, C.rest], coef[0, C.k_s])
        if ti.static(bend):
            elastic += spring_energy(xi, sh.x[base + (j + 2) % n_points], coef[0, C.rest_bend], coef[0, C.k_bend])
        _, wall_e = wall_contacts(xi, sh.v[i], k_c, 0.0, 0.0, 1.0, 1.0, ground, walls, plates,
                                  coef[0, C.half_width], coef[0, C.plate_low], coef[0, C.plate_high], 0.0)
        out[i, 0] = potential_energy(coef[0, C.mass], xi, coef[0, C.gravity])
        out[i, 1] = elastic + wall_e
        out[i, 2] = 0.0
        if j == 0:
            out[i, 2] = pressure_energy(coef[0, C.nRT], sh.area[b], coef[0, C.rest_area], coef[0, C.area_floor])


@ti.kernel
def add_contact_energies(ct: Contacts, coef: ti.types.ndarray(), out: ti.types.ndarray()):
    """Adds each point's contact with another balloon, ½ k_c depth², to its elastic energy."""
    for i in ct.contact_depth:
        out[i, 1] += contact_energy(ct.contact_depth[i], coef[0, C.k_contact])


@ti.kernel
def count_self_intersections(x: ti.types.ndarray(), out: ti.types.ndarray(), n_points: int):
    """Per edge (i, i+1): how many later, non-adjacent edges of the same shell it crosses."""
    for i in out:
        b, j = i // n_points, i % n_points
        base = b * n_points
        a, a2 = x[i], x[base + (j + 1) % n_points]
        count = 0
        for k in range(j + 2, n_points):
            if not (j == 0 and k == n_points - 1):
                if segments_cross(a, a2, x[base + k], x[base + (k + 1) % n_points]):
                    count += 1
        out[i] = count


