"""Studies: how much error a method buys with how much run time.

A lesson's ``study.py`` returns a :class:`Study`: cases (a method, a knob and its value, the
parameters and the frames to run) and an error function. :func:`run_study` warms every case up so
that JIT compilation is excluded, times the stepping alone, and writes ``LESSON-study.csv``,
``LESSON-study.md`` and, where matplotlib is installed, ``LESSON-study.png``.
"""
import math
import os
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import taichi as ti

from .errors import ParamError
from .recording import write_csv_atomic


@dataclass
class Case:
    """One point of a study: ``method`` names its curve, ``knob`` = ``value`` is what is swept."""
    method: str
    knob: str
    value: float
    overrides: dict
    frames: int
    preset: str = "default"


@dataclass
class Study:
    """What a lesson's study sweeps and how it measures the error of a finished case.

    error(scene, case) -> float: the error after the case's frames.
    error_measure: one sentence that defines the error (goes into the markdown).
    """
    lesson: str
    error_measure: str
    cases: list
    error: Callable
    title: str = ""
    notes: list = field(default_factory=list)


@dataclass
class Row:
    method: str
    knob: str
    value: float
    error: float
    seconds_per_sim_second: float
    status: str = "ok"


def run_case(study, case):
    """Warm the case up, run it timed, and return its :class:`Row`."""
    from .errors import InstabilityError
    from .registry import load
    warm = load(study.lesson, case.preset, **case.overrides)
    try:
        warm.run_unchecked(1)  # compiles every kernel the case uses
    except InstabilityError:
        pass
    scene = load(study.lesson, case.preset, **case.overrides)
    ti.sync()
    start = time.perf_counter()
    try:
        scene.run_unchecked(case.frames)
        ti.sync()
        seconds = time.perf_counter() - start
        error, status = float(study.error(scene, case)), "ok"
    except InstabilityError as e:
        seconds, error, status = time.perf_counter() - start, math.inf, f"unstable: {e.metric}"
    return Row(case.method, case.knob, case.value, error, seconds / max(scene.time, 1e-300), status)


def fitted_slopes(rows):
    """{(method, knob): slope of log(error) against log(value)} over the finite, positive errors."""
    slopes = {}
    for key in sorted({(r.method, r.knob) for r in rows}):
        pts = [(r.value, r.error) for r in rows if (r.method, r.knob) == key
               and math.isfinite(r.error) and r.error > 0]
        if len(pts) >= 2:
            v, e = np.log(np.array(pts)).T
            slopes[key] = float(np.polyfit(v, e, 1)[0])
    return slopes


def run_study(lesson, out_dir=".", quick=False, progress=None):
    """Run lesson's study and write its CSV, markdown and (with matplotlib) PNG into ``out_dir``
    (a str or ``pathlib.Path``; made if missing). The folder is checked before the study runs and
    the files appear in it together when all are written; a failed study writes nothing.

    Returns the list of paths written.
    """
    from .atomic import StagedFolder, check_output_folder
    from .registry import lesson_module
    module = lesson_module(lesson, "study")
    if module is None:
        raise ParamError(f"lesson {lesson} has no study")
    out_dir = check_output_folder(out_dir, "study output folder")
    study = module.study(quick=quick)
    if progress is None:
        from .progress import Progress
        progress = Progress(f"study {lesson}")
    rows = []
    for i, case in enumerate(study.cases):
        rows.append(run_case(study, case))
        progress(i + 1, len(study.cases))
    name = f"{lesson}-study"
    with StagedFolder(out_dir) as stage:
        base = os.path.join(stage.path, name)
        write_csv_atomic(base + ".csv", ["method", "knob", "value", "error", "seconds_per_sim_second", "status"],
                         [[r.method, r.knob, repr(r.value), repr(r.error), repr(r.seconds_per_sim_second),
                           r.status] for r in rows])
        with open(base + ".md", "w") as f:
            f.write(markdown(study, rows))
        suffixes = [".csv", ".md"] + ([".png"] if plot(study, rows, base + ".png") else [])
        stage.commit()
    return [os.path.join(out_dir, name + suffix) for suffix in suffixes]


def markdown(study, rows):
    """The study as a markdown page: the error measure, the table and the fitted slopes."""
    lines = [f"# {study.title or study.lesson + ': error against run time'}", "",
             f"Error: {study.error_measure}", "",
             "Run time: wall seconds per simulated second, JIT compilation excluded.", "",
             "| method | knob | value | error | s per sim. s | status |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.method} | {r.knob} | {r.value:.4g} | {r.error:.3e} | "
                     f"{r.seconds_per_sim_second:.3e} | {r.status} |")
    slopes = fitted_slopes(rows)
    if slopes:
        lines += ["", "Fitted slopes of log(error) against log(knob):", ""]
        lines += [f"- {m}, {k}: {s:.3f}" for (m, k), s in slopes.items()]
    lines += [""] + [f"{n}" for n in study.notes]
    return "\n".join(lines) + "\n"


def plot(study, rows, path):
    """Log-log error against run time, one curve per method; False where matplotlib is missing."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=100)
    for method in dict.fromkeys(r.method for r in rows):
        pts = sorted((r.seconds_per_sim_second, r.error) for r in rows
                     if r.method == method and math.isfinite(r.error) and r.error > 0)
        if pts:
            t, e = zip(*pts)
            ax.loglog(t, e, "o-", label=method)
    ax.set_xlabel("run time per simulated second (s)")
    ax.set_ylabel("error")
    ax.set_title(study.title or f"{study.lesson}: error against run time")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    try:
        fig.savefig(path)
    finally:
        plt.close(fig)
    return True
