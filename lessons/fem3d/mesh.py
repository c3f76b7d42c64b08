"""Meshes of linear tetrahedra, made in NumPy before anything is allocated.

A mesh is ``(X, tets)``: rest positions X (N, 3) in metres (y up) and vertex indices (T, 4), every
tetrahedron positively oriented (det D_m > 0). The generator is a box of nx × ny × nz cubic cells,
each split into 6 tetrahedra around its main diagonal (the Freudenthal–Kuhn split: the same in
every cell, so neighbouring cells share their faces' diagonals) or into 5 (one central
tetrahedron and four corners, mirrored from cell to cell so that the faces still match).
"""
import itertools

import numpy as np

from sandbox import ParamError

# The 6 tetrahedra of the unit cube around the diagonal 0-7, corners numbered by bits (x, y, z):
# one per order in which the path from corner 0 to corner 7 raises x, y and z.
_SIX = [[0] + [sum(1 << axis for axis in order[:k]) for k in (1, 2, 3)]
        for order in itertools.permutations(range(3))]
# The 5-tetrahedron split: corners 0, 3, 5, 6 form the central tetrahedron; the other four cut
# off one corner each. Cells of odd i + j + k use the mirror image (corners xor 7 on one axis).
_FIVE = [[0, 3, 5, 6], [1, 0, 3, 5], [2, 0, 3, 6], [4, 0, 5, 6], [7, 3, 5, 6]]


def signed_volumes(X, tets):
    """V = det[x₁ − x₀, x₂ − x₀, x₃ − x₀] / 6 per tetrahedron: positive when positively oriented."""
    a = X[tets[:, 0]]
    return np.linalg.det(np.stack([X[tets[:, k]] - a for k in (1, 2, 3)], axis=2)) / 6.0


def positively_oriented(X, tets):
    """The tetrahedra, two corners swapped where needed so that each has a positive volume."""
    tets = np.array(tets, dtype=np.int64)
    flip = signed_volumes(X, tets) < 0
    tets[flip] = tets[flip][:, [0, 2, 1, 3]]
    return tets


def box(size, cells, split=6):
    """A box of ``size`` = (lx, ly, lz) metres from the origin, ``cells`` = (nx, ny, nz) cells,
    each cut into ``split`` (5 or 6) tetrahedra; returns (X, tets), positively oriented."""
    if split not in (5, 6):
        raise ParamError(f"split={split!r} is not allowed; a cell splits into 5 or 6 tetrahedra")
    nx, ny, nz = cells
    axes = [np.linspace(0.0, s, n + 1) for s, n in zip(size, cells)]
    X = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    vid = np.arange(len(X)).reshape(nx + 1, ny + 1, nz + 1)
    tets = []
    for i, j, k in itertools.product(range(nx), range(ny), range(nz)):
        corner = [vid[i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1)] for c in range(8)]
        if split == 6:
            tets += [[corner[c] for c in t] for t in _SIX]
        else:
            mirror = 1 if (i + j + k) % 2 else 0  # flip x in every other cell: face diagonals match
            tets += [[corner[c ^ mirror] for c in t] for t in _FIVE]
    return X, positively_oriented(X, np.array(tets))


def check_mesh(X, tets, where="mesh"):
    """Refuse a mesh that cannot be simulated: indices out of range, or a tetrahedron whose rest
    volume is zero (below 1e-10 of its longest edge cubed), for which D_m has no inverse."""
    X, tets = np.asarray(X, np.float64), np.asarray(tets)
    if X.ndim != 2 or X.shape[1] != 3 or len(X) < 4 or not np.all(np.isfinite(X)):
        raise ParamError(f"{where}: rest positions must be a finite (N, 3) array with N >= 4, not {X.shape}")
    if tets.ndim != 2 or tets.shape[1] != 4 or len(tets) == 0:
        raise ParamError(f"{where}: tetrahedra must be a (T, 4) array with T >= 1, not {tets.shape}")
    if tets.min() < 0 or tets.max() >= len(X):
        raise ParamError(f"{where}: tetrahedron indices must lie in [0, {len(X) - 1}]")
    volume = np.abs(signed_volumes(X, tets))
    edges = X[tets[:, [1, 2, 3, 2, 3, 3]]] - X[tets[:, [0, 0, 0, 1, 1, 2]]]
    longest = np.sqrt((edges ** 2).sum(axis=2).max(axis=1))
    bad = np.flatnonzero(volume <= 1e-10 * longest ** 3)
    if len(bad):
        t = int(bad[0])
        raise ParamError(f"{where}: tetrahedron {t} (vertices {tets[t].tolist()}) has rest volume {volume[t]:.3g} m³; "
                         f"every tetrahedron needs a positive volume ({len(bad)} degenerate)")


def boundary_faces(tets):
    """The faces that belong to one tetrahedron only (the surface), as (F, 3) vertex indices
    turned outwards (counter-clockwise seen from outside), and the tetrahedron of each (F,)."""
    # Face k of a tetrahedron leaves out corner k; these orders point away from it when det > 0.
    local = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]])
    faces = tets[:, local].reshape(-1, 3)
    owner = np.repeat(np.arange(len(tets)), 4)
    key = np.sort(faces, axis=1)
    _, index, counts = np.unique(key, axis=0, return_index=True, return_counts=True)
    once = np.sort(index[counts == 1])
    return faces[once], owner[once]
