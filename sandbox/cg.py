"""A matrix-free, Jacobi-preconditioned conjugate-gradient solver for A x = b, A symmetric positive
definite, whose unknowns are n vec2 (one 2D vector per point): the implicit step of the mass-spring
and FEM lessons.

The lesson supplies the matrix as a product, ``matvec(p, out)``: a Python callable that launches the
lesson's kernel ``out = A p`` on two ndarrays of vec2; and the diagonal of A, an ndarray of vec2
(the Jacobi preconditioner M = diag(A)). The solver owns the dot products and vector updates.

    cg = ConjugateGradient(n)                    # allocates its work vectors once
    iterations, residual = cg.solve(matvec, diagonal, b, x, tolerance=1e-6, max_iterations=200)

``x`` holds the initial guess on entry (warm start: pass last step's solution) and the solution on
return. The iteration stops when the relative residual |b - A x| / |b| (2-norms, of the recurrence
residual) falls to ``tolerance`` or after ``max_iterations``; ``solve`` returns the iterations done
and that relative residual. A guess that already meets the tolerance costs zero iterations.

Algorithm: the Chronopoulos–Gear variant of preconditioned CG (Chronopoulos & Gear 1989; in the
notation of Ghysels & Vanroose 2014), which is the textbook PCG rearranged so that both inner
products of an iteration come together. With u = M⁻¹ r, w = A u, γ = (r, u), δ = (w, u):

    β = γ / γ_old,   α = γ / (δ - β γ / α_old)      (β = 0, α = γ / δ at the first iteration)
    p = u + β p,  s = w + β s,  x += α p,  r -= α s,  u = M⁻¹ r

An iteration is two kernel launches: the product w = A u, and one launch of two loops that sums
δ and then updates the vectors (every block works out α and β itself from the block sums, so no
host round trip sits between them). On the CPU backend the first loop of a launch costs the most
(~50 µs: waking the threads), so this matters more than the arithmetic.

Determinism: every dot product is a sum over fixed blocks of the index range, each block summed in
order by one thread and the block sums added in a fixed order, so the result does not depend on
the thread count (no float atomics). The block sums live in small NumPy arrays that the kernels
write in place on the CPU backend.
"""
import numpy as np
import taichi as ti

from .runtime import np_float

BLOCKS = 64  # dot products are summed in this many fixed, ordered blocks


@ti.func
def _block_range(block, n, blocks):
    """Indices [lo, hi) of block ``block`` of ``blocks`` nearly equal blocks of range(n)."""
    return block * n // blocks, (block + 1) * n // blocks


# The kernels take few arguments on purpose (each costs ~5-10 µs of Python per launch): the vectors
# r, p, s that only the solver sees share one array ``work`` (rows R, P, S), and the block sums
# share ``sums``, one row per block: (r, u) in two slots (this iteration's and the next's), (r, r),
# (b, b) and δ = (w, u).
R, P, S = 0, 1, 2
RU, RR, BB, DELTA = 0, 2, 3, 4


@ti.kernel
def _start(b: ti.types.ndarray(), ax: ti.types.ndarray(), diagonal: ti.types.ndarray(),
           work: ti.types.ndarray(), u: ti.types.ndarray(), sums: ti.types.ndarray()):
    """r = b - A x,  u = M⁻¹ r;  block sums of (r, u) (slot 0), (r, r) and (b, b)."""
    n, blocks = b.shape[0], sums.shape[0]
    for block in range(blocks):
        lo, hi = _block_range(block, n, blocks)
        ru, rr, bb = 0.0, 0.0, 0.0
        for i in range(lo, hi):
            ri = b[i] - ax[i]
            ui = ri / diagonal[i]
            work[R, i], u[i] = ri, ui
            ru += ri.dot(ui)
            rr += ri.dot(ri)
            bb += b[i].dot(b[i])
        sums[block, RU], sums[block, RR], sums[block, BB] = ru, rr, bb


@ti.func
def _total(sums: ti.template(), column, blocks):
    """Σ over the blocks of sums[block, column], in block order."""
    acc = 0.0
    for block in range(blocks):
        acc += sums[block, column]
    return acc


