"""Meshes of linear triangles, made in NumPy before anything is allocated.

A mesh is ``(X, triangles)``: rest positions X (N, 2) in metres and vertex indices (T, 3), every
triangle counter-clockwise (positive rest area). Three generators — a rectangular beam, a disc of
rings, and a blob triangulated from a polygon outline (Bowyer–Watson Delaunay of the outline and a
hexagonal fill, clipped to the outline) — and :func:`load_npz` for a mesh of your own. Every mesh
passes :func:`check_mesh`, which refuses degenerate triangles.
"""
import math

import numpy as np

from sandbox import ParamError


def signed_areas(X, triangles):
    """A = ((x1 - x0) × (x2 - x0)) / 2 per triangle: positive when counter-clockwise."""
    a, b, c = (X[triangles[:, k]] for k in range(3))
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def check_mesh(X, triangles, where="mesh"):
    """Refuse a mesh that cannot be simulated: indices out of range, or a triangle whose rest area
    is zero (or below 1e-10 of its longest edge squared), for which D_m has no inverse."""
    X, triangles = np.asarray(X, np.float64), np.asarray(triangles)
    if X.ndim != 2 or X.shape[1] != 2 or len(X) < 3 or not np.all(np.isfinite(X)):
        raise ParamError(f"{where}: rest positions must be a finite (N, 2) array with N >= 3, not {X.shape}")
    if triangles.ndim != 2 or triangles.shape[1] != 3 or len(triangles) == 0:
        raise ParamError(f"{where}: triangles must be a (T, 3) array with T >= 1, not {triangles.shape}")
    if triangles.min() < 0 or triangles.max() >= len(X):
        raise ParamError(f"{where}: triangle indices must lie in [0, {len(X) - 1}]")
    area = np.abs(signed_areas(X, triangles))
    edges = X[triangles] - X[np.roll(triangles, 1, axis=1)]
    longest2 = (edges ** 2).sum(axis=2).max(axis=1)
    bad = np.flatnonzero(area <= 1e-10 * longest2)
    if len(bad):
        t = int(bad[0])
        raise ParamError(f"{where}: triangle {t} (vertices {triangles[t].tolist()}) has rest area {area[t]:.3g} m²; "
                         f"every triangle needs a positive area ({len(bad)} degenerate)")


def counter_clockwise(X, triangles):
    """The triangles, reordered where needed so that each has a positive signed area."""
    triangles = np.array(triangles, dtype=np.int64)
    flip = signed_areas(X, triangles) < 0
    triangles[flip] = triangles[flip][:, [0, 2, 1]]
    return triangles


def beam(length, height, nx, ny):
    """A length × height rectangle of nx × ny cells, left end at x = 0, bottom at y = 0; each cell
    split into two triangles along alternating diagonals (a criss-cross pattern has no preferred
    direction, so the beam bends the same way up and down)."""
    xs, ys = np.linspace(0.0, length, nx + 1), np.linspace(0.0, height, ny + 1)
    X = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
    vid = np.arange((nx + 1) * (ny + 1)).reshape(nx + 1, ny + 1)
    tris = []
    for i in range(nx):
        for j in range(ny):
            a, b, c, d = vid[i, j], vid[i + 1, j], vid[i + 1, j + 1], vid[i, j + 1]
            tris += [(a, b, c), (a, c, d)] if (i + j) % 2 == 0 else [(a, b, d), (b, c, d)]
    return X, np.array(tris, dtype=np.int64)


def disc(radius, cell):
    """A disc centred at the origin: a centre vertex and rings k = 1..K of 6k vertices, neighbouring
    rings zipped into triangles by angle (a hexagonal mesh bent round)."""
    rings = max(1, int(round(radius / cell)))
    X, ring_ids = [np.zeros(2)], [np.array([0])]
    for k in range(1, rings + 1):
        n = 6 * k
        phase = 0.5 * math.pi / n * (k % 2)
        theta = phase + 2 * math.pi * np.arange(n) / n
        start = len(X)
        X += list(radius * k / rings * np.stack([np.cos(theta), np.sin(theta)], axis=1))
        ring_ids.append(np.arange(start, start + n))
    X = np.array(X)
    tris = []
    for inner, outer in zip(ring_ids[:-1], ring_ids[1:]):
        if len(inner) == 1:
            tris += [(inner[0], outer[i], outer[(i + 1) % len(outer)]) for i in range(len(outer))]
            continue
        # Walk both rings by angle, always advancing the one whose next vertex comes first.
        ang = lambda ids: np.mod(np.arctan2(X[ids, 1], X[ids, 0]), 2 * math.pi)
        ai, ao = ang(inner), ang(outer)
        inner, outer = inner[np.argsort(ai)], outer[np.argsort(ao)]
        ai, ao = np.sort(ai), np.sort(ao)
        i = o = 0
        ni, no = len(inner), len(outer)
        while i < ni or o < no:
            next_i = ai[i + 1] if i + 1 < ni else ai[0] + 2 * math.pi
            next_o = ao[o + 1] if o + 1 < no else ao[0] + 2 * math.pi
            if i == ni or (o < no and next_o <= next_i):
                tris.append((inner[i % ni], outer[o], outer[(o + 1) % no]))
                o += 1
            else:
                tris.append((inner[i], outer[o % no], inner[(i + 1) % ni]))
                i += 1
    X[:, 1] += radius
    return X, counter_clockwise(X, tris)


def parse_outline(text):
    """'x,y; x,y; ...' (metres) as a (K, 2) array."""
    try:
        pts = np.array([[float(c) for c in item.split(",")] for item in text.split(";") if item.strip()])
    except ValueError:
        pts = np.zeros((0, 1))
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3 or not np.all(np.isfinite(pts)):
        raise ParamError(f"outline={text!r} is not allowed; give at least three points 'x,y; x,y; x,y' (m)")
    return pts


