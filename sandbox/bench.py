"""``sandbox bench``: figures, not tests — throughput, scaling and ratios against references
timed in the same run. Medians of several repeats, because the machine is shared and noisy.

Each lesson may have ``bench.py`` with ``bench(quick=False)`` returning a list of figures,
``{"name", "value", "unit", "note"}`` (see :func:`figure`); ``sandbox bench core`` measures the
canvas, GIF encoding and the wall time of a whole render of the lesson whose scene declares
``RENDER_BENCH`` (see :func:`render_bench_lesson`).
"""
import os
import statistics
import subprocess
import sys
import tempfile
import time

from .timing import figure, interleaved_seconds, machine, median_ratio, median_seconds, substeps_per_second

__all__ = ["figure", "interleaved_seconds", "machine", "median_ratio", "median_seconds", "substeps_per_second",
           "core_figures", "lesson_figures", "run_bench"]


def render_bench_lesson():
    """The lesson whose render the core bench times: the first whose scene declares
    ``RENDER_BENCH``, else the first lesson."""
    from .registry import lessons, scene_class
    names = lessons()
    return next((name for name in names if scene_class(name).RENDER_BENCH), names[0])


def render_wall_times(lesson, repeats=3, frames=120):
    """Wall seconds of ``sandbox render LESSON --frames FRAMES`` in a fresh process: cold (an
    empty kernel cache) and warm (the cache that the cold run filled); medians."""
    cold, warm = [], []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            env = dict(os.environ, SANDBOX_KERNEL_CACHE=os.path.join(tmp, "cache"))
            cmd = [sys.executable, "-m", "sandbox.cli", "render", lesson, "--frames", str(frames),
                   "--out", os.path.join(tmp, "render.gif")]
            for bucket in (cold, warm):
                start = time.perf_counter()
                done = subprocess.run(cmd, env=env, capture_output=True, text=True)
                bucket.append(time.perf_counter() - start)
                if done.returncode != 0:
                    raise RuntimeError(f"{' '.join(cmd[2:])} failed: {done.stderr.strip()[-500:]}")
    return statistics.median(cold), statistics.median(warm)


def core_figures(quick=False):
    from . import bench_render
    figures = bench_render.canvas_figures(repeats=3 if quick else 7)
    figures += bench_render.gif_figures(repeats=3 if quick else 7)
    figures += bench_render.view3d_figures(repeats=3 if quick else 7)
    lesson, frames = render_bench_lesson(), 120
    cold, warm = render_wall_times(lesson, repeats=1 if quick else 3, frames=frames)
    figures.append(figure(f"render {lesson} --frames {frames}, cold cache", cold, "s", "target ≤ 15 s"))
    figures.append(figure(f"render {lesson} --frames {frames}, warm cache", warm, "s", "target ≤ 5 s"))
    return figures


def print_figures(title, figures, stream=None):
    stream = stream or sys.stdout
    print(f"\n## {title}", file=stream)
    for f in figures:
        note = f"  ({f['note']})" if f["note"] else ""
        print(f"  {f['name']:58s} {f['value']:>12.4g} {f['unit']}{note}", file=stream)
    stream.flush()


def lesson_figures(name, quick=False):
    """The figures of lesson ``name``'s bench.py, or an empty list where it has none."""
    from .registry import lesson_module
    module = lesson_module(name, "bench")
    return module.bench(quick=quick) if module is not None else []


def run_bench(lesson=None, quick=False):
    """Print the figures of ``lesson`` ("core" for the sandbox's own, None for everything)."""
    from .registry import lessons
    print(f"machine: {machine()}")
    results = {}
    if lesson in (None, "core"):
        results["core"] = core_figures(quick)
        print_figures("core", results["core"])
    names = lessons() if lesson is None else [] if lesson == "core" else [lesson]
    for name in names:
        figures = lesson_figures(name, quick)
        if figures:
            results[name] = figures
            print_figures(name, figures)
    return results
