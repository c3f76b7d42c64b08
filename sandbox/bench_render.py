"""Rendering figures for ``sandbox bench``: the canvas against ti.GUI, and GIF encoding.

Both scenes are made here from a fixed seed, 512 x 512 pixels, timed warm (kernels compiled).
"""
import os
import tempfile
import time

import numpy as np
import taichi as ti

from .timing import figure, median_seconds
from .canvas import Canvas
from .gif import GifWriter

SIZE = 512
ITEMS = 20_000
GUI_SEGMENTS = 1_000


def _scene(rng):
    """A canvas, 20,000 discs of radius 2-4 px and 20,000 segments 10 px long and 1 px wide."""
    canvas = Canvas(SIZE, (0.0, 0.0, 1.0, 1.0))
    px = 1.0 / canvas.scale
    discs = (rng.random((ITEMS, 2)), rng.uniform(2.0, 4.0, ITEMS) * px, rng.random((ITEMS, 3)))
    tails = rng.random((ITEMS, 2))
    angle = rng.uniform(0.0, 2.0 * np.pi, ITEMS)
    heads = tails + 10.0 * px * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    points = np.concatenate([tails, heads])
    edges = np.stack([np.arange(ITEMS), np.arange(ITEMS) + ITEMS], axis=1).astype(np.int32)
    return canvas, discs, (points, edges, px, (0.1, 0.1, 0.1))


def canvas_figures(repeats=7):
    """Median ms per frame of the canvas (discs + segments + read-back), and its cost per segment
    against ti.GUI's ``gui.lines`` drawing the same segments, measured in the same run."""
    canvas, discs, springs = _scene(np.random.default_rng(0))

    def frame():
        canvas.clear()
        canvas.discs(*discs)
        canvas.segments(*springs)
        canvas.to_numpy()

    frame_s = median_seconds(frame, repeats)
    ours_s = median_seconds(lambda: canvas.segments(*springs), repeats) / ITEMS

    points, edges = springs[0], springs[1][:GUI_SEGMENTS]
    gui = ti.GUI("bench", res=SIZE, show_gui=False)
    ends = [np.stack(canvas.world_to_pixel(*points[edges[:, k]].T), axis=1) / SIZE for k in (0, 1)]
    lines_s = median_seconds(lambda: gui.lines(ends[0], ends[1], radius=1, color=0x1A1A1A), repeats)

    def one_by_one():
        for a, b in zip(*ends):
            gui.line(a, b, radius=1, color=0x1A1A1A)

    line_s = median_seconds(one_by_one, repeats)
    gui.close()

    per_gui = lines_s / GUI_SEGMENTS
    balloons = _balloons(canvas, np.random.default_rng(2))
    polygons_s = median_seconds(lambda: canvas.polygons(*balloons), repeats)
    field = _liquid(canvas)
    field_s = median_seconds(lambda: canvas.scalar_field(*field, "viridis", -0.5, 0.3, iso=0.0), repeats)
    scene = f"{SIZE}x{SIZE}, {ITEMS:,} discs (r 2-4 px) + {ITEMS:,} segments (10 px, 1 px wide)"
    return [
        figure("canvas frame", frame_s * 1e3, "ms", f"{scene} + to_numpy, median of {repeats}; target ≤ 20 ms"),
        figure("canvas segment", ours_s * 1e6, "µs", f"segments() alone over {ITEMS:,} segments"),
        figure("ti.GUI segment, gui.lines", per_gui * 1e6, "µs", f"{GUI_SEGMENTS:,} of the same segments in one call"),
        figure("ti.GUI segment, gui.line", line_s / GUI_SEGMENTS * 1e6, "µs", "one call per segment"),
        figure("canvas speed-up per segment over gui.lines", per_gui / ours_s, "x",
               "target ≥ 50x; both anti-aliased"),
        figure("canvas polygons", polygons_s * 1e3, "ms", "200 balloons of 64 vertices, radius 20 px, one call"),
        figure("canvas scalar field", field_s * 1e3, "ms", f"{SIZE}x{SIZE} pixels from a 129x129 grid, with iso-contour"),
    ]


def _balloons(canvas, rng, count=200, vertices=64):
    """polygons() arguments: ``count`` circles of ``vertices`` vertices and radius 20 px."""
    angle = np.linspace(0.0, 2.0 * np.pi, vertices, endpoint=False)
    ring = 20.0 / canvas.scale * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    points = (rng.random((count, 1, 2)) + ring).reshape(-1, 2)
    return points, np.arange(count) * vertices, np.full(count, vertices), rng.random((count, 3))


def _liquid(canvas, nodes=129):
    """scalar_field() values, origin and cell: a wavy blob over the whole view."""
    g = np.linspace(0.0, 1.0, nodes)
    x, y = np.meshgrid(g, g, indexing="ij")
    return 0.3 - np.hypot(x - 0.5, y - 0.4) + 0.05 * np.sin(20.0 * x), (0.0, 0.0), 1.0 / (nodes - 1)