def default_outline(size):
    """A three-lobed blob of about ``size`` metres across: r(θ) = 0.4 size (1 + 0.3 cos 3θ)."""
    theta = 2 * math.pi * np.arange(36) / 36
    r = 0.4 * size * (1 + 0.3 * np.cos(3 * theta))
    return np.stack([r * np.cos(theta), r * np.sin(theta)], axis=1)


def polygon_area(P):
    """The shoelace area of a closed polygon, positive when counter-clockwise."""
    x, y = P[:, 0], P[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def inside(points, P):
    """Even-odd rule: which of ``points`` lie inside polygon P."""
    x, y = points[:, 0:1], points[:, 1:2]
    ax, ay, bx, by = P[:, 0], P[:, 1], np.roll(P[:, 0], -1), np.roll(P[:, 1], -1)
    crosses = ((ay > y) != (by > y)) & (x < ax + (y - ay) * (bx - ax) / np.where(by == ay, 1.0, by - ay))
    return crosses.sum(axis=1) % 2 == 1


def distance_to_outline(points, P):
    """The distance from each point to the nearest edge of polygon P."""
    a, b = P[None, :, :], np.roll(P, -1, axis=0)[None, :, :]
    d = points[:, None, :] - a
    e = b - a
    t = np.clip((d * e).sum(-1) / np.maximum((e * e).sum(-1), 1e-300), 0.0, 1.0)
    return np.linalg.norm(d - t[..., None] * e, axis=-1).min(axis=1)


def delaunay(points):
    """Bowyer–Watson: insert the points one by one into a big super-triangle; each insertion removes
    the triangles whose circumcircle holds the point and fans the cavity's boundary to it."""
    P = np.asarray(points, np.float64)
    lo, hi = P.min(axis=0), P.max(axis=0)
    centre, span = 0.5 * (lo + hi), float((hi - lo).max()) + 1.0
    n = len(P)
    P = np.vstack([P, centre + 20 * span * np.array([[-1.0, -1.0], [1.0, -1.0], [0.0, 1.0]])])
    tris = np.array([[n, n + 1, n + 2]])

    def circumcircles(t):
        a, b, c = P[t[:, 0]], P[t[:, 1]], P[t[:, 2]]
        d = 2 * (a[:, 0] * (b[:, 1] - c[:, 1]) + b[:, 0] * (c[:, 1] - a[:, 1]) + c[:, 0] * (a[:, 1] - b[:, 1]))
        sa, sb, sc = (a ** 2).sum(1), (b ** 2).sum(1), (c ** 2).sum(1)
        ux = (sa * (b[:, 1] - c[:, 1]) + sb * (c[:, 1] - a[:, 1]) + sc * (a[:, 1] - b[:, 1])) / d
        uy = (sa * (c[:, 0] - b[:, 0]) + sb * (a[:, 0] - c[:, 0]) + sc * (b[:, 0] - a[:, 0])) / d
        u = np.stack([ux, uy], axis=1)
        return u, ((a - u) ** 2).sum(1)

    centres, radii2 = circumcircles(tris)
    for i in range(n):
        bad = ((centres - P[i]) ** 2).sum(1) < radii2 * (1 - 1e-12)
        edges = tris[bad][:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
        key = np.sort(edges, axis=1)
        _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        boundary = edges[counts[inverse.reshape(-1)] == 1]
        new = np.column_stack([boundary, np.full(len(boundary), i)])
        c_new, r_new = circumcircles(new)
        tris = np.vstack([tris[~bad], new])
        centres, radii2 = np.vstack([centres[~bad], c_new]), np.concatenate([radii2[~bad], r_new])
    return tris[(tris < n).all(axis=1)]


def blob(outline, cell):
    """Triangulate the polygon ``outline`` (K, 2): its edges resampled at spacing ``cell``, a
    hexagonal fill of spacing ``cell`` kept at least cell/2 inside, Delaunay of them all, and the
    triangles whose centroid lies outside the outline dropped. Lowest point moved to y = 0."""
    P = np.asarray(outline, np.float64)
    if abs(polygon_area(P)) <= 1e-12 * float(np.ptp(P, axis=0).max() ** 2 + 1e-300):
        raise ParamError("outline encloses no area; give a simple polygon 'x,y; x,y; ...' (m)")
    boundary = []
    for a, b in zip(P, np.roll(P, -1, axis=0)):
        k = max(1, int(math.ceil(np.linalg.norm(b - a) / cell)))
        boundary += [a + (b - a) * s / k for s in range(k)]
    boundary = np.array(boundary)
    lo, hi = P.min(axis=0), P.max(axis=0)
    rows = np.arange(lo[1], hi[1] + cell, cell * math.sqrt(3) / 2)
    fill = np.array([[x + 0.5 * cell * (r % 2), y] for r, y in enumerate(rows)
                     for x in np.arange(lo[0], hi[0] + cell, cell)])
    keep = inside(fill, P) & (distance_to_outline(fill, P) > 0.5 * cell)
    X = np.vstack([boundary, fill[keep]])
    tris = delaunay(X)
    tris = tris[inside(X[tris].mean(axis=1), P)]
    X = X - [0.0, X[:, 1].min()]
    return X, counter_clockwise(X, tris)


def load_npz(path):
    """A mesh of your own: an .npz with ``x`` (N, 2) rest positions (m) and ``triangles`` (T, 3)."""
    try:
        with np.load(path) as data:
            return np.asarray(data["x"], np.float64), np.asarray(data["triangles"], np.int64)
    except (OSError, KeyError, ValueError) as e:
        raise ParamError(f"mesh_file={path!r} could not be read as an .npz with arrays x and triangles ({e})") from None
