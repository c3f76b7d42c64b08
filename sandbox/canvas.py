"""The off-screen canvas: anti-aliased discs, rings, segments, polygons and scalar fields, drawn into
an RGB image by Taichi kernels and read back once per frame.

Geometry is given in world metres (y up). The view rectangle is fitted uniformly into the image, so
a world point maps to pixel coordinates by one scale and one offset::

    px = x * scale + ox,    py = y * scale + oy          (scale in pixels per metre)

Pixel (i, j) covers [i, i + 1) x [j, j + 1) in pixel coordinates, its centre is (i + 0.5, j + 0.5)
and j = 0 is the bottom row, the convention of ``ti.GUI.set_image``.

Every shape is a signed distance sd (in pixels, negative inside) evaluated at pixel centres; a
pixel's coverage is clamp(0.5 - sd, 0, 1), a 1-px anti-aliasing band, and colours are composited
"over" the image with the coverage as alpha. Kernels run in parallel over items, each item looping
over its own pixels, so a frame costs one kernel launch per call whatever the count. Where items of
one call overlap, their blends may race and their order vary from run to run; a single item is
exact, and calls are composited in order.

Array arguments are NumPy arrays, scalar ``ti.ndarray``s (used in place) or Taichi fields and vector
ndarrays (copied once with ``to_numpy``). Per-item arguments (radius, width, colour) are either one
value for all items or an array with one value per item.
"""
import numpy as np
import taichi as ti

from .errors import ParamError
from .runtime import ensure_init, np_float

#: Thinnest stroke drawn, in pixels: rings, segments and disc diameters below it are widened so
#: that thin springs and small particles stay visible.
MIN_STROKE_PX = 1.0

#: Polygon edges gathered per pixel row; a row that meets more scans all of its polygon's edges.
MAX_ROW_EDGES = 32

#: Colour maps as a few colours evenly spaced from 0 to 1, interpolated linearly (see _colormap_table).
COLORMAPS = {
    # Samples of matplotlib's viridis (perceptually uniform, colour-blind safe).
    "viridis": ((0.267, 0.005, 0.329), (0.279, 0.175, 0.483), (0.230, 0.322, 0.546),
                (0.173, 0.449, 0.558), (0.128, 0.567, 0.551), (0.158, 0.684, 0.502),
                (0.369, 0.789, 0.383), (0.678, 0.864, 0.190), (0.993, 0.906, 0.144)),
    # Samples of matplotlib's coolwarm (diverging: blue below the middle, red above).
    "coolwarm": ((0.230, 0.299, 0.754), (0.384, 0.510, 0.918), (0.554, 0.690, 0.996),
                 (0.724, 0.815, 0.976), (0.867, 0.864, 0.863), (0.960, 0.767, 0.674),
                 (0.957, 0.598, 0.477), (0.865, 0.371, 0.296), (0.706, 0.016, 0.150)),
    "gray": ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0)),
}

# Colours are not geometry: they are f32 whatever the runtime's precision (see Canvas.image).
_rgb = ti.types.vector(3, ti.f32)


# --- signed distances and compositing (pixel units) ------------------------------------------------

@ti.func
def _ring_sd(p, c, m, h):
    """Signed distance from p to the ring of centre c, mid-radius m and half-width h:
    sd = | |p - c| - m | - h. A disc of radius r is the ring with m = 0 and h = r."""
    return ti.abs((p - c).norm() - m) - h


@ti.func
def _from_segment(p, a, b):
    """Vector to p from the nearest point of segment ab: p - a - t (b - a) with
    t = clamp((p - a).(b - a) / |b - a|^2, 0, 1)."""
    ab = b - a
    t = ti.math.clamp((p - a).dot(ab) / ti.max(ab.dot(ab), 1e-12), 0.0, 1.0)
    return p - a - t * ab


