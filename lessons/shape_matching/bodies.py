"""Rest shapes, initial placements and clusters of the shape-matching bodies.

Everything here is NumPy, run once when a scene is built: the model data that the kernels in
scene.py read but never change (rest positions, clusters and their rest-shape matrices).
"""
import numpy as np

SHAPES = ("box", "disc", "triangle", "ell", "ring")
MODE_NAMES = ("rigid", "linear", "quadratic")


def shape_points(shape, size, spacing):
    """Rest positions (K, 2) of a body: the nodes of a square lattice of pitch ``spacing`` that lie
    inside ``shape`` of width ``size``, centred on their mean. "bar" is a box three times longer
    than it is thick."""
    k = max(1, int(round(size / spacing)))
    rows = max(1, int(round(k / 3))) if shape == "bar" else k
    u = (np.arange(k) + 0.5 - k / 2) * spacing
    w = (np.arange(rows) + 0.5 - rows / 2) * spacing
    gx, gy = np.meshgrid(u, w, indexing="ij")
    x, y = gx.ravel(), gy.ravel()
    h = k * spacing / 2  # half the width of the lattice
    r = np.hypot(x, y)
    keep = {
        "box": np.ones_like(x, dtype=bool),
        "bar": np.ones_like(x, dtype=bool),
        "disc": r <= h,
        "ring": (r <= h) & (r >= 0.45 * h),
        "triangle": np.abs(x) <= (h - y) / 2 + 1e-9 * h,
        "ell": (x <= 0) | (y <= 0),
    }[shape]
    pts = np.stack([x[keep], y[keep]], axis=1)
    return pts - pts.mean(axis=0) if len(pts) else pts  # (none: the scene refuses such a body_size)


