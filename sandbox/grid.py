"""A uniform grid of square cells for neighbour searches, rebuilt by a counting sort.

Points are sorted into cells of side h over a box (origin x0, y0; nx × ny cells). Every pair of
points closer than h lies in the same or in adjacent cells, so a point's neighbours within h are
in the 3 × 3 cells around its own. Coordinates outside the box are clamped into the edge cells
(clamping is monotone: two points closer than h still land in the same or adjacent cells), so the
grid is correct for any positions; points far outside only make the edge cells crowded.

Cells are numbered column by column, c = i ny + j: the three cells of one column of a 3 × 3
window are one contiguous run of the sorted order, so a window is three loops over slots.

The sort is deterministic: atomics count the points per cell (a count is the same in any order),
a serial prefix sum gives each cell its slice, an atomic scatter fills the slices, and each slice
is then sorted by point index (``sort_by_cell``); ``sort_by_cell_serially`` gives the same order
in one serial task, for grids too small to share out over threads. Every cell lists its points in index order, whatever the thread
count, so the sums a lesson gathers over neighbours come out bit-identical on any number of
threads.

The lesson computes each point's cell (``cell_at``, or a cell of its own choosing, such as an
extra last cell for points that are not in play) into ``point_cell``; ``sort_by_cell`` then fills

    order[cell_start[c] : cell_start[c + 1]]    the points of cell c, in index order

(cell_count is scratch of nx ny + extra cells, zero before and after). The lesson visits a point's
neighbours with ``window`` and ``column_slots``:

    i0, i1, j0, j1 = grid.window(p, x0, y0, h, nx, ny)
    for a in range(i0, i1):
        for k in range(*grid.column_slots(cell_start, a, j0, j1, ny)):
            j = order[k]  ...
"""
import taichi as ti


@ti.func
def cell_coords(p, x0: float, y0: float, h: float, nx: int, ny: int):
    """The cell (i, j) = (⌊(p_x - x0)/h⌋, ⌊(p_y - y0)/h⌋) of point p, clamped into the grid."""
    i = ti.math.clamp(ti.cast(ti.floor((p[0] - x0) / h), ti.i32), 0, nx - 1)
    j = ti.math.clamp(ti.cast(ti.floor((p[1] - y0) / h), ti.i32), 0, ny - 1)
    return i, j


@ti.func
def cell_at(p, x0: float, y0: float, h: float, nx: int, ny: int):
    """The number c = i ny + j of the cell that holds point p (cell_coords)."""
    i, j = cell_coords(p, x0, y0, h, nx, ny)
    return i * ny + j


@ti.func
def window(p, x0: float, y0: float, h: float, nx: int, ny: int):
    """The 3 × 3 cells around p's cell, clipped to the grid, as column range [i0, i1) and row
    range [j0, j1): they hold every point within h of p."""
    i, j = cell_coords(p, x0, y0, h, nx, ny)
    return ti.max(i - 1, 0), ti.min(i + 2, nx), ti.max(j - 1, 0), ti.min(j + 2, ny)


@ti.func
def column_slots(cell_start: ti.template(), a, j0, j1, ny: int):
    """The slots [first, last) of ``order`` that hold the points of cells j0 .. j1 - 1 of column a
    (contiguous: cells are numbered column by column)."""
    return cell_start[a * ny + j0], cell_start[a * ny + j1]


@ti.func
def sort_by_cell(point_cell: ti.template(), cell_count: ti.template(), cell_start: ti.template(),
                 order: ti.template()):
    """Counting sort of the points i by point_cell[i] into order, each cell's slice
    order[cell_start[c] : cell_start[c + 1]] in index order. cell_count (one entry a cell) must
    be zero on entry and is zero again on return; cell_start has one entry more. Four top-level
    loops: call it at the top level of a kernel."""
    for i in point_cell:
        ti.atomic_add(cell_count[point_cell[i]], 1)
    cell_start[0] = 0
    ti.loop_config(serialize=True)
    for c in range(cell_count.shape[0]):
        cell_start[c + 1] = cell_start[c] + cell_count[c]
        cell_count[c] = 0  # becomes the fill cursor of the scatter
    for i in point_cell:
        c = point_cell[i]
        order[cell_start[c] + ti.atomic_add(cell_count[c], 1)] = i
    for c in cell_count:
        # Insertion sort of the slice by index: the scatter's order depends on thread timing.
        first, last = cell_start[c], cell_start[c + 1]
        for k in range(first + 1, last):
            item = order[k]
            m = k - 1
            while m >= first and order[m] > item:
                order[m + 1] = order[m]
                m -= 1
            order[m + 1] = item
        cell_count[c] = 0


@ti.func
def sort_by_cell_serially(point_cell: ti.template(), cell_count: ti.template(), cell_start: ti.template(),
                          order: ti.template()):
    """sort_by_cell in one serial pass (the same result: a stable counting sort is in index order
    within each cell): one task instead of four, for grids whose sort is too small to share out
    over threads. Call it at the top level of a kernel."""
    ti.loop_config(serialize=True)
    for _ in range(1):
        for i in range(point_cell.shape[0]):
            cell_count[point_cell[i]] += 1
        cell_start[0] = 0
        for c in range(cell_count.shape[0]):
            cell_start[c + 1] = cell_start[c] + cell_count[c]
            cell_count[c] = 0
        for i in range(point_cell.shape[0]):
            c = point_cell[i]
            order[cell_start[c] + cell_count[c]] = i
            cell_count[c] += 1
        for c in range(cell_count.shape[0]):
            cell_count[c] = 0


@ti.kernel
def sort_points(x: ti.types.ndarray(), point_cell: ti.types.ndarray(), cell_count: ti.types.ndarray(),
                cell_start: ti.types.ndarray(), order: ti.types.ndarray(), x0: float, y0: float, h: float,
                nx: int, ny: int):
    """The grid of the points x (N, 2) over nx × ny cells: point_cell[i] = cell_at(x[i]), then
    sort_by_cell. For lessons that sort in a launch of its own."""
    for i in x:
        point_cell[i] = cell_at(x[i], x0, y0, h, nx, ny)
    sort_by_cell(point_cell, cell_count, cell_start, order)