@ti.kernel
def _iterate(x: ti.types.ndarray(), work: ti.types.ndarray(), u: ti.types.ndarray(), w: ti.types.ndarray(),
             diagonal: ti.types.ndarray(), sums: ti.types.ndarray(), scalars: ti.types.ndarray(), iteration: int):
    """Iteration ``iteration`` (0, 1, ...) after w = A u. Its (r, u) block sums are in slot
    iteration % 2; it writes the next ones to the other slot, and (γ, α) to that row of
    ``scalars`` for the next iteration's β."""
    n, blocks = x.shape[0], sums.shape[0]
    slot, first = iteration % 2, iteration == 0
    for block in range(blocks):  # block sums of δ = (w, u)
        lo, hi = _block_range(block, n, blocks)
        acc = 0.0
        for i in range(lo, hi):
            acc += w[i].dot(u[i])
        sums[block, DELTA] = acc
    for block in range(blocks):  # α, β (the same in every block), then the vectors
        gamma, delta = _total(sums, RU + slot, blocks), _total(sums, DELTA, blocks)
        alpha, beta = gamma / delta, 0.0
        if not first:
            beta = gamma / scalars[slot, 0]
            alpha = gamma / (delta - beta * gamma / scalars[slot, 1])
        lo, hi = _block_range(block, n, blocks)
        ru, rr = 0.0, 0.0
        for i in range(lo, hi):
            pi, si = u[i], w[i]
            if not first:  # (the first iteration never reads p and s: they may hold anything)
                pi += beta * work[P, i]
                si += beta * work[S, i]
            ri = work[R, i] - alpha * si
            ui = ri / diagonal[i]
            work[P, i], work[S, i], work[R, i], u[i] = pi, si, ri, ui
            x[i] += alpha * pi
            ru += ri.dot(ui)
            rr += ri.dot(ri)
        sums[block, RU + 1 - slot], sums[block, RR] = ru, rr
        if block == 0:
            scalars[1 - slot, 0], scalars[1 - slot, 1] = gamma, alpha


class ConjugateGradient:
    """Preconditioned CG on n unknowns of vec2, with its work vectors allocated once.

    n: the number of points (2n scalar unknowns).
    array: the allocator of the work vectors, ``array(name, shape, dtype)`` (pass a scene's
      ``Scene.array`` so that ``sandbox info`` lists them); None allocates plain ti.ndarrays.
    """

    def __init__(self, n, array=None):
        if array is None:
            from .types import get

            def array(name, shape, dtype):
                return ti.ndarray(dtype=get(dtype), shape=shape)
        self.n = int(n)
        self.blocks = max(1, min(BLOCKS, self.n))
        self.u, self.w = (array(f"cg.{name}", self.n, "vec2") for name in "uw")
        self.work = array("cg.rps", (3, self.n), "vec2")  # r, p, s
        self._sums = np.zeros((self.blocks, 5), dtype=np_float())
        self._scalars = np.zeros((2, 2), dtype=np_float())  # (γ, α) of the last iteration, two slots

    def solve(self, matvec, diagonal, b, x, tolerance=1e-6, max_iterations=200):
        """Solve A x = b from the guess in ``x``; returns (iterations, relative residual).

        matvec(p, out): launches out = A p (ndarrays of n vec2). diagonal: the diagonal of A as
        n vec2, all positive. b, x: ndarrays of n vec2; x is overwritten with the solution.
        """
        sums = self._sums
        matvec(x, self.w)
        _start(b, self.w, diagonal, self.work, self.u, sums)
        totals = sums.astype(np.float64).sum(axis=0)
        scale = np.sqrt(totals[BB]) if totals[BB] > 0 else 1.0
        residual, gamma = np.sqrt(totals[RR]) / scale, totals[RU]
        iterations = 0
        while residual > tolerance and iterations < max_iterations and gamma > 0:
            matvec(self.u, self.w)
            _iterate(x, self.work, self.u, self.w, diagonal, sums, self._scalars, iterations)
            totals = sums.astype(np.float64).sum(axis=0)
            residual, gamma = np.sqrt(totals[RR]) / scale, totals[RU + 1 - iterations % 2]
            iterations += 1
        return iterations, float(residual)
