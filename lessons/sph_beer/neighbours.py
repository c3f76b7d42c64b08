"""Neighbour search on a uniform grid of cells of the support radius h, rebuilt every substep by a
counting sort (Ihmsen et al. 2011): every neighbour of a particle lies in its own cell or one of the
eight around it.

The sort is deterministic: integer atomics count the particles per cell (a count is the same
whatever the order), a serial prefix sum gives each cell its slice, and each slice is sorted from
the bottom up (by height, then by particle index) after the scatter, so the kernels always add
neighbours up in the same order — bit-identical results on any number of threads. Cells are
numbered column by column, so a whole column of cells is one slice sorted by height.
"""
import taichi as ti


@ti.func
def cell_of(x, x0: float, y0: float, h: float, nx: int, ny: int):
    """Cell (i, j) = floor((x - origin)/h), clamped to the grid: clamping is monotone, so two
    particles closer than h still land in the same or adjacent cells."""
    i = ti.math.clamp(ti.cast(ti.floor((x[0] - x0) / h), ti.i32), 0, nx - 1)
    j = ti.math.clamp(ti.cast(ti.floor((x[1] - y0) / h), ti.i32), 0, ny - 1)
    return i, j


@ti.func
def cell_window(x, x0: float, y0: float, h: float, nx: int, ny: int):
    """The 3 x 3 block of cells around x, clipped to the grid: [a0, a1) x [b0, b1)."""
    ci, cj = cell_of(x, x0, y0, h, nx, ny)
    return ti.max(ci - 1, 0), ti.min(ci + 2, nx), ti.max(cj - 1, 0), ti.min(cj + 2, ny)



@ti.func
def cell_index(x, birth: ti.template(), pouring: ti.template(), t: float, i, x0: float, y0: float,
               h: float, nx: int, ny: int):
    """c = i_cell ny + j_cell for a particle in the beer; nx ny (the parking cell) before it is poured."""
    c = nx * ny
    if not ti.static(pouring) or birth[i] <= t:
        ci, cj = cell_of(x, x0, y0, h, nx, ny)
        c = ci * ny + cj
    return c


@ti.func
def sorts_after(x: ti.template(), i, j):
    """Particle i comes after j in a cell: higher up, or as high and of a higher index."""
    return x[i][1] > x[j][1] or (x[i][1] == x[j][1] and i > j)


@ti.func
def sort_into_cells(x: ti.template(), birth: ti.template(), pouring: ti.template(), t: float,
                    cell_count: ti.template(), cell_start: ti.template(), order: ti.template(),
                    slot_column: ti.template(), x0: float, y0: float, h: float, nx: int, ny: int):
    """Counting sort of the particles into cells: cell c holds order[cell_start[c] :
    cell_start[c + 1]], from the bottom up (by height, then index; so a whole column of cells is
    sorted by height), and slot_column[s] is the column of cells that slot s lies in. Particles
    not yet poured go to an extra last cell (column nx) that no neighbour window visits, so
    ``order`` is a permutation of all particles: the kernels loop over it, and particles of one
    cell, sharing their neighbours, run together. Four loops, to be called at the top level of a
    kernel (build_grid, or a solver's substep)."""
    for i in x:  # cell_count is zero here: a new array, or the last sort's last loop cleared it
        ti.atomic_add(cell_count[cell_index(x[i], birth, pouring, t, i, x0, y0, h, nx, ny)], 1)
    ti.loop_config(serialize=True)
    for c in range(nx * ny + 1):
        cell_start[c + 1] = cell_start[c] + cell_count[c]
        cell_count[c] = 0  # becomes the fill cursor of the scatter
    for i in x:
        c = cell_index(x[i], birth, pouring, t, i, x0, y0, h, nx, ny)
        order[cell_start[c] + ti.atomic_add(cell_count[c], 1)] = i
    for c in cell_count:
        # Insertion sort of the cell's slice: the scatter's order depends on thread timing.
        first, last = cell_start[c], cell_start[c + 1]
        for k in range(first + 1, last):
            item = order[k]
            m = k - 1
            while m >= first and sorts_after(x, order[m], item):
                order[m + 1] = order[m]
                m -= 1
            order[m + 1] = item
        for k in range(first, last):
            slot_column[k] = c // ny
        cell_count[c] = 0


