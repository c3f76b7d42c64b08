"""A Jacobi-preconditioned conjugate-gradient solver for A x = b, A symmetric positive definite and
sparse in d×d blocks (one block per pair of coupled points; d = 2 in the plane, 3 in space): the
implicit step of the mass-spring and FEM lessons.

The lesson describes A as a ``BlockSparseMatrix``: which points couple to which (fixed when the
scene is built) and, each step, the d×d blocks its own kernel writes (a spring's C_s, a triangle's
K_ab summed over the triangles two vertices share). The solver owns everything else:

    A = BlockSparseMatrix.from_neighbours(start, neighbours, array)   # row i: i, then its neighbours
    cg = ConjugateGradient(n, array)                                  # allocates its work vectors once
    (dim=3 for both in a 3D lesson: blocks of mat3, unknowns of vec3)
    ... the lesson's kernel writes A.blocks ...
    iterations, residual = cg.solve(A, b, x, tolerance=1e-6, max_iterations=200)

``x`` holds the initial guess on entry (warm start: pass last step's solution) and the solution on
return. The iteration stops when the relative residual |b - A x| / |b| (2-norms, of the recurrence
residual) falls to ``tolerance`` or after ``max_iterations``; ``solve`` returns the iterations done
and that relative residual. A guess that already meets the tolerance costs zero iterations.

Algorithm: the textbook preconditioned CG (Saad, "Iterative methods for sparse linear systems",
Algorithm 9.1) with the Jacobi preconditioner M = diag(A):

    r = b - A x,  z = M⁻¹ r,  p = z
    repeat:  q = A p,  α = (r, z) / (p, q),  x += α p,  r -= α q,
             z = M⁻¹ r,  β = (r, z)_new / (r, z)_old,  p = z + β p

Why one launch: on the CPU backend starting a parallel loop (waking the threads) and passing each
ndarray argument cost a fixed time, comparable to an iteration's whole arithmetic on a lab-sized
cloth (4,096 points, ~50,000 blocks) on one core. So on the CPU the whole solve, every iteration
with its products and dot products, runs as ONE serial launch: faster than parallel launches per
iteration (`sandbox bench springs` and `sandbox bench fem` time it), and deterministic by
construction (every sum in one order, whatever the thread count). Dot products accumulate in f64 whatever the runtime's precision.

On a GPU that launch would run on a single thread, so there (``serial=False``) an iteration is two
parallel launches instead, in the Chronopoulos–Gear arrangement of the same method (Chronopoulos &
Gear 1989; Ghysels & Vanroose 2014), which brings both inner products of an iteration together.
With u = M⁻¹ r, w = A u, γ = (r, u), δ = (w, u):

    β = γ / γ_old,   α = γ / (δ - β γ / α_old)      (β = 0, α = γ / δ at the first iteration)
    p = u + β p,  s = w + β s,  x += α p,  r -= α s,  u = M⁻¹ r

Its dot products are sums over fixed blocks of the index range, each block summed in order by one
thread and the block sums added in a fixed order, so they too do not depend on the thread count.
"""
import numpy as np
import taichi as ti

from . import runtime
from .runtime import np_float
from .types import get


def _default_array(name, shape, dtype):
    return ti.ndarray(dtype=ti.i32 if dtype == "int" else get(dtype), shape=shape)


