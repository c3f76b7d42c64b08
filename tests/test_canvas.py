"""The off-screen canvas: shapes land where the world coordinates say, exact inside, untouched
beyond their 1-px anti-aliasing band, and the same image whatever array type carries the input."""
import numpy as np
import pytest
import taichi as ti

import sandbox
from sandbox.canvas import Canvas

WHITE = (255, 255, 255)
RED = (255, 0, 0)
BLUE = (0, 0, 255)


_canvases = {}


def canvas(size=(100, 100), view=(0.0, 0.0, 10.0, 10.0), background=(1.0, 1.0, 1.0)):
    """A cleared canvas, 10 px per metre by default, world (0, 0) at the bottom-left corner.
    Shared between tests (kernels compile once per image), so read it before asking for another."""
    if (size, view) not in _canvases:
        _canvases[size, view] = Canvas(size, view)
    c = _canvases[size, view]
    c.clear(background)
    return c


def pixel_centres(c):
    """World x and y of every pixel centre, laid out like ``to_numpy()`` (row 0 at the top)."""
    j, i = np.mgrid[c.height - 1:-1:-1, 0:c.width]
    return c.pixel_to_world(i + 0.5, j + 0.5)


def segment_distance(x, y, a, b):
    """Distance from the points (x, y) to the segment ab, brute force in NumPy."""
    p = np.stack([x, y], axis=-1)
    a, b = np.asarray(a, float), np.asarray(b, float)
    t = np.clip(((p - a) @ (b - a)) / ((b - a) @ (b - a)), 0, 1)
    return np.linalg.norm(p - a - t[..., None] * (b - a), axis=-1)


def assert_colour(img, mask, colour):
    assert mask.any()
    np.testing.assert_array_equal(img[mask], np.broadcast_to(colour, img[mask].shape))


# --- coordinates -----------------------------------------------------------------------------------

def test_view_is_fitted_uniformly_and_centred():
    c = Canvas((200, 100), (0.0, 0.0, 10.0, 10.0))  # 10 px per metre, 50 px margins left and right
    assert c.scale == 10.0
    assert c.world_to_pixel(5.0, 5.0) == (100.0, 50.0)
    assert c.world_to_pixel(0.0, 0.0) == (50.0, 0.0)
    assert c.pixel_to_world(*c.world_to_pixel(3.25, 7.5)) == pytest.approx((3.25, 7.5))
    assert c.cursor_to_world(0.5, 1.0) == pytest.approx((5.0, 10.0))


def test_bad_size_view_and_arrays_are_refused():
    with pytest.raises(sandbox.ParamError, match="size"):
        Canvas(0, (0, 0, 1, 1))
    with pytest.raises(sandbox.ParamError, match="view"):
        Canvas(64, (0, 0, -1, 1))
    c = canvas()
    with pytest.raises(sandbox.ParamError, match="centers"):
        c.discs(np.zeros((3, 3)), 1.0, RED)
    with pytest.raises(sandbox.ParamError, match="radius"):
        c.discs(np.zeros((3, 2)), [1.0, 2.0], RED)
    with pytest.raises(sandbox.ParamError, match="indices"):
        c.discs(np.zeros((3, 2)), 1.0, RED, indices=[0, 3])
    with pytest.raises(sandbox.ParamError, match="edges"):
        c.segments(np.zeros((3, 2)), [[0, 3]], 0.1, RED)
    with pytest.raises(sandbox.ParamError, match="colormap"):
        c.scalar_field(np.zeros((4, 4)), (0, 0), 1.0, colormap="nope")


# --- discs and rings -------------------------------------------------------------------------------

def test_disc_is_exact_inside_and_untouched_beyond_its_band():
    c = canvas()
    centre, r = (3.3, 6.1), 1.2
    c.discs(np.array([centre]), r, (1.0, 0.0, 0.0))
    img = c.to_numpy()
    x, y = pixel_centres(c)
    d_px = np.hypot(x - centre[0], y - centre[1]) * c.scale
    r_px = r * c.scale
    assert_colour(img, d_px <= r_px - 1, RED)
    assert_colour(img, d_px >= r_px + 1, WHITE)
    i, j = (int(np.floor(v)) for v in c.world_to_pixel(*centre))
    assert tuple(img[c.height - 1 - j, i]) == RED