def rotation(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def layout_shapes(p):
    """The shape of every body of the layout (a list of names), before anything is placed."""
    n = p.bodies
    if p.layout == "row":
        return ["bar"] * n
    if p.layout in ("plate", "pile"):
        return ["box"] * n
    return [SHAPES[b % len(SHAPES)] for b in range(n)]


def body_modes(p, n):
    """The matching mode of each of n bodies: ``p.mode``, or rigid, linear, quadratic in turn."""
    if p.mode == "all":
        return [b % 3 for b in range(n)]
    return [MODE_NAMES.index(p.mode)] * n


def column_count(width, size, n):
    """How many bodies of width ``size`` fit side by side, with gaps, in ``width`` (1 to n)."""
    return max(1, min(n, int(width // (1.3 * size))))


def columns(width, size, n):
    """Centres x of n bodies of width ``size`` spread over ``width``, column by column, and their row."""
    cols = column_count(width, size, n)
    pitch = width / cols
    return [(-width / 2 + (b % cols + 0.5) * pitch, b // cols) for b in range(n)]


def place(p, rng):
    """The bodies of the layout: a list of (rest (K, 2), x (K, 2), v (K, 2)).

    drop: shapes in turn, dropped from staggered heights with random tilts. row: identical bars side
    by side, tilted and dropped. plate: boxes side by side on the ground under the plate. pile: boxes
    stacked in columns above the box, tilted and jittered. scrambled: bodies whose points are
    scrambled at random, collapsed onto a line, mirrored or collapsed onto one point, in turn.
    """
    spacing = 2 * p.radius
    shapes = layout_shapes(p)
    out = []
    for b, ((cx, row), shape) in enumerate(zip(columns(p.box_width, p.body_size, len(shapes)), shapes)):
        rest = shape_points(shape, p.body_size, spacing)
        lift = p.radius - rest[:, 1].min()  # puts the lowest point on the ground
        angle = 0.0
        if p.layout == "drop":
            angle = rng.uniform(-0.5, 0.5)
            cy = 1.0 * p.body_size + 1.6 * p.body_size * row + 0.4 * p.body_size * (b % 2)
        elif p.layout == "row":
            angle = 0.35
            cy = 1.6 * p.body_size
        elif p.layout == "plate":  # one row on the ground
            cy = lift
        elif p.layout == "pile":
            angle = rng.uniform(-0.3, 0.3)
            cx += rng.uniform(-0.1, 0.1) * p.body_size
            cy = 0.8 * p.body_size + 1.3 * p.body_size * row
        else:  # scrambled
            cy = 0.8 * p.body_size + 1.4 * p.body_size * row
        x = rest @ rotation(angle).T + [cx, cy]
        if p.layout == "scrambled":
            kind = b % 4
            if kind == 0:    # scrambled: points anywhere in the body's square
                x = [cx, cy] + rng.uniform(-0.5, 0.5, rest.shape) * p.body_size
            elif kind == 1:  # collapsed onto a line through the centre
                d = rotation(rng.uniform(0, np.pi))[:, 0]
                x = [cx, cy] + np.outer(rest @ d, d)
            elif kind == 2:  # mirrored: a reflection, det A_pq < 0
                x = rest * [-1.0, 1.0] @ rotation(rng.uniform(0, np.pi)).T + [cx, cy]
            else:            # collapsed onto one point: A_pq = 0
                x = np.tile([cx, cy], (len(rest), 1))
        out.append((rest, np.asarray(x, dtype=np.float64), np.zeros_like(rest)))
    return out


def clusters_of(rest, k):
    """Overlapping clusters of one body, as lists of its point indices.

    k = 1: the whole body. k > 1: a k × k grid of regions over the body's bounding box, each widened
    by half a region on every side so that neighbouring clusters share points. Regions with fewer
    than 3 points are dropped; a point that no kept region covers joins the nearest one.
    """
    n = len(rest)
    if k == 1:
        return [np.arange(n)]
    lo, hi = rest.min(axis=0), rest.max(axis=0)
    u = (rest - lo) / np.maximum(hi - lo, 1e-12)
    clusters, centres = [], []
    for a in range(k):
        for b in range(k):
            lower, upper = (np.array([a, b]) - 0.5) / k, (np.array([a, b]) + 1.5) / k
            inside = np.flatnonzero(np.all((u >= lower) & (u <= upper), axis=1))
            if len(inside) >= 3:
                clusters.append(list(inside))
                centres.append((lower + upper) / 2)
    covered = np.zeros(n, dtype=bool)
    for c in clusters:
        covered[c] = True
    for i in np.flatnonzero(~covered):
        nearest = int(np.argmin(np.linalg.norm(np.array(centres) - u[i], axis=1)))
        clusters[nearest].append(i)
    return [np.array(sorted(c)) for c in clusters]


def quadratic_terms(q):
    """(qx², qy², qx qy) of rest offsets q (..., 2): the extra terms of the 2D quadratic basis."""
    return np.stack([q[..., 0] ** 2, q[..., 1] ** 2, q[..., 0] * q[..., 1]], axis=-1)


def rest_matrices(rest, mass, members, shares, quadratic):
    """The rest-shape data of one cluster (members: point indices; shares: how many clusters each
    point is in, so that its weight in this cluster is w = m / shares).

    rest_cm = Σ w x0 / Σ w;  q = x0 - rest_cm;  A_qq = (Σ w q qᵀ)^-1.
    Quadratic: q̃ = [q, (qx², qy², qx qy) - their weighted mean], Ã_qq = (Σ w q̃ q̃ᵀ)^-1 (5 × 5).
    Centring the quadratic terms makes Σ w q̃ = 0: the goals then keep the centre of mass, and a
    quadratic deformation is reproduced exactly. Pseudo-inverses, so that flat clusters stay finite.
    """
    w = mass[members] / shares[members]
    rest_cm = w @ rest[members] / w.sum()
    q = rest[members] - rest_cm
    a_qq = np.linalg.pinv((w[:, None] * q).T @ q)
    if not quadratic:
        return rest_cm, a_qq, None, None
    q2 = quadratic_terms(q)
    q2_mean = w @ q2 / w.sum()
    qt = np.concatenate([q, q2 - q2_mean], axis=1)
    return rest_cm, a_qq, q2_mean, np.linalg.pinv((w[:, None] * qt).T @ qt)