class BlockSparseMatrix:
    """A sparse dn × dn matrix stored as d×d blocks, row by row (block compressed sparse rows).
    dim: the block size d, 2 or 3.

    row_start: (n + 1,) ints; row i's blocks are row_start[i] .. row_start[i + 1] - 1.
    columns: the point each block couples row i to; the FIRST block of every row is its diagonal
      block (columns[row_start[i]] == i), so kernels find it without a search.
    blocks: an ndarray of mat2 (mat3 for dim=3), one per entry of ``columns``, written by the lesson's kernels.
    array: the allocator, ``array(name, shape, dtype)`` (a scene's ``Scene.array``); None: plain ndarrays.
    """

    def __init__(self, row_start, columns, array=None, dim=2):
        array = array or _default_array
        if dim not in (2, 3):
            raise ValueError(f"dim={dim!r}: blocks are 2×2 or 3×3")
        row_start, columns = np.asarray(row_start, dtype=np.int32), np.asarray(columns, dtype=np.int32)
        n = len(row_start) - 1
        if n < 1 or row_start[0] != 0 or row_start[-1] != len(columns) or np.any(np.diff(row_start) < 1):
            raise ValueError("row_start must rise from 0 to len(columns), every row holding at least its diagonal")
        if not np.array_equal(columns[row_start[:-1]], np.arange(n)):
            raise ValueError("the first block of every row must be its diagonal block")
        self.n, self.nonzeros, self.dim = n, len(columns), dim
        self.row_start = array("matrix.row_start", n + 1, "int")
        self.columns = array("matrix.columns", self.nonzeros, "int")
        self.blocks = array("matrix.blocks", self.nonzeros, f"mat{dim}")
        self.row_start.from_numpy(row_start)
        self.columns.from_numpy(columns)

    @classmethod
    def from_neighbours(cls, start, neighbours, array=None, dim=2):
        """The pattern of a graph given as neighbour lists (start (n + 1,), neighbours): row i holds
        i, then neighbours[start[i]:start[i + 1]] in their order, so neighbour entry e of point i is
        block e + i + 1 (``neighbour_block``) and i's diagonal block is start[i] + i (``diagonal_block``)."""
        start, neighbours = np.asarray(start), np.asarray(neighbours)
        n = len(start) - 1
        return cls(start + np.arange(n + 1), np.insert(neighbours, start[:-1], np.arange(n)), array, dim)

    def to_numpy(self):
        """The dense dn × dn matrix (for tests and small cross-checks)."""
        start, columns, blocks = self.row_start.to_numpy(), self.columns.to_numpy(), self.blocks.to_numpy()
        d = self.dim
        dense = np.zeros((d * self.n, d * self.n))
        for i in range(self.n):
            for k in range(start[i], start[i + 1]):
                dense[d * i:d * i + d, d * columns[k]:d * columns[k] + d] += blocks[k]
        return dense


@ti.func
def neighbour_block(e, i):
    """The block of neighbour entry e of point i in a ``BlockSparseMatrix.from_neighbours`` pattern."""
    return e + i + 1


@ti.func
def diagonal_block(start: ti.template(), i):
    """The diagonal block of point i in a ``from_neighbours`` pattern (start: its neighbour lists')."""
    return start[i] + i


@ti.func
def row_product(row_start: ti.template(), columns: ti.template(), blocks: ti.template(), p: ti.template(), i):
    """(A p)_i = Σ_k B_k p_columns[k] over the blocks k of row i."""
    y = p[i] * 0.0
    for k in range(row_start[i], row_start[i + 1]):
        y += blocks[k] @ p[columns[k]]
    return y


@ti.func
def jacobi(row_start: ti.template(), blocks: ti.template(), r, i):
    """z_i = M⁻¹ r_i, M = diag(A): r_i divided by the diagonal of row i's diagonal block."""
    d = blocks[row_start[i]]
    z = r * 0.0
    for k in ti.static(range(r.n)):
        z[k] = r[k] / d[k, k]
    return z


# -- on the CPU: the whole solve in one serial launch -----------------------------------------------
@ti.kernel
def _solve_serial(row_start: ti.types.ndarray(), columns: ti.types.ndarray(), blocks: ti.types.ndarray(),
                  b: ti.types.ndarray(), x: ti.types.ndarray(), r: ti.types.ndarray(), z: ti.types.ndarray(),
                  p: ti.types.ndarray(), q: ti.types.ndarray(), result: ti.types.ndarray(),
                  tolerance: float, max_iterations: int):
    """Jacobi-PCG from the guess in x (Saad, Algorithm 9.1); result = (iterations, |r| / |b|)."""
    ti.loop_config(serialize=True)
    for _ in range(1):  # one serial task: every loop below runs in order on one thread
        n = b.shape[0]
        bb, rr, rz = ti.f64(0.0), ti.f64(0.0), ti.f64(0.0)
        for i in range(n):
            ri = b[i] - row_product(row_start, columns, blocks, x, i)
            zi = jacobi(row_start, blocks, ri, i)
            r[i], z[i], p[i] = ri, zi, zi
            bb += ti.f64(b[i].dot(b[i]))
            rr += ti.f64(ri.dot(ri))
            rz += ti.f64(ri.dot(zi))
        scale = ti.sqrt(bb) if bb > 0 else ti.f64(1.0)
        residual = ti.sqrt(rr) / scale
        iterations = 0
        while residual > tolerance and iterations < max_iterations and rz > 0:
            pq = ti.f64(0.0)
            for i in range(n):
                q[i] = row_product(row_start, columns, blocks, p, i)
                pq += ti.f64(p[i].dot(q[i]))
            alpha = ti.cast(rz / pq, float)
            rr, rz_new = ti.f64(0.0), ti.f64(0.0)
            for i in range(n):
                x[i] += alpha * p[i]
                r[i] -= alpha * q[i]
                z[i] = jacobi(row_start, blocks, r[i], i)
                rr += ti.f64(r[i].dot(r[i]))
                rz_new += ti.f64(r[i].dot(z[i]))
            beta = ti.cast(rz_new / rz, float)
            for i in range(n):
                p[i] = z[i] + beta * p[i]
            rz, residual = rz_new, ti.sqrt(rr) / scale
            iterations += 1
        result[0], result[1] = ti.cast(iterations, float), ti.cast(residual, float)