@ti.func
def _capsule_sd(p, a, b, h):
    """Signed distance from p to the capsule of half-width h around segment ab:
    sd = |p - nearest point of ab| - h."""
    return _from_segment(p, a, b).norm() - h


@ti.func
def _polygon_edge(p, a, b, d2, s):
    """One edge a-b of a polygon's signed distance at p: d2 = min(d2, |p - nearest point of ab|^2),
    and s flips when the ray from p towards +x crosses ab (a.y <= p.y < b.y with p left of a->b, or
    b.y <= p.y < a.y with p right of it: half-open in y, so a shared vertex counts once). Over all
    edges, sd = s sqrt(d2) with s = -1 inside by the even-odd rule: convex or not, either
    orientation."""
    q = _from_segment(p, a, b)
    above_a = p.y >= a.y
    below_b = p.y < b.y
    left = (b.x - a.x) * (p.y - a.y) > (b.y - a.y) * (p.x - a.x)
    if (above_a and below_b and left) or (not above_a and not below_b and not left):
        s = -s
    return ti.min(d2, q.dot(q)), s


@ti.func
def _coverage(sd):
    """Fraction of a pixel covered by a shape whose signed distance at the pixel centre is sd
    pixels: a = clamp(0.5 - sd, 0, 1), a 1-px anti-aliasing band."""
    return ti.math.clamp(0.5 - sd, 0.0, 1.0)


@ti.func
def _blend(image: ti.types.ndarray(), i, j, color, alpha):
    """'Over' compositing: c = c_dst + a (c_src - c_dst). Items running in parallel may race on a
    pixel they share: for an image that is acceptable, and within one item every pixel is written
    once, so a single item is exact. (A plain store: `+=` would compile to an atomic add.)"""
    c = image[i, j]
    image[i, j] = c + ti.cast(alpha, ti.f32) * (color - c)


# --- reading the arguments -------------------------------------------------------------------------

@ti.func
def _pixel_of(points: ti.template(), i, scale, ox, oy):
    """Pixel coordinates of world point points[i]: (x scale + ox, y scale + oy), in ``float``."""
    return ti.Vector([ti.cast(points[i, 0], float) * scale + ox, ti.cast(points[i, 1], float) * scale + oy])


@ti.func
def _item(values: ti.template(), i):
    """Item i's value: values[i] with one value per item, values[0] when one value serves all."""
    return ti.cast(values[i % values.shape[0]], float)


@ti.func
def _color(colors: ti.template(), i):
    """Item i's RGB colour from colors, of shape (n, 3) or (1, 3) for all items."""
    k = i % colors.shape[0]
    return ti.Vector([colors[k, 0], colors[k, 1], colors[k, 2]], dt=ti.f32)


@ti.func
def _span(lo, hi, first, last):
    """Index range [i0, i1) of the pixels whose centres i + 0.5 lie in [lo, hi) (pixel coordinates),
    within [first, last): i0 = ceil(lo - 0.5), i1 = ceil(hi - 0.5), clipped. Half-open, so adjacent
    ranges share no pixel. Clipping the floats first keeps huge coordinates from overflowing the
    integer conversion; clipping the integers again keeps a NaN from drawing outside the image."""
    i0 = ti.cast(ti.math.clamp(ti.ceil(lo - 0.5), first, last), ti.i32)
    i1 = ti.cast(ti.math.clamp(ti.ceil(hi - 0.5), first, last), ti.i32)
    return ti.math.clamp(i0, first, last), ti.math.clamp(i1, first, last)


# --- kernels: one launch per call, parallel over items, each item over its own pixels --------------
# Items loop over their pixels row by row; circles and capsules cut each row to the span that the
# shape can reach, polygons scan their bounding box against the edges near each row. Indices are checked in Python for NumPy input;
# kernels skip out-of-range ones (from a ti.ndarray) rather than read outside an array.

@ti.kernel
def _fill(image: ti.types.ndarray(), color: _rgb):
    for i, j in image:
        image[i, j] = color