def _gif_frames(count=30):
    """Realistic canvas output: 2,000 coloured particles falling over a floor, ``count`` frames."""
    rng = np.random.default_rng(1)
    canvas = Canvas(SIZE, (0.0, 0.0, 1.0, 1.0))
    x = rng.random((2000, 2)) * [1.0, 0.8] + [0.0, 0.15]
    v = rng.normal(0.0, 0.004, (2000, 2))
    palette = np.array([(0.85, 0.45, 0.10), (0.20, 0.40, 0.80), (0.30, 0.65, 0.30)])
    colors = palette[rng.integers(0, 3, 2000)]
    floor = np.array([(0.0, 0.0), (1.0, 0.0), (1.0, 0.1), (0.0, 0.1)])
    frames = []
    for _ in range(count):
        x = x + v - [0.0, 0.003]
        canvas.clear((0.97, 0.96, 0.92))
        canvas.polygon(floor, (0.45, 0.40, 0.35))
        canvas.discs(x, 0.006, colors)
        frames.append(canvas.to_numpy())
    return frames


def gif_figures(repeats=3):
    """Median ms per 512 x 512 frame to quantise, encode and write a GIF of canvas output."""
    frames = _gif_frames()
    times, size = [], 0
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "bench.gif")
        for _ in range(repeats):
            start = time.perf_counter()
            with GifWriter(path, fps=30) as gif:
                for f in frames:
                    gif.append(f)
            times.append(time.perf_counter() - start)
            size = os.path.getsize(path)
    scene = f"{len(frames)} frames of 2,000 particles over a floor"
    return [
        figure("gif encode per frame", np.median(times) / len(frames) * 1e3, "ms",
               f"{SIZE}x{SIZE}, {scene}, median of {repeats}; target ≤ 15 ms"),
        figure("gif size per frame", size / len(frames) / 1e3, "kB", scene),
    ]


# --- the 3D view ------------------------------------------------------------------------------------
SURFACE_VERTICES = 224  # per side: 2 · 223² ≈ 100,000 triangles
SPHERES = 20_000


def _surface(n=SURFACE_VERTICES):
    """A wavy square sheet of n × n vertices (2 (n − 1)² triangles), 1 m across, 0.4 m up."""
    g = np.linspace(-0.5, 0.5, n)
    x, z = np.meshgrid(g, g, indexing="ij")
    y = 0.4 + 0.06 * np.sin(9.0 * x) * np.cos(7.0 * z)
    points = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    vid = np.arange(n * n).reshape(n, n)
    a, b, c, d = vid[:-1, :-1], vid[1:, :-1], vid[1:, 1:], vid[:-1, 1:]
    tris = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return points, tris


def view3d_figures(repeats=5, mplot3d=True):
    """Median ms per 512 x 512 frame of the 3D view (f32 in a bench process, 2x2 supersampling,
    read-back included): a ~100,000-triangle sheet filling about half the image with its ground
    shadow, and 20,000 spheres of 2-4 px radius; and the same sheet drawn by matplotlib's mplot3d
    (Agg, read-back included), timed in the same run."""
    from .view3d import Camera, View3D

    points, tris = _surface()
    camera = Camera(target=(0.0, 0.3, 0.0), distance=2.6, yaw=0.6, pitch=0.6, fov=40.0)
    view = View3D(SIZE, camera, ssaa=2, ground=0.0)
    colors = np.array([0.3, 0.55, 0.85])

    def sheet():
        view.clear()
        view.triangles(points, tris, colors)
        view.to_numpy()

    sheet_s = median_seconds(sheet, repeats)
    rng = np.random.default_rng(0)
    # 2-4 px radius at this camera: f r / z with f = 256 / tan 20° ≈ 703 px and z ≈ 2.6 m.
    f = camera.focal(SIZE)
    centres = rng.uniform(-0.6, 0.6, (SPHERES, 3)) + [0.0, 0.6, 0.0]
    depth = camera.project(centres, SIZE, SIZE)[2]
    radius = rng.uniform(2.0, 4.0, SPHERES) * depth / f
    sphere_colors = rng.random((SPHERES, 3))

    def spheres():
        view.clear()
        view.spheres(centres, radius, sphere_colors)
        view.to_numpy()

    spheres_s = median_seconds(spheres, repeats)
    out = [
        figure("3D view: sheet of triangles", sheet_s * 1e3, "ms",
               f"{SIZE}x{SIZE}, {len(tris):,} shaded triangles + ground shadow, ssaa 2, read-back; target ≤ 30 ms"),
        figure("3D view: spheres", spheres_s * 1e3, "ms",
               f"{SIZE}x{SIZE}, {SPHERES:,} impostor spheres of 2-4 px + shadows, ssaa 2, read-back; target ≤ 20 ms"),
    ]
    if mplot3d:
        mpl_s = _mplot3d_seconds(points, tris, camera)
        if mpl_s is not None:
            out.append(figure("mplot3d: the same sheet", mpl_s * 1e3, "ms", "plot_trisurf, Agg, 512x512, read-back"))
            out.append(figure("3D view speed-up over mplot3d", mpl_s / sheet_s, "x", "same triangles, same run"))
    return out


def _mplot3d_seconds(points, tris, camera, repeats=1):
    """Seconds per frame of matplotlib's mplot3d drawing the sheet (None without matplotlib)."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    fig = plt.figure(figsize=(5.12, 5.12), dpi=100)
    ax = fig.add_subplot(projection="3d")

    def frame():
        ax.cla()
        ax.plot_trisurf(points[:, 0], points[:, 2], points[:, 1], triangles=tris, color=(0.3, 0.55, 0.85),
                        shade=True, linewidth=0)
        ax.view_init(elev=np.degrees(camera.pitch), azim=np.degrees(camera.yaw))
        fig.canvas.draw()
        np.asarray(fig.canvas.buffer_rgba())

    seconds = median_seconds(frame, repeats)
    plt.close(fig)
    return seconds