# -- on a GPU: two parallel launches an iteration ---------------------------------------------------
BLOCKS = 64  # dot products are summed in this many fixed, ordered blocks
RU, RR, BB, DELTA = 0, 2, 3, 4  # columns of the block sums: (r, u) in two slots, (r, r), (b, b), δ


@ti.func
def _block_range(block, n, blocks):
    """Indices [lo, hi) of block ``block`` of ``blocks`` nearly equal blocks of range(n)."""
    return block * n // blocks, (block + 1) * n // blocks


@ti.func
def _total(sums: ti.template(), column, blocks):
    """Σ over the blocks of sums[block, column], in block order."""
    acc = 0.0
    for block in range(blocks):
        acc += sums[block, column]
    return acc


@ti.kernel
def _product(row_start: ti.types.ndarray(), columns: ti.types.ndarray(), blocks: ti.types.ndarray(),
             p: ti.types.ndarray(), out: ti.types.ndarray()):
    """out = A p."""
    for i in p:
        out[i] = row_product(row_start, columns, blocks, p, i)


@ti.kernel
def _start(row_start: ti.types.ndarray(), blocks: ti.types.ndarray(), b: ti.types.ndarray(),
           ax: ti.types.ndarray(), r: ti.types.ndarray(), u: ti.types.ndarray(), sums: ti.types.ndarray()):
    """r = b - A x,  u = M⁻¹ r;  block sums of (r, u) (slot 0), (r, r) and (b, b)."""
    n, count = b.shape[0], sums.shape[0]
    for block in range(count):
        lo, hi = _block_range(block, n, count)
        ru, rr, bb = 0.0, 0.0, 0.0
        for i in range(lo, hi):
            ri = b[i] - ax[i]
            ui = jacobi(row_start, blocks, ri, i)
            r[i], u[i] = ri, ui
            ru += ri.dot(ui)
            rr += ri.dot(ri)
            bb += b[i].dot(b[i])
        sums[block, RU], sums[block, RR], sums[block, BB] = ru, rr, bb


@ti.kernel
def _iterate(row_start: ti.types.ndarray(), blocks: ti.types.ndarray(), x: ti.types.ndarray(),
             r: ti.types.ndarray(), p: ti.types.ndarray(), s: ti.types.ndarray(), u: ti.types.ndarray(),
             w: ti.types.ndarray(), sums: ti.types.ndarray(), scalars: ti.types.ndarray(), iteration: int):
    """Iteration ``iteration`` (0, 1, ...) after w = A u. Its (r, u) block sums are in slot
    iteration % 2; it writes the next ones to the other slot, and (γ, α) to that row of
    ``scalars`` for the next iteration's β. Every block works out α and β itself from the block
    sums, so no host round trip sits between the two loops."""
    n, count = x.shape[0], sums.shape[0]
    slot, first = iteration % 2, iteration == 0
    for block in range(count):  # block sums of δ = (w, u)
        lo, hi = _block_range(block, n, count)
        acc = 0.0
        for i in range(lo, hi):
            acc += w[i].dot(u[i])
        sums[block, DELTA] = acc
    for block in range(count):  # α, β (the same in every block), then the vectors
        gamma, delta = _total(sums, RU + slot, count), _total(sums, DELTA, count)
        alpha, beta = gamma / delta, 0.0
        if not first:
            beta = gamma / scalars[slot, 0]
            alpha = gamma / (delta - beta * gamma / scalars[slot, 1])
        lo, hi = _block_range(block, n, count)
        ru, rr = 0.0, 0.0
        for i in range(lo, hi):
            pi, si = u[i], w[i]
            if not first:  # (the first iteration never reads p and s: they may hold anything)
                pi += beta * p[i]
                si += beta * s[i]
            ri = r[i] - alpha * si
            ui = jacobi(row_start, blocks, ri, i)
            p[i], s[i], r[i], u[i] = pi, si, ri, ui
            x[i] += alpha * pi
            ru += ri.dot(ui)
            rr += ri.dot(ri)
        sums[block, RU + 1 - slot], sums[block, RR] = ru, rr
        if block == 0:
            scalars[1 - slot, 0], scalars[1 - slot, 1] = gamma, alpha