def test_y_is_up():
    c = canvas()
    c.discs([[5.0, 9.0]], 0.5, (1.0, 0.0, 0.0))
    rows = np.nonzero((c.to_numpy() != 255).any(axis=(1, 2)))[0]
    assert rows.max() < 20  # a disc near the top of the view is in the top rows of the image


def test_per_item_radius_and_colour_and_a_subset_of_indices():
    c = canvas()
    centres = np.array([[2.0, 2.0], [5.0, 5.0], [8.0, 8.0]])
    c.discs(centres, [0.5, 0.8, 1.0], [(1, 0, 0), (0, 1, 0), (0, 0, 1)], indices=[0, 2])
    img = c.to_numpy()
    x, y = pixel_centres(c)
    d = [np.hypot(x - cx, y - cy) * c.scale for cx, cy in centres]
    assert_colour(img, d[0] <= 4, RED)
    assert_colour(img, d[2] <= 9, BLUE)
    assert_colour(img, (d[0] >= 6) & (d[2] >= 11), WHITE)  # disc 1 is not in indices


def test_ring_is_an_outline_with_a_background_hole():
    c = canvas()
    r, w = 3.0, 0.4  # metres: 30 px radius, 4 px stroke
    c.rings([[5.0, 5.0]], r, w, (1.0, 0.0, 0.0))
    img = c.to_numpy()
    x, y = pixel_centres(c)
    d = np.hypot(x - 5.0, y - 5.0) * c.scale
    assert_colour(img, np.abs(d - 30) <= 2 - 1, RED)
    assert_colour(img, np.abs(d - 30) >= 2 + 1, WHITE)


def test_tiny_discs_keep_a_one_pixel_diameter():
    c = canvas()
    c.discs([[5.05, 5.05]], 0.001, (0.0, 0.0, 0.0))  # 0.01 px radius, centred on a pixel centre
    img = c.to_numpy()
    assert tuple(img[c.height - 1 - 50, 50]) == (0, 0, 0)


# --- segments and lines ----------------------------------------------------------------------------

def test_segment_is_exact_near_its_axis_and_untouched_beyond_half_width_plus_one_pixel():
    c = canvas()
    a, b, width = (2.0, 2.0), (8.0, 5.0), 0.4  # 4 px wide
    c.segments(np.array([(9.0, 9.0), a, b]), np.array([[1, 2]]), width, (1.0, 0.0, 0.0))
    img = c.to_numpy()
    d = segment_distance(*pixel_centres(c), a, b) * c.scale
    assert_colour(img, d <= 2 - 1, RED)
    assert_colour(img, d >= 2 + 1, WHITE)


def test_thin_segments_stay_visible():
    c = canvas()
    c.segments(np.array([[1.0, 3.0], [9.0, 4.0]]), [[0, 1]], 0.0, (0.0, 0.0, 0.0))
    img = c.to_numpy()
    darkest_per_column = img[..., 0].min(axis=0)[12:88]
    assert (darkest_per_column <= 128).all()  # every column along the line has a pixel half covered


def test_lines_draw_the_same_capsules_as_segments():
    pts = np.array([[1.0, 1.0], [4.0, 8.0], [9.0, 2.0]])
    edges = np.array([[0, 1], [1, 2]])
    c = canvas()
    c.segments(pts, edges, [0.2, 0.5], [(1, 0, 0), (0, 0, 1)])
    by_edges = c.to_numpy()
    c = canvas()
    c.lines(pts[edges[:, 0]], pts[edges[:, 1]], [0.2, 0.5], [(1, 0, 0), (0, 0, 1)])
    np.testing.assert_array_equal(c.to_numpy(), by_edges)


# --- polygons --------------------------------------------------------------------------------------

L_SHAPE = np.array([[1.0, 1.0], [8.0, 1.0], [8.0, 3.0], [3.0, 3.0], [3.0, 8.0], [1.0, 8.0]])