@ti.kernel
def _draw_circles(image: ti.types.ndarray(), centers: ti.types.ndarray(), radius: ti.types.ndarray(),
                  width: ti.types.ndarray(), colors: ti.types.ndarray(), indices: ti.types.ndarray(),
                  scale: float, ox: float, oy: float, filled: ti.template()):
    for k in range(indices.shape[0]):
        i = indices[k]
        if 0 <= i < centers.shape[0]:
            c = _pixel_of(centers, i, scale, ox, oy)
            r = _item(radius, i) * scale
            m, h = 0.0, 0.0
            if ti.static(filled):  # a disc of radius r is the ring of mid-radius 0, half-width r
                h = ti.max(r, 0.5 * MIN_STROKE_PX)
            else:
                m, h = r, 0.5 * ti.max(_item(width, i) * scale, MIN_STROKE_PX)
            color = _color(colors, i)
            reach = m + h + 0.5  # coverage is 0 farther than this from the centre
            y0, y1 = _span(c.y - reach, c.y + reach, 0, image.shape[1])
            for y in range(y0, y1):
                dy = y + 0.5 - c.y
                half_chord = ti.sqrt(ti.max(reach * reach - dy * dy, 0.0))
                x0, x1 = _span(c.x - half_chord, c.x + half_chord, 0, image.shape[0])
                for x in range(x0, x1):
                    a = _coverage(_ring_sd(ti.Vector([x + 0.5, y + 0.5]), c, m, h))
                    if a > 0.0:
                        _blend(image, x, y, color, a)


@ti.kernel
def _draw_capsules(image: ti.types.ndarray(), tails: ti.types.ndarray(), heads: ti.types.ndarray(),
                   edges: ti.types.ndarray(), width: ti.types.ndarray(), colors: ti.types.ndarray(),
                   scale: float, ox: float, oy: float):
    for k in range(edges.shape[0]):
        ia, ib = edges[k, 0], edges[k, 1]
        if 0 <= ia < tails.shape[0] and 0 <= ib < heads.shape[0]:
            a = _pixel_of(tails, ia, scale, ox, oy)
            b = _pixel_of(heads, ib, scale, ox, oy)
            h = 0.5 * ti.max(_item(width, k) * scale, MIN_STROKE_PX)
            color = _color(colors, k)
            reach = h + 0.5  # coverage is 0 farther than this from the segment
            u = (b - a) / ti.max((b - a).norm(), 1e-12)
            y0, y1 = _span(ti.min(a.y, b.y) - reach, ti.max(a.y, b.y) + reach, 0, image.shape[1])
            for y in range(y0, y1):
                lo, hi = ti.min(a.x, b.x) - reach, ti.max(a.x, b.x) + reach
                if ti.abs(u.y) > 1e-6:  # also within the strip |(p - a) x u| <= reach along the line
                    x_line = a.x + (y + 0.5 - a.y) * u.x / u.y
                    lo, hi = ti.max(lo, x_line - reach / ti.abs(u.y)), ti.min(hi, x_line + reach / ti.abs(u.y))
                x0, x1 = _span(lo, hi, 0, image.shape[0])
                for x in range(x0, x1):
                    cov = _coverage(_capsule_sd(ti.Vector([x + 0.5, y + 0.5]), a, b, h))
                    if cov > 0.0:
                        _blend(image, x, y, color, cov)