@ti.func
def column_head(s, slot_column: ti.template(), colours: ti.template(), colour, nx: int):
    """The column of cells a if slot s is its first slot and a ≡ colour (mod colours), else -1.

    The solvers that walk whole columns (two columns of one colour never touch the same
    particle) loop over the slots and walk each column from its first slot. Taichi's CPU backend
    gives each thread one equal run of a loop's iterations (and a loop of fewer than 1,024 to one
    thread): a loop over the slots hands the columns out by the particles in them, where a loop
    over the columns would give one thread all the beer of a dam break, in the left of the box."""
    a = slot_column[s]
    head = -1
    if a < nx and a % colours == colour and (s == 0 or slot_column[s - 1] != a):
        head = a
    return head


@ti.func
def later_windows(x_s, cell_start: ti.template(), s, x0: float, y0: float, h: float, nx: int, ny: int):
    """The slots that can hold a neighbour of slot s coming after it in the sort: the rest of its
    column's window (slots s+1 ... the end of the cell above its own) and the window's three
    cells of the next column; [first, last) each. Every pair within h lies in exactly one of its
    two slots' later windows, so looping over them meets each pair once."""
    ci, cj = cell_of(x_s, x0, y0, h, nx, ny)
    b0, b1 = ti.max(cj - 1, 0), ti.min(cj + 2, ny)
    first, last = cell_start[ci * ny + b1], cell_start[ci * ny + b1]  # nothing in the next column
    if ci + 1 < nx:
        first, last = cell_start[(ci + 1) * ny + b0], cell_start[(ci + 1) * ny + b1]
    return s + 1, cell_start[ci * ny + b1], first, last


@ti.kernel
def build_grid(x: ti.types.ndarray(), birth: ti.types.ndarray(), pouring: ti.template(), t: float,
               cell_count: ti.types.ndarray(), cell_start: ti.types.ndarray(),
               order: ti.types.ndarray(), slot_column: ti.types.ndarray(), x0: float, y0: float, h: float,
               nx: int, ny: int):
    """The grid of cells for x (sort_into_cells)."""
    sort_into_cells(x, birth, pouring, t, cell_count, cell_start, order, slot_column, x0, y0, h, nx, ny)


@ti.kernel
def list_neighbours(x: ti.types.ndarray(), birth: ti.types.ndarray(), pouring: ti.template(), t: float,
                    cell_start: ti.types.ndarray(), order: ti.types.ndarray(),
                    x0: float, y0: float, h: float, nx: int, ny: int,
                    out: ti.types.ndarray(), count: ti.types.ndarray()) -> int:
    """For each active particle i, the particles j != i with |x_i - x_j| < h, in gather order
    (out[i, :count[i]], at most out.shape[1]; count may exceed it): what the position-based
    solvers loop over, listed once a substep as Macklin & Müller do. The 3 cells of a column
    in the window are contiguous in the sort, so a column of the window is one loop. Returns the
    most neighbours a particle has (a kernel's return is cheaper than reading count back)."""
    most = 0
    for s in order:  # cell by cell: neighbours shared by consecutive particles stay in cache
        i = order[s]
        n = 0
        if not ti.static(pouring) or birth[i] <= t:
            xi = x[i]
            ci, cj = cell_of(xi, x0, y0, h, nx, ny)
            b0, b1 = ti.max(cj - 1, 0), ti.min(cj + 2, ny)
            for a in range(ti.max(ci - 1, 0), ti.min(ci + 2, nx)):
                for k in range(cell_start[a * ny + b0], cell_start[a * ny + b1]):
                    j = order[k]
                    r = xi - x[j]
                    if r.dot(r) < h * h:
                        if j != i:
                            if n < out.shape[1]:
                                out[i, n] = j
                            n += 1
        count[i] = n
        ti.atomic_max(most, n)
    return most