class ConjugateGradient:
    """Jacobi-preconditioned CG on n unknowns of vec2 (vec3 for dim=3), with its work vectors
    allocated once.

    n: the number of points (dim·n scalar unknowns).
    array: the allocator of the work vectors, ``array(name, shape, dtype)`` (pass a scene's
      ``Scene.array`` so that ``sandbox info`` lists them); None allocates plain ti.ndarrays.
    serial: one serial launch per solve (the CPU's way) or parallel launches per iteration (a
      GPU's); None picks by the runtime's arch.
    """

    def __init__(self, n, array=None, serial=None, dim=2):
        array = array or _default_array
        if dim not in (2, 3):
            raise ValueError(f"dim={dim!r}: unknowns are vec2 or vec3")
        self.n, self.dim = int(n), dim
        self.serial = runtime.settings()["actual_arch"] == "cpu" if serial is None else bool(serial)
        self.r, self.z, self.p, self.q = (array(f"cg.{name}", self.n, f"vec{dim}") for name in "rzpq")
        if self.serial:
            self._result = np.zeros(2, dtype=np_float())
        else:
            self.s = array("cg.s", self.n, f"vec{dim}")
            self.blocks = max(1, min(BLOCKS, self.n))
            self._sums = np.zeros((self.blocks, 5), dtype=np_float())
            self._scalars = np.zeros((2, 2), dtype=np_float())  # (γ, α) of the last iteration, two slots

    def solve(self, matrix, b, x, tolerance=1e-6, max_iterations=200):
        """Solve A x = b from the guess in ``x``; returns (iterations, relative residual).

        matrix: a BlockSparseMatrix of this solver's dim with positive diagonal entries. b, x:
        ndarrays of n vec2 (vec3); x is overwritten with the solution.
        """
        if self.serial:
            _solve_serial(matrix.row_start, matrix.columns, matrix.blocks, b, x, self.r, self.z, self.p, self.q,
                          self._result, tolerance, int(max_iterations))
            return int(round(self._result[0])), float(self._result[1])
        return self._solve_parallel(matrix, b, x, tolerance, max_iterations)

    def _solve_parallel(self, matrix, b, x, tolerance, max_iterations):
        u, w, sums = self.z, self.q, self._sums
        _product(matrix.row_start, matrix.columns, matrix.blocks, x, w)
        _start(matrix.row_start, matrix.blocks, b, w, self.r, u, sums)
        totals = sums.astype(np.float64).sum(axis=0)
        scale = np.sqrt(totals[BB]) if totals[BB] > 0 else 1.0
        residual, gamma = np.sqrt(totals[RR]) / scale, totals[RU]
        iterations = 0
        while residual > tolerance and iterations < max_iterations and gamma > 0:
            _product(matrix.row_start, matrix.columns, matrix.blocks, u, w)
            _iterate(matrix.row_start, matrix.blocks, x, self.r, self.p, self.s, u, w, sums, self._scalars,
                     iterations)
            totals = sums.astype(np.float64).sum(axis=0)
            residual, gamma = np.sqrt(totals[RR]) / scale, totals[RU + 1 - iterations % 2]
            iterations += 1
        return iterations, float(residual)