@ti.kernel
def _draw_polygons(image: ti.types.ndarray(), points: ti.types.ndarray(), starts: ti.types.ndarray(),
                   counts: ti.types.ndarray(), colors: ti.types.ndarray(),
                   scale: float, ox: float, oy: float):
    for q in range(starts.shape[0]):
        start, count = starts[q], counts[q]
        if start >= 0 and count >= 3 and start + count <= points.shape[0]:
            last = start + count - 1
            lo = _pixel_of(points, start, scale, ox, oy)
            hi = lo
            for k in range(start + 1, start + count):
                p = _pixel_of(points, k, scale, ox, oy)
                lo, hi = ti.min(lo, p), ti.max(hi, p)
            color = _color(colors, q)
            x0, x1 = _span(lo.x - 0.5, hi.x + 0.5, 0, image.shape[0])
            y0, y1 = _span(lo.y - 0.5, hi.y + 0.5, 0, image.shape[1])
            for y in range(y0, y1):
                # Edge k runs from vertex k to vertex k - 1. Only edges within 0.5 px of the row
                # matter: a pixel centre's ray crosses only edges spanning its height, and where the
                # nearest edge is farther than 0.5 px, coverage is 0 or 1 whatever the distance.
                row = ti.Vector.zero(ti.i32, MAX_ROW_EDGES)
                n = 0
                b = _pixel_of(points, last, scale, ox, oy)
                for k in range(start, start + count):
                    a = _pixel_of(points, k, scale, ox, oy)
                    if ti.min(a.y, b.y) - 0.5 <= y + 0.5 <= ti.max(a.y, b.y) + 0.5:
                        if n < MAX_ROW_EDGES:
                            row[n] = k
                        n += 1
                    b = a
                gathered = n <= MAX_ROW_EDGES  # else this row meets very many edges: scan them all
                for x in range(x0, x1):
                    p = ti.Vector([x + 0.5, y + 0.5])
                    d2, s = float(1e30), 1.0
                    for e in range(n if gathered else count):
                        k = start + e
                        if gathered:
                            k = row[e]
                        d2, s = _polygon_edge(p, _pixel_of(points, k, scale, ox, oy),
                                              _pixel_of(points, last if k == start else k - 1, scale, ox, oy), d2, s)
                    cov = _coverage(s * ti.sqrt(d2))
                    if cov > 0.0:
                        _blend(image, x, y, color, cov)


@ti.func
def _bilinear(f00, f10, f01, f11, u, v):
    """Bilinear interpolation in a cell of corner values f00, f10, f01, f11 at (u, v) in [0, 1]^2:
    f = (1-u)(1-v) f00 + u(1-v) f10 + (1-u)v f01 + uv f11, and its exact gradient in cell units,
    df/d(u, v) = ((1-v)(f10-f00) + v(f11-f01), (1-u)(f01-f00) + u(f11-f10))."""
    f = (1 - u) * (1 - v) * f00 + u * (1 - v) * f10 + (1 - u) * v * f01 + u * v * f11
    grad = ti.Vector([(1 - v) * (f10 - f00) + v * (f11 - f01), (1 - u) * (f01 - f00) + u * (f11 - f10)])
    return f, grad


@ti.func
def _colormap(lut: ti.template(), t):
    """Colour at t in [0, 1] of a lookup table of L colours evenly spaced from 0 to 1: the nearest,
    lut[round(t (L - 1))]."""
    return _color(lut, ti.cast(ti.math.clamp(t, 0.0, 1.0) * (lut.shape[0] - 1) + 0.5, ti.i32))


