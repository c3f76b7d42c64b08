"""The model's arrays from the mesh, in NumPy, computed once when a scene is built: the rest shape's
D_m⁻¹ and volumes, the lumped masses, the vertex → (tetrahedron, corner) list, the implicit step's
matrix pattern, and linear elasticity's K at rest (for the stability limit and the tests).
"""
import numpy as np


def rest_geometry(X, tets):
    """D_m⁻¹ (T, 3, 3) and the rest volumes V = det(D_m)/6 (T,)."""
    Dm = np.stack([X[tets[:, k]] - X[tets[:, 0]] for k in (1, 2, 3)], axis=2)
    return np.linalg.inv(Dm), np.linalg.det(Dm) / 6.0


def lumped_masses(n, tets, volume, density):
    """m_i = Σ over the tetrahedra at i of ρ V / 4."""
    return np.bincount(tets.reshape(-1), weights=np.repeat(density * volume / 4.0, 4), minlength=n)


def vertex_adjacency(n, tets):
    """CSR list of (tetrahedron, corner) codes e·4 + c per vertex: start (n + 1,) and codes (4T,)."""
    codes = np.arange(tets.size)
    order = np.lexsort((codes, tets.reshape(-1)))
    start = np.searchsorted(tets.reshape(-1)[order], np.arange(n + 1))
    return start.astype(np.int32), codes[order].astype(np.int32)


def vertex_neighbours(n, tets):
    """CSR lists of the vertices that share a tetrahedron with each vertex, sorted: start (n + 1,)
    and neighbours; the pattern of the implicit step's matrix (sandbox.cg.BlockSparseMatrix)."""
    edges = tets[:, [0, 1, 0, 2, 0, 3, 1, 2, 1, 3, 2, 3]].reshape(-1, 2)
    pairs = np.unique(np.concatenate([edges, edges[:, ::-1]]), axis=0)  # sorted by row, then column
    return np.searchsorted(pairs[:, 0], np.arange(n + 1)).astype(np.int32), pairs[:, 1].astype(np.int32)


def corner_blocks(tets, adjacency_start, codes, neighbour_start, neighbours):
    """For adjacency entry k of vertex i (tetrahedron e, corner c) and each corner b of e: the block
    of row i, column tets[e, b] in the from_neighbours pattern (its diagonal when b = c)."""
    n = len(neighbour_start) - 1
    row = np.repeat(np.arange(n), np.diff(adjacency_start))  # the vertex of each adjacency entry
    column = tets[codes // 4]  # (4T, 4): the vertices of each entry's tetrahedron
    keys = np.repeat(np.arange(n), np.diff(neighbour_start)) * n + neighbours  # sorted: rows, then columns
    entry = np.searchsorted(keys, row[:, None] * n + column)
    blocks = np.where(column == row[:, None], neighbour_start[row][:, None] + row[:, None],
                      entry + row[:, None] + 1)
    return blocks.astype(np.int32)


def shape_gradients(Dm_inv):
    """∇N_a (T, 4, 3): rows of D_m⁻¹ for corners 1 to 3 and minus their sum for corner 0."""
    return np.concatenate([-Dm_inv.sum(axis=1, keepdims=True), Dm_inv], axis=1)


def linear_stiffness_product(u, tets, grads, volume, mu, lam):
    """K u of linear elasticity at rest (NumPy): f_a = −V P(ε) ∇N_a, ε the small strain of u."""
    G = np.einsum("tai,taj->tij", u[tets], grads)
    eps = 0.5 * (G + G.transpose(0, 2, 1))
    P = 2 * mu * eps + lam * np.trace(eps, axis1=1, axis2=2)[:, None, None] * np.eye(3)
    f = -volume[:, None, None] * np.einsum("tij,taj->tai", P, grads)
    out = np.zeros_like(u)
    for k in range(3):
        out[:, k] = np.bincount(tets.reshape(-1), weights=f[..., k].reshape(-1), minlength=len(u))
    return out


def linear_stiffness_triplets(tets, grads, volume, mu, lam):
    """K of linear elasticity at rest as COO triplets (rows, columns, values) over the 3N degrees
    of freedom (vertex a's component i is 3a + i):
    K_ab,ij = −V (μ (δ_ij ∇N_a·∇N_b + ∇N_a,j ∇N_b,i) + λ ∇N_a,i ∇N_b,j); duplicates add up."""
    g = grads  # (T, 4, 3)
    dots = np.einsum("tak,tbk->tab", g, g)
    K = mu * dots[:, :, :, None, None] * np.eye(3) + mu * np.einsum("taj,tbi->tabij", g, g) \
        + lam * np.einsum("tai,tbj->tabij", g, g)
    K = -volume[:, None, None, None, None] * K
    rows = 3 * tets[:, :, None, None, None] + np.arange(3)[None, None, None, :, None]
    cols = 3 * tets[:, None, :, None, None] + np.arange(3)[None, None, None, None, :]
    rows, cols = np.broadcast_to(rows, K.shape), np.broadcast_to(cols, K.shape)
    return rows.reshape(-1), cols.reshape(-1), K.reshape(-1)
