"""``sandbox bench``: figures, not tests — throughput, scaling and ratios against references
timed in the same run. Medians of several repeats, because the machine is shared and noisy.

Each lesson may have ``bench.py`` with ``bench(quick=False)`` returning a list of figures,
``{"name", "value", "unit", "note"}`` (see :func:`figure`); ``sandbox bench core`` measures the
canvas, GIF encoding and the wall time of a whole render.
"""
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import taichi as ti


def figure(name, value, unit, note=""):
    """One benchmark figure."""
    return {"name": name, "value": float(value), "unit": unit, "note": note}


def median_seconds(fn, repeats=5, warmup=1):
    """Median wall seconds of ``fn()`` over ``repeats`` runs after ``warmup`` untimed ones
    (``ti.sync()`` before each clock reading, so queued kernels are counted)."""
    for _ in range(warmup):
        fn()
    ti.sync()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        ti.sync()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def interleaved_seconds(runs, rounds=5, warmup=1):
    """Wall seconds of each of ``runs`` (name -> fn) in every round, a list per name: the runs are
    taken in turn, in reverse order every other round (A B, B A, ...), after ``warmup`` untimed
    rounds. A shared machine's speed drifts from one minute to the next; taken in turn, a drift
    falls on every run alike, so a ratio of two of them is read round by round (median_ratio)."""
    names = list(runs)
    for _ in range(warmup):
        for name in names:
            runs[name]()
    ti.sync()
    times = {name: [] for name in names}
    for r in range(rounds):
        for name in names if r % 2 == 0 else names[::-1]:
            start = time.perf_counter()
            runs[name]()
            ti.sync()
            times[name].append(time.perf_counter() - start)
    return times


def median_ratio(times, a, b):
    """The median over rounds of times[a] / times[b] (lists from interleaved_seconds)."""
    return statistics.median(x / y for x, y in zip(times[a], times[b]))


def substeps_per_second(scene, substeps=200, repeats=5):
    """Median substeps per wall second of ``scene.advance()`` (metrics and guard excluded)."""
    per_frame = max(1, int(getattr(scene.p, "substeps", 1)))
    frames = max(1, substeps // per_frame)

    def run():
        for _ in range(frames):
            scene.time += scene.advance()

    return frames * per_frame / median_seconds(run, repeats=repeats)


def machine():
    """The machine the figures were measured on, in one line."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    from .runtime import settings
    s = settings() or {}
    return (f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"Taichi {'.'.join(map(str, ti.__version__))}, arch {s.get('actual_arch', '?')}, "
            f"{s.get('precision', '?')}")


def render_wall_times(repeats=3, frames=120):
    """Wall seconds of ``sandbox render particles --frames 120`` in a fresh process: cold (an
    empty kernel cache) and warm (the cache that the cold run filled); medians."""
    cold, warm = [], []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            env = dict(os.environ, SANDBOX_KERNEL_CACHE=os.path.join(tmp, "cache"))
            cmd = [sys.executable, "-m", "sandbox.cli", "render", "particles", "--frames", str(frames),
                   "--out", os.path.join(tmp, "p.gif")]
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
    cold, warm = render_wall_times(repeats=1 if quick else 3)
    figures.append(figure("render particles --frames 120, cold cache", cold, "s", "target ≤ 15 s"))
    figures.append(figure("render particles --frames 120, warm cache", warm, "s", "target ≤ 5 s"))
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