@ti.kernel
def _draw_scalar_field(image: ti.types.ndarray(), values: ti.types.ndarray(), lut: ti.types.ndarray(),
                       x0: float, y0: float, cell: float, vmin: float, vmax: float,
                       iso: float, iso_color: _rgb, iso_half: float,
                       with_iso: ti.template(), clip_below: ti.template()):
    # (x0, y0): pixel coordinates of node (0, 0); cell: node spacing in pixels. Parallel over the
    # grid's cells, each over the pixels whose centres it holds (no two cells share one), reading
    # its four node values once.
    for i, j in ti.ndrange(values.shape[0] - 1, values.shape[1] - 1):
        f00, f10 = ti.cast(values[i, j], float), ti.cast(values[i + 1, j], float)
        f01, f11 = ti.cast(values[i, j + 1], float), ti.cast(values[i + 1, j + 1], float)
        cx, cy = x0 + i * cell, y0 + j * cell  # the cell's corner (i, j), pixel coordinates
        xa, xb = _span(cx, cx + cell, 0, image.shape[0])
        ya, yb = _span(cy, cy + cell, 0, image.shape[1])
        for y in range(ya, yb):
            for x in range(xa, xb):
                f, grad = _bilinear(f00, f10, f01, f11, (x + 0.5 - cx) / cell, (y + 0.5 - cy) / cell)
                color = _colormap(lut, (f - vmin) / (vmax - vmin))
                if ti.static(not with_iso):
                    _blend(image, x, y, color, 1.0)
                else:
                    # Distance to the contour f = iso, to first order: (f - iso) / |grad f|, in pixels.
                    dist = (f - iso) / ti.max(grad.norm() / cell, 1e-12)
                    fill = 1.0
                    if ti.static(clip_below):
                        fill = _coverage(-dist)
                    if fill > 0.0:
                        _blend(image, x, y, color, fill)
                    line = _coverage(ti.abs(dist) - iso_half)
                    if line > 0.0:
                        _blend(image, x, y, iso_color, line)


@ti.kernel
def _to_rgb8(image: ti.types.ndarray(), out: ti.types.ndarray()):
    # out is (height, width, 3) with row 0 at the top: image row j goes to out row height - 1 - j.
    for i, j in image:
        c = ti.math.clamp(image[i, j], 0.0, 1.0) * 255.0 + 0.5
        for k in ti.static(range(3)):
            out[image.shape[1] - 1 - j, i, k] = ti.cast(c[k], ti.u8)


# --- the canvas ------------------------------------------------------------------------------------

