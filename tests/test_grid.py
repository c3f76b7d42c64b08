"""sandbox.grid: the counting sort and the 3 × 3 window, against brute force (f64, from conftest)."""
import numpy as np
import taichi as ti

import sandbox
from sandbox import grid

vec2 = sandbox.vec2


@ti.kernel
def neighbour_pairs(x: ti.types.ndarray(), cell_start: ti.types.ndarray(), order: ti.types.ndarray(),
                    x0: float, y0: float, h: float, nx: int, ny: int, out: ti.types.ndarray(),
                    count: ti.types.ndarray()):
    """For each point i, the points j != i with |x_i - x_j| < h found in its window, in visiting
    order (out[i, :count[i]])."""
    for i in x:
        n = 0
        i0, i1, j0, j1 = grid.window(x[i], x0, y0, h, nx, ny)
        for a in range(i0, i1):
            first, last = grid.column_slots(cell_start, a, j0, j1, ny)
            for k in range(first, last):
                j = order[k]
                r = x[i] - x[j]
                if j != i and r.dot(r) < h * h:
                    if n < out.shape[1]:
                        out[i, n] = j
                    n += 1
        count[i] = n


@ti.kernel
def sort_serially(point_cell: ti.types.ndarray(), cell_count: ti.types.ndarray(), cell_start: ti.types.ndarray(),
                  order: ti.types.ndarray()):
    grid.sort_by_cell_serially(point_cell, cell_count, cell_start, order)


def point_cell_of(cells):
    out = ti.ndarray(ti.i32, len(cells))
    out.from_numpy(cells.astype(np.int32))
    return out


def sorted_grid(x, x0, y0, h, nx, ny):
    n = len(x)
    xs = ti.ndarray(vec2, n)
    xs.from_numpy(x)
    point_cell = ti.ndarray(ti.i32, n)
    cell_count = ti.ndarray(ti.i32, nx * ny)
    cell_start = ti.ndarray(ti.i32, nx * ny + 1)
    order = ti.ndarray(ti.i32, n)
    grid.sort_points(xs, point_cell, cell_count, cell_start, order, x0, y0, h, nx, ny)
    return xs, point_cell.to_numpy(), cell_count.to_numpy(), cell_start, order


def test_window_finds_exactly_the_brute_force_pairs_and_the_sort_is_the_stable_one():
    # Points in a box and around it (clamped into the edge cells), clustered so that cells hold
    # many, with exact duplicates and points on cell boundaries.
    rng = np.random.default_rng(3)
    h, nx, ny, x0, y0 = 0.1, 12, 7, -0.6, 0.0
    x = np.concatenate([rng.uniform([-0.9, -0.3], [0.9, 1.0], (600, 2)),
                        rng.normal([0.0, 0.35], 0.05, (150, 2)),
                        np.array([[0.0, 0.3], [0.0, 0.3], [-0.6, 0.0], [-0.5, 0.1], [0.6, 0.7]])])
    xs, point_cell, cell_count, cell_start, order = sorted_grid(x, x0, y0, h, nx, ny)
    order_np, start_np = order.to_numpy(), cell_start.to_numpy()
    # The sort: the stable sort by cell, i.e. each cell's points in index order, on any thread
    # count (one result is possible), and the counts left at zero for the next sort.
    cells = np.clip(np.floor((x - [x0, y0]) / h).astype(int), 0, [nx - 1, ny - 1])
    np.testing.assert_array_equal(point_cell, cells[:, 0] * ny + cells[:, 1])
    np.testing.assert_array_equal(order_np, np.argsort(point_cell, kind="stable"))
    np.testing.assert_array_equal(start_np, np.concatenate([[0], np.cumsum(np.bincount(point_cell,
                                                                                      minlength=nx * ny))]))
    assert not cell_count.any()
    # The window: every pair closer than h, exactly once from each end.
    n = len(x)
    out = ti.ndarray(ti.i32, (n, 256))
    count = ti.ndarray(ti.i32, n)
    neighbour_pairs(xs, cell_start, order, x0, y0, h, nx, ny, out, count)
    serial_cells, serial_order = ti.ndarray(ti.i32, nx * ny), ti.ndarray(ti.i32, n)
    sort_serially(point_cell_of(point_cell), serial_cells, ti.ndarray(ti.i32, nx * ny + 1), serial_order)
    np.testing.assert_array_equal(serial_order.to_numpy(), order_np)  # the one-task sort: the same order
    counts, listed = count.to_numpy(), out.to_numpy()
    assert counts.max() <= 256
    d2 = ((x[:, None, :] - x[None, :, :]) ** 2).sum(axis=2)
    brute = d2 < h * h
    np.fill_diagonal(brute, False)
    found = np.zeros((n, n), dtype=bool)
    for i in range(n):
        row = listed[i, :counts[i]]
        assert len(set(row)) == len(row)  # no point visited twice
        found[i, row] = True
    assert brute.sum() > 2000  # crowded: the test means something
    np.testing.assert_array_equal(found, brute)
