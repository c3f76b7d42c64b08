"""Timing helpers for ``sandbox bench`` and the lessons' bench.py: medians of repeats, runs taken in
turn so that a shared machine's drift falls on every run alike, and the machine in one line."""
import os
import platform
import statistics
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