class Canvas:
    """An off-screen RGB image of ``size`` pixels showing the world rectangle ``view``.

    size: an int (square) or (width, height) in pixels.
    view: (xmin, ymin, xmax, ymax) in metres, y up, fitted uniformly (square pixels) and centred.

    ``canvas.image`` is the image, a Taichi ndarray of RGB vectors of shape (width, height), j = 0
    at the bottom (``canvas.image.to_numpy()`` is ready for ``ti.GUI.set_image``); ``canvas.scale``
    is pixels per metre.
    """

    def __init__(self, size, view):
        ensure_init()
        self.width, self.height = _image_size(size)
        self.view = _view_rect(view)
        xmin, ymin, xmax, ymax = self.view
        self.scale = min(self.width / (xmax - xmin), self.height / (ymax - ymin))
        self._ox = 0.5 * self.width - 0.5 * (xmin + xmax) * self.scale
        self._oy = 0.5 * self.height - 0.5 * (ymin + ymax) * self.scale
        # f32 on purpose, even in an f64 runtime: colours end as 8 bits, so f32 loses nothing,
        # halves the memory traffic of every blend and is what ti.GUI copies to the screen anyway.
        # An ndarray, not a field: kernels take it as an argument and compile once for every canvas
        # (a field is a compile-time constant: each new canvas would recompile them, ~1.5 s).
        self.image = ti.ndarray(ti.types.vector(3, ti.f32), shape=(self.width, self.height))
        self.clear()

    # -- coordinates --

    def world_to_pixel(self, x, y):
        """Pixel coordinates (px, py) of the world point (x, y): px = x scale + ox, py = y scale + oy.

        Pixel (i, j) = (floor(px), floor(py)) contains the point, j counted from the bottom (row
        height - 1 - j of ``to_numpy()``). Works element-wise on arrays.
        """
        return x * self.scale + self._ox, y * self.scale + self._oy

    def pixel_to_world(self, px, py):
        """World point (x, y) at pixel coordinates (px, py): the inverse of :meth:`world_to_pixel`."""
        return (px - self._ox) / self.scale, (py - self._oy) / self.scale

    def cursor_to_world(self, u, v):
        """World point under ti.GUI's cursor position (u, v), both in [0, 1] with v up."""
        return self.pixel_to_world(u * self.width, v * self.height)

    # -- drawing --

    def clear(self, color=(1.0, 1.0, 1.0)):
        """Fill the whole image with one RGB colour."""
        _fill(self.image, _rgb(*_single_color(color, "color")))

    def discs(self, centers, radius, color, indices=None):
        """Anti-aliased filled discs.

        centers: (N, 2) metres; radius: metres, one or (N,); color: RGB (3,) or (N, 3);
        indices: optional int array of the items to draw (per-item values stay indexed by item).
        """
        self._circles(centers, radius, None, color, indices, disc=True)

    def rings(self, centers, radius, width, color, indices=None):
        """Anti-aliased circle outlines of mid-line ``radius`` and stroke ``width`` (metres, at least
        MIN_STROKE_PX); per-item arguments and ``indices`` as in :meth:`discs`."""
        self._circles(centers, radius, width, color, indices, disc=False)

    def _circles(self, centers, radius, width, color, indices, disc):
        centers = _points(centers, "centers")
        n = centers.shape[0]
        radius = _per_item(radius, n, "radius")
        # Discs have no stroke: their radius stands in for the width, which the kernel ignores.
        width = radius if disc else _per_item(width, n, "width")
        indices = _indices(indices, n)
        if indices.shape[0] == 0:
            return
        _draw_circles(self.image, centers, radius, width, _colors(color, n, "color"), indices,
                      self.scale, self._ox, self._oy, disc)

    def segments(self, points, edges, width, color):
        """Anti-aliased capsules between points[edges[k, 0]] and points[edges[k, 1]].

        points: (N, 2) metres; edges: (M, 2) ints; width: metres (at least MIN_STROKE_PX), one or
        (M,); color: (3,) or (M, 3). Spring networks pass their positions and edge list as they are.
        """
        points = _points(points, "points")
        edges = _index_pairs(edges, points.shape[0], "edges")
        self._capsules(points, points, edges, width, color)

    def lines(self, a, b, width, color):
        """Anti-aliased capsules from a[k] to b[k]: a and b are (M, 2) metres; width and color as in
        :meth:`segments`."""
        a, b = _points(a, "a"), _points(b, "b")
        if a.shape != b.shape:
            raise ParamError(f"lines: a has shape {tuple(a.shape)} but b has {tuple(b.shape)}; give one end each")
        k = np.arange(a.shape[0], dtype=np.int32)
        self._capsules(a, b, np.stack([k, k], axis=1), width, color)

    def _capsules(self, tails, heads, edges, width, color):
        m = edges.shape[0]
        if m == 0:
            return
        _draw_capsules(self.image, tails, heads, edges, _per_item(width, m, "width"),
                       _colors(color, m, "color"), self.scale, self._ox, self._oy)

    def polygon(self, points, color):
        """One filled, anti-aliased polygon, convex or not (even-odd rule): points (K, 2) metres."""
        points = _points(points, "points")
        self.polygons(points, [0], [points.shape[0]], color)

    def polygons(self, points, starts, counts, colors):
        """Many filled polygons in one launch: polygon q has the vertices
        points[starts[q] : starts[q] + counts[q]] (at least 3); colors: (3,) or (Q, 3)."""
        points = _points(points, "points")
        starts, counts = _ints(starts, "starts"), _ints(counts, "counts")
        if starts.shape != counts.shape:
            raise ParamError(f"polygons: {starts.shape[0]} starts but {counts.shape[0]} counts; give one of each per polygon")
        if isinstance(starts, np.ndarray) and isinstance(counts, np.ndarray) and starts.size and (
                starts.min() < 0 or counts.min() < 3 or (starts + counts).max() > points.shape[0]):
            raise ParamError(f"polygons: each polygon needs at least 3 of the {points.shape[0]} points "
                             "(0 <= start, 3 <= count, start + count <= number of points)")
        if starts.shape[0] == 0:
            return
        _draw_polygons(self.image, points, starts, counts, _colors(colors, starts.shape[0], "colors"),
                       self.scale, self._ox, self._oy)

    def scalar_field(self, values, origin, cell, colormap="viridis", vmin=0.0, vmax=1.0, iso=None,
                     iso_color=None, iso_width_px=1.5, below_iso_transparent=True):
        """A grid of node values, bilinearly interpolated to the pixels and coloured by a colour map.

        values: (nx, ny), the value at world point origin + (i, j) * cell (cell in metres); pixels
        whose centres lie outside the grid's rectangle are untouched. colormap: a name in COLORMAPS
        or an (L, 3) table of colours; values map to it linearly from vmin to vmax (clamped).
        With ``iso``: an anti-aliased contour line of width ``iso_width_px`` pixels is drawn where
        f = iso, at the distance |f - iso| / |grad f| from each pixel, in ``iso_color`` (default:
        the colour map's colour at iso, darkened); with ``below_iso_transparent`` the pixels where
        f < iso are left as they were (anti-aliased at the contour), so a liquid's surface shows
        over its background.
        """
        values = _as_array(values, np_float())
        if len(values.shape) != 2 or min(values.shape) < 2:
            raise ParamError(f"scalar_field: values must be (nx, ny) with nx, ny >= 2, not {tuple(values.shape)}")
        if not cell > 0:
            raise ParamError(f"scalar_field: cell={cell!r} must be > 0 metres")
        if not vmax > vmin:
            raise ParamError(f"scalar_field: vmax={vmax!r} must be greater than vmin={vmin!r}")
        lut = _colormap_table(colormap)
        with_iso = iso is not None
        if not with_iso:
            iso, iso_color = 0.0, (0.0, 0.0, 0.0)  # unused: the kernel is compiled without the contour
        elif iso_color is None:
            t = np.clip((iso - vmin) / (vmax - vmin), 0.0, 1.0)
            iso_color = 0.55 * lut[round(t * (len(lut) - 1))]
        x0, y0 = self.world_to_pixel(float(origin[0]), float(origin[1]))
        _draw_scalar_field(self.image, values, lut, x0, y0, cell * self.scale, vmin, vmax, iso,
                           _rgb(*_single_color(iso_color, "iso_color")), 0.5 * iso_width_px,
                           with_iso, bool(below_iso_transparent))

    # -- reading back --

    def to_numpy(self):
        """The image as uint8 RGB of shape (height, width, 3), row 0 at the top (ready for a GIF).

        Converted by a kernel straight into the returned array: one pass, one read-back.
        """
        out = np.empty((self.height, self.width, 3), np.uint8)
        _to_rgb8(self.image, out)
        return out


