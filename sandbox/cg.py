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
products of an iteration come together: one product A u and three kernel launches per iteration
(A u, one dot product, one fused update) instead of four, which matters where each launch costs
~50 µs (the CPU backend). With u = M⁻¹ r, w = A u, γ = (r, u), δ = (w, u):

    β = γ / γ_old,   α = γ / (δ - β γ / α_old)      (β = 0, α = γ / δ at the first iteration)
    p = u + β p,  s = w + β s,  x += α p,  r -= α s,  u = M⁻¹ r

Determinism: every dot product is a sum over fixed blocks of the index range, each block summed in
order by one thread and the block sums added in NumPy (float64), so the result does not depend on
the thread count (no float atomics). The block sums are NumPy arrays passed to the kernels, which
the CPU backend writes in place.
"""
import numpy as np
import taichi as ti

from .runtime import np_float

BLOCKS = 64  # dot products are summed in this many fixed, ordered blocks


@ti.func
def _block_range(block, n, blocks):
    """Indices [lo, hi) of block ``block`` of ``blocks`` nearly equal blocks of range(n)."""
    return block * n // blocks, (block + 1) * n // blocks


@ti.kernel
def _start(b: ti.types.ndarray(), ax: ti.types.ndarray(), diagonal: ti.types.ndarray(),
           r: ti.types.ndarray(), u: ti.types.ndarray(), sums: ti.types.ndarray(), n: int, blocks: int):
    """r = b - A x,  u = M⁻¹ r;  block sums of (r, u), (r, r) and (b, b)."""
    for block in range(blocks):
        lo, hi = _block_range(block, n, blocks)
        ru, rr, bb = 0.0, 0.0, 0.0
        for i in range(lo, hi):
            ri = b[i] - ax[i]
            ui = ri / diagonal[i]
            r[i], u[i] = ri, ui
            ru += ri.dot(ui)
            rr += ri.dot(ri)
            bb += b[i].dot(b[i])
        sums[block, 0], sums[block, 1], sums[block, 2] = ru, rr, bb


@ti.kernel
def _dot(a: ti.types.ndarray(), c: ti.types.ndarray(), sums: ti.types.ndarray(), n: int, blocks: int):
    """Block sums of (a, c)."""
    for block in range(blocks):
        lo, hi = _block_range(block, n, blocks)
        acc = 0.0
        for i in range(lo, hi):
            acc += a[i].dot(c[i])
        sums[block] = acc


@ti.kernel
def _update(x: ti.types.ndarray(), r: ti.types.ndarray(), u: ti.types.ndarray(), w: ti.types.ndarray(),
            p: ti.types.ndarray(), s: ti.types.ndarray(), diagonal: ti.types.ndarray(),
            sums: ti.types.ndarray(), alpha: float, beta: float, n: int, blocks: int):
    """p = u + β p, s = w + β s, x += α p, r -= α s, u = M⁻¹ r;  block sums of (r, u) and (r, r)."""
    for block in range(blocks):
        lo, hi = _block_range(block, n, blocks)
        ru, rr = 0.0, 0.0
        for i in range(lo, hi):
            pi = u[i] + beta * p[i]
            si = w[i] + beta * s[i]
            ri = r[i] - alpha * si
            ui = ri / diagonal[i]
            p[i], s[i], r[i], u[i] = pi, si, ri, ui
            x[i] += alpha * pi
            ru += ri.dot(ui)
            rr += ri.dot(ri)
        sums[block, 0], sums[block, 1] = ru, rr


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
        self.r, self.u, self.w, self.p, self.s = (array(f"cg.{name}", self.n, "vec2") for name in "ruwps")
        self._sums = np.zeros((self.blocks, 3), dtype=np_float())
        self._delta = np.zeros(self.blocks, dtype=np_float())

    def solve(self, matvec, diagonal, b, x, tolerance=1e-6, max_iterations=200):
        """Solve A x = b from the guess in ``x``; returns (iterations, relative residual).

        matvec(p, out): launches out = A p (ndarrays of n vec2). diagonal: the diagonal of A as
        n vec2, all positive. b, x: ndarrays of n vec2; x is overwritten with the solution.
        """
        n, blocks, sums = self.n, self.blocks, self._sums
        matvec(x, self.w)
        _start(b, self.w, diagonal, self.r, self.u, sums, n, blocks)
        gamma, rr, bb = (float(v) for v in sums.astype(np.float64).sum(axis=0))
        scale = np.sqrt(bb) if bb > 0 else 1.0
        residual = np.sqrt(rr) / scale
        iterations, alpha, gamma_old = 0, 0.0, 0.0
        while residual > tolerance and iterations < max_iterations and gamma > 0:
            matvec(self.u, self.w)
            _dot(self.w, self.u, self._delta, n, blocks)
            delta = float(self._delta.astype(np.float64).sum())
            if iterations == 0:
                beta, alpha = 0.0, gamma / delta
            else:
                beta = gamma / gamma_old
                alpha = gamma / (delta - beta * gamma / alpha)
            _update(x, self.r, self.u, self.w, self.p, self.s, diagonal, sums, alpha, beta, n, blocks)
            gamma_old = gamma
            gamma, rr = (float(v) for v in sums[:, :2].astype(np.float64).sum(axis=0))
            residual = np.sqrt(rr) / scale
            iterations += 1
        return iterations, float(residual)