def inside_rectangles(x, y, rects, margin):
    """Whether (x, y) lies in the union of the rectangles (x0, y0, x1, y1), grown by margin."""
    return np.any([(x > x0 - margin) & (x < x1 + margin) & (y > y0 - margin) & (y < y1 + margin)
                   for x0, y0, x1, y1 in rects], axis=0)


def test_non_convex_polygon_fills_its_inside_and_not_its_notch():
    c = canvas()
    c.polygon(L_SHAPE, (1.0, 0.0, 0.0))
    img = c.to_numpy()
    x, y = pixel_centres(c)
    rects = [(1, 1, 8, 3), (1, 1, 3, 8)]
    assert_colour(img, inside_rectangles(x, y, rects, -0.1), RED)  # 1 px inside the edges
    assert_colour(img, ~inside_rectangles(x, y, rects, 0.1), WHITE)  # 1 px outside them
    i, j = (int(v) for v in c.world_to_pixel(6.0, 6.0))  # the notch of the L
    assert tuple(img[c.height - 1 - j, i]) == WHITE


def test_polygons_draws_many_polygons_with_their_own_colours_in_either_orientation():
    c = canvas()
    triangle = np.array([[5.0, 5.0], [9.0, 5.0], [9.0, 9.0]])[::-1]  # clockwise
    points = np.concatenate([L_SHAPE, triangle])
    c.polygons(points, [0, 6], [6, 3], [(1, 0, 0), (0, 0, 1)])
    img = c.to_numpy()
    x, y = pixel_centres(c)
    assert_colour(img, inside_rectangles(x, y, [(1.1, 1.1, 7.9, 2.9)], 0), RED)
    assert_colour(img, (x > 6.0) & (x < 8.8) & (y > 5.1) & (y < x - 1.2), BLUE)
    with pytest.raises(sandbox.ParamError, match="at least 3"):
        c.polygons(points, [0, 7], [6, 3], (1, 0, 0))


def test_polygon_with_very_many_edges_on_one_row():
    plain = np.array([[2.0, 2.0], [8.0, 2.0], [8.0, 6.0], [2.0, 6.0]])
    bottom = np.stack([np.linspace(2.0, 8.0, 101), np.full(101, 2.0)], axis=1)  # 100 edges in a row
    subdivided = np.concatenate([bottom, plain[2:]])
    c = canvas()
    c.polygon(plain, (1.0, 0.0, 0.0))
    reference = c.to_numpy()
    c = canvas()
    c.polygon(subdivided, (1.0, 0.0, 0.0))
    np.testing.assert_allclose(c.to_numpy(), reference, atol=1)


# --- scalar fields ---------------------------------------------------------------------------------

def radial_field(cell=0.25, n=41, centre=(5.0, 5.0), radius=3.0):
    """Node values radius - |p - centre| on an n x n grid from the origin: zero on the circle."""
    g = np.arange(n) * cell
    gx, gy = np.meshgrid(g, g, indexing="ij")
    return radius - np.hypot(gx - centre[0], gy - centre[1])


def test_scalar_field_with_iso_fills_inside_keeps_outside_and_draws_the_contour_at_the_radius():
    c = canvas(background=(0.0, 0.0, 1.0))
    c.scalar_field(radial_field(), (0.0, 0.0), 0.25, "gray", vmin=-3.0, vmax=3.0, iso=0.0,
                   iso_color=(1.0, 0.0, 0.0), iso_width_px=1.5)
    img = c.to_numpy().astype(int)
    x, y = pixel_centres(c)
    d = np.hypot(x - 5.0, y - 5.0) * c.scale  # contour at 30 px
    inside = d <= 30 - 0.75 - 1
    grey = np.clip(np.round((3.0 - d / c.scale + 3.0) / 6.0 * 255), 0, 255)
    assert (img[inside] == img[inside][:, :1]).all()  # grey: r = g = b
    assert np.abs(img[inside][:, 0] - grey[inside]).max() <= 5  # bilinear cone, 0.3 m at the tip
    assert_colour(img, d >= 30 + 0.75 + 1, BLUE)
    assert_colour(img, np.abs(d - 30) <= 0.2, RED)