# --- argument checks -------------------------------------------------------------------------------

def _image_size(size):
    pair = (size, size) if isinstance(size, (int, np.integer)) else tuple(size)
    if len(pair) != 2 or not all(isinstance(s, (int, np.integer)) and not isinstance(s, bool) and s >= 1 for s in pair):
        raise ParamError(f"size={size!r} is not allowed; give pixels as an int or (width, height) of ints >= 1")
    return int(pair[0]), int(pair[1])


def _view_rect(view):
    try:
        xmin, ymin, xmax, ymax = (float(v) for v in view)
    except (TypeError, ValueError):
        raise ParamError(f"view={view!r} is not allowed; give (xmin, ymin, xmax, ymax) in metres") from None
    if not (np.isfinite([xmin, ymin, xmax, ymax]).all() and xmax > xmin and ymax > ymin):
        raise ParamError(f"view={view!r} is not allowed; need finite xmin < xmax and ymin < ymax")
    return xmin, ymin, xmax, ymax


def _as_array(value, dtype):
    """A scalar ti.ndarray as it is (kernels read it in place); other Taichi containers (fields,
    vector ndarrays) copied with to_numpy; anything else as a contiguous NumPy array of dtype."""
    if isinstance(value, ti.lang._ndarray.ScalarNdarray):
        return value
    if hasattr(value, "to_numpy"):
        value = value.to_numpy()
    return np.ascontiguousarray(value, dtype=dtype)


