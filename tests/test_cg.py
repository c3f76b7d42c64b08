"""sandbox.cg: the block-sparse Jacobi-preconditioned conjugate-gradient solver, against numpy.linalg.solve,
on both of its paths (the CPU's one serial launch and the GPU's parallel launches, run here on the CPU)."""
import numpy as np
import pytest
import taichi as ti

import sandbox
from sandbox.cg import BlockSparseMatrix, ConjugateGradient

N = 40  # points, so 80 scalar unknowns


def spd_system(seed=1, condition=1e2):
    """A random SPD matrix with eigenvalues spread over ``condition`` and a badly scaled diagonal
    (which the Jacobi preconditioner should undo), and a right-hand side."""
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(2 * N, 2 * N)))
    a = q @ np.diag(np.geomspace(1.0, condition, 2 * N)) @ q.T
    scale = np.diag(np.geomspace(1.0, 30.0, 2 * N))
    return scale @ a @ scale, rng.normal(size=2 * N)


def textbook_pcg_iterations(a, b, tolerance):
    """Iterations of the textbook Jacobi-preconditioned CG (Saad, Algorithm 9.1) in NumPy to
    reach |r| <= tolerance |b| from x = 0: the solver is the same method, rearranged."""
    x, r, d = np.zeros_like(b), b.copy(), np.diag(a)
    z = r / d
    p, rz = z.copy(), r @ z
    for k in range(1, 10 * len(b)):
        ap = a @ p
        alpha = rz / (p @ ap)
        x += alpha * p
        r -= alpha * ap
        if np.linalg.norm(r) <= tolerance * np.linalg.norm(b):
            return k
        z = r / d
        rz, rz_old = r @ z, rz
        p = z + rz / rz_old * p


def vec2_array(values):
    arr = ti.ndarray(dtype=sandbox.vec2, shape=N)
    arr.from_numpy(np.asarray(values, dtype=np.float64).reshape(N, 2))
    return arr


def block_matrix(a):
    """A dense (2N, 2N) matrix as a BlockSparseMatrix with every block stored (diagonal first)."""
    neighbours = [j for i in range(N) for j in range(N) if j != i]
    matrix = BlockSparseMatrix.from_neighbours(np.arange(N + 1) * (N - 1), neighbours)
    columns = matrix.columns.to_numpy()
    rows = np.repeat(np.arange(N), N)
    blocks = a.reshape(N, 2, N, 2).transpose(0, 2, 1, 3)[rows, columns]
    matrix.blocks.from_numpy(blocks)
    return matrix


@pytest.fixture(params=[True, False], ids=["serial", "parallel"])
def serial(request):
    return request.param


def solve(a, b, guess, tolerance, serial, max_iterations=500):
    x = vec2_array(guess)
    cg = ConjugateGradient(N, serial=serial)
    iterations, residual = cg.solve(block_matrix(a), vec2_array(b), x, tolerance=tolerance,
                                    max_iterations=max_iterations)
    return x.to_numpy().reshape(-1), iterations, residual


def test_the_block_matrix_holds_the_dense_one():
    a, _ = spd_system()
    assert np.array_equal(block_matrix(a).to_numpy(), a)


def test_a_pattern_must_start_each_row_with_its_diagonal():
    with pytest.raises(ValueError, match="diagonal"):
        BlockSparseMatrix([0, 2, 3], [1, 0, 1])


def test_solution_matches_numpy_and_the_residual_is_honest(serial):
    a, b = spd_system()
    exact = np.linalg.solve(a, b)
    x, iterations, residual = solve(a, b, np.zeros(2 * N), tolerance=1e-10, serial=serial)
    assert residual <= 1e-10
    assert abs(iterations - textbook_pcg_iterations(a, b, 1e-10)) <= 2
    assert np.linalg.norm(b - a @ x) / np.linalg.norm(b) < 1e-8  # the recurrence residual is true
    assert np.linalg.norm(x - exact) / np.linalg.norm(exact) < 1e-6


def test_looser_tolerance_stops_earlier_with_a_larger_error(serial):
    a, b = spd_system()
    exact = np.linalg.solve(a, b)
    errors, counts = [], []
    for tol in (1e-2, 1e-5, 1e-9):
        x, iterations, residual = solve(a, b, np.zeros(2 * N), tolerance=tol, serial=serial)
        assert residual <= tol
        counts.append(iterations)
        errors.append(np.linalg.norm(x - exact))
    assert counts[0] < counts[1] < counts[2]
    assert errors[0] > errors[1] > errors[2]


def test_warm_start_takes_fewer_iterations_and_an_exact_guess_none(serial):
    a, b = spd_system()
    exact = np.linalg.solve(a, b)
    _, cold, _ = solve(a, b, np.zeros(2 * N), tolerance=1e-8, serial=serial)
    rng = np.random.default_rng(2)
    guess = exact + 1e-4 * rng.normal(size=2 * N) * np.abs(exact).max()
    _, warm, residual = solve(a, b, guess, tolerance=1e-8, serial=serial)
    assert residual <= 1e-8
    assert warm < cold
    _, none, residual = solve(a, b, exact, tolerance=1e-8, serial=serial)
    assert none == 0 and residual <= 1e-8


def test_max_iterations_is_respected_and_reports_the_residual(serial):
    a, b = spd_system()
    x, iterations, residual = solve(a, b, np.zeros(2 * N), tolerance=1e-12, serial=serial, max_iterations=3)
    assert iterations == 3
    true = np.linalg.norm(b - a @ x) / np.linalg.norm(b)
    assert residual == pytest.approx(true, rel=1e-6) and residual > 1e-12


def test_zero_right_hand_side_gives_zero(serial):
    a, _ = spd_system()
    x, iterations, residual = solve(a, np.zeros(2 * N), np.zeros(2 * N), tolerance=1e-8, serial=serial)
    assert iterations == 0 and residual == 0.0 and not x.any()


def test_three_by_three_blocks_solve_as_numpy_does(serial):
    """The same solver on 3×3 blocks and vec3 unknowns (the 3D lessons): a dense SPD system of
    n = 12 points, every block stored."""
    n, rng = 12, np.random.default_rng(4)
    q, _ = np.linalg.qr(rng.normal(size=(3 * n, 3 * n)))
    a = q @ np.diag(np.geomspace(1.0, 50.0, 3 * n)) @ q.T
    b = rng.normal(size=3 * n)
    neighbours = [j for i in range(n) for j in range(n) if j != i]
    matrix = BlockSparseMatrix.from_neighbours(np.arange(n + 1) * (n - 1), neighbours, dim=3)
    columns = matrix.columns.to_numpy()
    matrix.blocks.from_numpy(a.reshape(n, 3, n, 3).transpose(0, 2, 1, 3)[np.repeat(np.arange(n), n), columns])
    assert np.allclose(matrix.to_numpy(), a)
    rhs, x = ti.ndarray(dtype=sandbox.vec3, shape=n), ti.ndarray(dtype=sandbox.vec3, shape=n)
    rhs.from_numpy(b.reshape(n, 3))
    x.from_numpy(np.zeros((n, 3)))
    iterations, residual = ConjugateGradient(n, serial=serial, dim=3).solve(matrix, rhs, x, 1e-10, 500)
    assert residual <= 1e-10 and 0 < iterations < 500
    assert np.allclose(x.to_numpy().reshape(-1), np.linalg.solve(a, b), atol=1e-8)