def test_scalar_field_colours_every_pixel_of_its_grid_only():
    c = canvas()
    c.scalar_field(np.full((5, 5), 0.5), (2.0, 2.0), 1.0, "viridis")  # covers x, y in [2, 6]
    img = c.to_numpy()
    x, y = pixel_centres(c)
    on_grid = (x > 2) & (x < 6) & (y > 2) & (y < 6)
    assert_colour(img, on_grid, img[on_grid][0])
    assert tuple(img[on_grid][0]) != WHITE
    assert_colour(img, ~on_grid, WHITE)


def test_scalar_field_below_iso_opaque_when_asked():
    c = canvas(background=(0.0, 0.0, 1.0))
    c.scalar_field(radial_field(), (0.0, 0.0), 0.25, "viridis", -3.0, 3.0, iso=0.0, below_iso_transparent=False)
    img = c.to_numpy()
    assert not (img == BLUE).all(axis=-1).any()  # the whole grid is coloured, outside included


# --- array types -----------------------------------------------------------------------------------

def separate_shapes(dtype):
    """Positions on a grid, far apart (overlapping items may race), exactly representable in f32."""
    g = np.linspace(1.0, 9.0, 5)
    centres = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2) + 0.013
    return centres.astype(np.float32).astype(dtype)


def draw_all(c, centres, edges, ends, radius, triangle):
    c.discs(centres, radius, (0.9, 0.2, 0.1))
    c.segments(ends, edges, 0.15, (0.1, 0.3, 0.8))
    c.polygon(triangle, (0.2, 0.7, 0.2))
    return c.to_numpy()


def inputs(dtype):
    centres = separate_shapes(dtype)
    ends = (centres + np.array([0.6, 0.4], dtype=np.float32)).astype(dtype)
    edges = np.stack([np.arange(25), np.roll(np.arange(25), -1)], axis=1)[[0, 6, 12, 18]]
    radius = np.linspace(0.2, 0.7, 25).astype(np.float32).astype(dtype)
    return centres, edges, ends, radius, ends[[0, 6, 10]]


def as_ndarray(a, dtype):
    out = ti.ndarray(dtype, a.shape)
    out.from_numpy(a)
    return out


def test_f32_inputs_on_f64_runtime_and_ndarrays_give_identical_images():
    reference = draw_all(canvas(), *inputs(np.float64))
    assert (reference != 255).any()
    np.testing.assert_array_equal(draw_all(canvas(), *inputs(np.float32)), reference)
    for dtype, np_dtype in ((ti.f64, np.float64), (ti.f32, np.float32)):
        centres, edges, ends, radius, triangle = inputs(np_dtype)
        image = draw_all(canvas(), as_ndarray(centres, dtype), as_ndarray(edges.astype(np.int32), ti.i32),
                         as_ndarray(ends, dtype), as_ndarray(radius, dtype), as_ndarray(triangle, dtype))
        np.testing.assert_array_equal(image, reference)


def test_taichi_fields_are_accepted_as_inputs():
    centres, *rest = inputs(np.float64)
    reference = draw_all(canvas(), centres, *rest)
    field = ti.Vector.field(2, float, shape=centres.shape[0])
    field.from_numpy(centres)
    np.testing.assert_array_equal(draw_all(canvas(), field, *rest), reference)


def test_ti_gui_shows_the_same_image():
    c = canvas((64, 48))
    c.discs([[2.0, 8.0]], 1.0, (1.0, 0.0, 0.0))
    gui = ti.GUI("test", res=(64, 48), show_gui=False)
    gui.set_image(c.image.to_numpy())
    shown = np.flipud(gui.get_image()[..., :3].transpose(1, 0, 2))  # [i, j] with j up -> rows
    np.testing.assert_allclose(shown * 255, c.to_numpy(), atol=1)


def test_bench_figures_are_well_formed():
    from sandbox.bench_render import canvas_figures
    figures = canvas_figures(repeats=1)
    assert [f["name"] for f in figures][0] == "canvas frame"
    assert all(set(f) == {"name", "value", "unit", "note"} and f["value"] > 0 for f in figures)
