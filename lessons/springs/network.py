"""The topology of a mass-spring system: points, springs between them, pinned points and cells.

"Many connections are needed: a grid with only the axis-aligned springs is not enough. BOTH
diagonals are usually included, and also longer springs one step further out." (the lecture)
:func:`grid` builds exactly that, each family switchable (Provot 1995: structural, shear and bend
springs). Everything here is NumPy, built and checked before anything is allocated in Taichi.
"""
from dataclasses import dataclass

import numpy as np

from sandbox import ParamError


@dataclass
class Network:
    """A mass-spring network in its rest configuration.

    points: (N, 2) rest positions, metres (also the initial positions).
    springs: (M, 2) point indices; each spring's rest length is its length in ``points``.
    pinned: indices of points that do not move (infinite mass).
    cells: (C, 4) point indices of quadrilateral cells, counter-clockwise at rest, for counting
      inverted cells (empty where the network has none, e.g. a chain).
    """
    points: np.ndarray
    springs: np.ndarray
    pinned: np.ndarray = None
    cells: np.ndarray = None

    def __post_init__(self):
        self.points = np.asarray(self.points, dtype=np.float64).reshape(-1, 2)
        self.springs = np.asarray(self.springs, dtype=np.int64).reshape(-1, 2)
        self.pinned = np.asarray([] if self.pinned is None else self.pinned, np.int64).reshape(-1)
        self.cells = np.asarray([] if self.cells is None else self.cells, np.int64).reshape(-1, 4)

    @property
    def rest(self):
        """Rest length of every spring, (M,)."""
        a, b = self.springs.T
        return np.linalg.norm(self.points[a] - self.points[b], axis=1)

    def check(self):
        """Raise ParamError on a network that cannot be simulated; returns self."""
        n = len(self.points)
        if not np.all(np.isfinite(self.points)):
            raise ParamError("network: points must be finite numbers")
        if len(self.springs) == 0:
            raise ParamError(f"network of {n} points has no springs; give at least one (nx * ny >= 2)")
        for what, idx in (("springs", self.springs), ("pinned", self.pinned), ("cells", self.cells)):
            bad = (idx < 0) | (idx >= n)
            if bad.any():
                raise ParamError(f"network: {what} index {int(idx[bad][0])} is not a point; allowed: 0..{n - 1}")
        same = np.flatnonzero(self.springs[:, 0] == self.springs[:, 1])
        if len(same):
            s = int(same[0])
            raise ParamError(f"network: spring {s} goes from point {int(self.springs[s, 0])} to itself; "
                             "a spring needs two different points")
        rest = self.rest
        zero = np.flatnonzero(rest <= 1e-12 * max(1.0, float(np.abs(self.points).max())))
        if len(zero):
            s = int(zero[0])
            raise ParamError(f"network: spring {s} (points {int(self.springs[s, 0])}, {int(self.springs[s, 1])}) "
                             f"has rest length {rest[s]:.3g} m; rest lengths must be > 0")
        return self

    def adjacency(self):
        """Per point, the springs that touch it (CSR): start (N+1,), other (2M,) the point at the
        far end, spring (2M,) the spring's index. Ordered by point, then by spring index, so the
        gathered force sums are in a fixed order (deterministic)."""
        m = len(self.springs)
        owner = np.concatenate([self.springs[:, 0], self.springs[:, 1]])
        other = np.concatenate([self.springs[:, 1], self.springs[:, 0]])
        spring = np.concatenate([np.arange(m), np.arange(m)])
        order = np.lexsort((spring, owner))
        start = np.zeros(len(self.points) + 1, np.int64)
        np.add.at(start, owner + 1, 1)
        return np.cumsum(start), other[order], spring[order]

    def stiffness_degree(self):
        """max over free points i of Σ over its springs (1 + [far end free]): with equal masses m,
        ω_max² <= k_s/m · this (Gershgorin's bound on M⁻¹K; exact for a single spring)."""
        free = np.ones(len(self.points), bool)
        free[self.pinned] = False
        a, b = self.springs.T
        weight = np.zeros(len(self.points))
        np.add.at(weight, a, 1.0 + free[b])
        np.add.at(weight, b, 1.0 + free[a])
        return float(weight[free].max()) if free.any() else 0.0


PINS = ("none", "top_corners", "top_row", "ends", "left_end")


def grid(nx, ny, spacing, origin=(0.0, 0.0), angle=0.0, structural=True, shear=True, bend=True, pin="none"):
    """A grid of nx × ny points, ``spacing`` apart, bottom-left corner at ``origin`` before a
    rotation by ``angle`` (radians) about the grid's centre. Point (i, j) has index j nx + i.

    Springs: structural to the right and up neighbour; shear along BOTH diagonals of every cell;
    bend two steps out along the rows and columns. ``pin``: which points are fixed — "top_corners",
    "top_row", "ends" (first and last point of the bottom row: a chain fixed at both ends),
    "left_end" (the first point) or "none".
    """
    I, J = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")  # I[j, i] = i, J[j, i] = j
    local = np.stack([I.ravel(), J.ravel()], axis=1) * spacing
    centre = 0.5 * spacing * np.array([nx - 1, ny - 1])
    c, s = np.cos(angle), np.sin(angle)
    rotation = np.array([[c, -s], [s, c]])
    points = (local - centre) @ rotation.T + centre + np.asarray(origin, dtype=np.float64)

    def idx(ii, jj):
        return (jj * nx + ii).ravel()

    families = []
    if structural:
        families += [(idx(I[:, :-1], J[:, :-1]), idx(I[:, 1:], J[:, 1:])),
                     (idx(I[:-1, :], J[:-1, :]), idx(I[1:, :], J[1:, :]))]
    if shear:
        families += [(idx(I[:-1, :-1], J[:-1, :-1]), idx(I[1:, 1:], J[1:, 1:])),
                     (idx(I[:-1, 1:], J[:-1, 1:]), idx(I[1:, :-1], J[1:, :-1]))]
    if bend:
        families += [(idx(I[:, :-2], J[:, :-2]), idx(I[:, 2:], J[:, 2:])),
                     (idx(I[:-2, :], J[:-2, :]), idx(I[2:, :], J[2:, :]))]
    springs = np.concatenate([np.stack(f, axis=1) for f in families if len(f[0])] or [np.zeros((0, 2), np.int64)])

    top = ny - 1
    pinned = {"none": [], "top_corners": [top * nx, top * nx + nx - 1], "top_row": list(range(top * nx, ny * nx)),
              "ends": [0, nx - 1], "left_end": [0]}[pin]
    ci, cj = I[:-1, :-1].ravel(), J[:-1, :-1].ravel()
    cells = np.stack([idx(ci, cj), idx(ci + 1, cj), idx(ci + 1, cj + 1), idx(ci, cj + 1)], axis=1)
    return Network(points, springs, np.unique(pinned), cells)
