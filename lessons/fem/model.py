"""The model's arrays from the mesh, in NumPy, computed once when a scene is built: the rest shape's
D_m⁻¹ and areas, the lumped masses, the vertex → (triangle, corner) list, the implicit step's
matrix pattern, and linear elasticity's K u at rest (for the stability limit).
"""
import numpy as np


def rest_geometry(X, triangles):
    """D_m⁻¹ (T, 2, 2) and the rest areas W = det(D_m)/2 (T,)."""
    Dm = np.stack([X[triangles[:, 1]] - X[triangles[:, 0]], X[triangles[:, 2]] - X[triangles[:, 0]]], axis=2)
    return np.linalg.inv(Dm), 0.5 * np.linalg.det(Dm)


def lumped_masses(n, triangles, area, density):
    """m_i = Σ over the triangles at i of ρ W / 3."""
    m = np.zeros(n)
    np.add.at(m, triangles.reshape(-1), np.repeat(density * area / 3.0, 3))
    return m


def vertex_adjacency(n, triangles):
    """CSR list of (triangle, corner) codes e·3 + c per vertex: start (n + 1,) and codes (3T,)."""
    codes = np.arange(triangles.size)
    order = np.lexsort((codes, triangles.reshape(-1)))
    start = np.searchsorted(triangles.reshape(-1)[order], np.arange(n + 1))
    return start.astype(np.int32), codes[order].astype(np.int32)


def shape_gradients(Dm_inv):
    """∇N_a (T, 3, 2) of the linear shape functions: F = Σ_a x_a ⊗ ∇N_a; rows of D_m⁻¹ for
    corners 1, 2 and minus their sum for corner 0."""
    g1, g2 = Dm_inv[:, 0, :], Dm_inv[:, 1, :]
    return np.stack([-g1 - g2, g1, g2], axis=1)


def linear_stiffness_product(u, triangles, grads, area, mu, lam):
    """K u of linear elasticity at rest (NumPy, for the stability limit):
    f_a = −W P(ε) ∇N_a with ε the small strain of the displacements u."""
    G = np.einsum("tai,taj->tij", u[triangles], grads)
    eps = 0.5 * (G + G.transpose(0, 2, 1))
    P = 2 * mu * eps + lam * np.trace(eps, axis1=1, axis2=2)[:, None, None] * np.eye(2)
    f = -area[:, None, None] * np.einsum("tij,taj->tai", P, grads)
    out = np.zeros_like(u)
    np.add.at(out, triangles.reshape(-1), f.reshape(-1, 2))
    return out


def vertex_neighbours(n, triangles):
    """CSR lists of the vertices that share a triangle with each vertex, sorted: start (n + 1,) and
    neighbours; the pattern of the implicit step's matrix (sandbox.cg.BlockSparseMatrix)."""
    edges = triangles[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    pairs = np.unique(np.concatenate([edges, edges[:, ::-1]]), axis=0)  # sorted by row, then column
    return np.searchsorted(pairs[:, 0], np.arange(n + 1)).astype(np.int32), pairs[:, 1].astype(np.int32)


def corner_blocks(triangles, adjacency_start, codes, neighbour_start, neighbours):
    """For adjacency entry k of vertex i (triangle e, corner c) and each corner b of e: the block
    of row i, column triangles[e, b] in the from_neighbours pattern (its diagonal when b = c)."""
    n = len(neighbour_start) - 1
    row = np.repeat(np.arange(n), np.diff(adjacency_start))  # the vertex of each adjacency entry
    column = triangles[codes // 3]  # (3T, 3): the vertices of each entry's triangle
    keys = np.repeat(np.arange(n), np.diff(neighbour_start)) * n + neighbours  # sorted: rows, then columns
    entry = np.searchsorted(keys, row[:, None] * n + column)
    blocks = np.where(column == row[:, None], neighbour_start[row][:, None] + row[:, None],
                      entry + row[:, None] + 1)
    return blocks.astype(np.int32)
