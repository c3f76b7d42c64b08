"""Contacts between bodies: the points of different bodies push each other apart.

The points are sorted into sandbox.grid's uniform grid over the box, of cell h = 2r, the contact
distance: every point that touches point i lies in the 3 × 3 cells around its own. Each point
gathers its responses from them (Jacobi: read the predicted state, write the state), in the
grid's fixed order, so the sums come out the same on any number of threads.
"""
import taichi as ti

import sandbox
from sandbox import grid
from sandbox.types import argpack

from .formulas import collide_boundaries, contact_response
from .matching import Coefficients

vec2 = sandbox.vec2

#: The grid of the contacts: each point's body, the sorted points, and the grid's geometry.
Contacts = argpack(body=ti.types.ndarray(), m=ti.types.ndarray(), point_cell=ti.types.ndarray(),
                   cell_count=ti.types.ndarray(), cell_start=ti.types.ndarray(), order=ti.types.ndarray(),
                   x0=float, y0=float, h=float, nx=ti.i32, ny=ti.i32)


@ti.kernel
def sort_points(x: ti.types.ndarray(), g: Contacts):
    """The grid of the points x: each point's cell, then sandbox.grid's counting sort in one serial
    pass (a pile's few thousand points sort faster on one thread than shared out)."""
    for i in x:
        g.point_cell[i] = grid.cell_at(x[i], g.x0, g.y0, g.h, g.nx, g.ny)
    grid.sort_by_cell_serially(g.point_cell, g.cell_count, g.cell_start, g.order)


@ti.kernel
def collide_bodies(x_pred: ti.types.ndarray(), v_pred: ti.types.ndarray(), x: ti.types.ndarray(),
                   v: ti.types.ndarray(), g: Contacts, k: Coefficients, plate_y: float, plate_vy: float,
                   ground: ti.template(), walls: ti.template()):
    """Per point, gathered from the 3 × 3 cells around it: the contact responses with the points of
    other bodies, added to the predicted state (Jacobi: read x_pred, write x); then the boundaries.
    The pushes are summed, so stacks hold, but capped at the point's radius per substep, so a
    point wedged among many (bodies started inside each other) is not thrown out by all at once."""
    for i in x_pred:
        xi, vi = x_pred[i], v_pred[i]
        dx, dv = vec2(0.0), vec2(0.0)
        i0, i1, j0, j1 = grid.window(xi, g.x0, g.y0, g.h, g.nx, g.ny)
        for a in range(i0, i1):
            first, last = grid.column_slots(g.cell_start, a, j0, j1, g.ny)
            for e in range(first, last):
                j = g.order[e]
                if g.body[j] != g.body[i]:
                    ddx, ddv = contact_response(xi, vi, x_pred[j], v_pred[j], g.m[i], g.m[j],
                                                1.0 if i > j else -1.0, k.radius, k.friction, k.relaxation, k.dt)
                    dx += ddx
                    dv += ddv
        push = dx.norm()
        if push > k.radius:
            dx *= k.radius / push
            dv *= k.radius / push
        x[i], v[i] = collide_boundaries(xi + dx, vi + dv, k.radius, k.half_width, plate_y, plate_vy, k.friction,
                                        ground, walls)


@ti.kernel
def deepest_overlap(x: ti.types.ndarray(), depth: ti.types.ndarray(), g: Contacts, radius: float):
    """depth[i] ← max(depth[i], 2r - |x_i - x_j|) over the points j of other bodies near point i."""
    for i in x:
        deepest = depth[i]
        i0, i1, j0, j1 = grid.window(x[i], g.x0, g.y0, g.h, g.nx, g.ny)
        for a in range(i0, i1):
            first, last = grid.column_slots(g.cell_start, a, j0, j1, g.ny)
            for e in range(first, last):
                j = g.order[e]
                if g.body[j] != g.body[i]:
                    deepest = ti.max(deepest, 2.0 * radius - (x[i] - x[j]).norm())
        depth[i] = deepest