def _points(value, name):
    points = _as_array(value, np_float())
    if isinstance(points, np.ndarray) and points.size == 0:
        points = points.reshape(0, 2)
    if len(points.shape) != 2 or points.shape[1] != 2:
        raise ParamError(f"{name} must be an (N, 2) array of points in metres, not shape {tuple(points.shape)}")
    return points


def _per_item(value, n, name):
    """A per-item scalar as an array of n values or of one value for all items (shape (1,))."""
    values = _as_array(value, np_float())
    if isinstance(values, np.ndarray):
        values = values.reshape(-1)
    if len(values.shape) != 1 or values.shape[0] not in (1, n):
        raise ParamError(f"{name} must be one value or one per item ({n}), not shape {tuple(values.shape)}")
    return values


def _colors(value, n, name):
    """Colours as an (n, 3) or, one for all items, a (1, 3) float32 array of RGB in [0, 1]."""
    colors = _as_array(value, np.float32)
    if isinstance(colors, np.ndarray):
        colors = colors.reshape(-1, 3) if colors.size % 3 == 0 and colors.size else colors
    if len(colors.shape) != 2 or colors.shape[1] != 3 or colors.shape[0] not in (1, n):
        raise ParamError(f"{name} must be one RGB colour or one per item ({n}), not shape {tuple(colors.shape)}")
    return colors


def _single_color(value, name):
    rgb = np.asarray(value, dtype=np.float64).reshape(-1)
    if rgb.shape != (3,):
        raise ParamError(f"{name}={value!r} is not an RGB colour; give three floats in [0, 1]")
    return tuple(float(c) for c in rgb)


def _ints(value, name):
    values = _as_array(value, np.int32)
    if len(values.shape) != 1:
        raise ParamError(f"{name} must be a 1-D int array, not shape {tuple(values.shape)}")
    return values


def _indices(indices, n):
    if indices is None:
        return np.arange(n, dtype=np.int32)
    indices = _ints(indices, "indices")
    if isinstance(indices, np.ndarray) and indices.size and (indices.min() < 0 or indices.max() >= n):
        raise ParamError(f"indices must lie in [0, {n}) for {n} items")
    return indices


def _index_pairs(value, n, name):
    pairs = _as_array(value, np.int32)
    if isinstance(pairs, np.ndarray) and pairs.size == 0:
        pairs = pairs.reshape(0, 2)
    if len(pairs.shape) != 2 or pairs.shape[1] != 2:
        raise ParamError(f"{name} must be an (M, 2) int array, not shape {tuple(pairs.shape)}")
    if isinstance(pairs, np.ndarray) and pairs.size and (pairs.min() < 0 or pairs.max() >= n):
        raise ParamError(f"{name} must index the {n} points: every entry in [0, {n})")
    return pairs


def _colormap_table(colormap, entries=256):
    """The colour map as a table of ``entries`` colours (RGB float32) from t = 0 to 1, linearly
    interpolated here once, so that kernels look up the nearest entry: one step per 8-bit level."""
    if isinstance(colormap, str):
        if colormap not in COLORMAPS:
            raise ParamError(f"colormap={colormap!r} is unknown; choose one of {', '.join(sorted(COLORMAPS))}")
        colormap = COLORMAPS[colormap]
    lut = np.asarray(colormap, dtype=np.float32)
    if lut.ndim != 2 or lut.shape[1] != 3 or lut.shape[0] < 2:
        raise ParamError(f"colormap must be a name or an (L, 3) table of at least 2 colours, not shape {lut.shape}")
    t, knots = np.linspace(0.0, 1.0, entries), np.linspace(0.0, 1.0, len(lut))
    return np.stack([np.interp(t, knots, lut[:, k]) for k in range(3)], axis=1).astype(np.float32)
