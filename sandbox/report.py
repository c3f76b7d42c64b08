"""``sandbox report [--out DIR] [--quick]``: every lesson on one page.

Per lesson: the GIF of every preset, the study (plot and table of error against run time), the
stability table of its hard cases, and its benchmark figures with their references; the machine
they ran on. Written as ``DIR/index.html`` (works offline: no fonts, scripts or anything fetched)
and ``DIR/index.md``.

A lesson's hard cases come from its optional ``stability.py``: ``cases(quick)`` returns
:class:`HardCase` items. Each is run and judged: *stable* (its error within the bound), *stopped*
(the guard stopped it; the message names the limit), or *not caught* — it ran on with an error
beyond its bound, or non-finite, and no guard said so. The last must never happen.

Studies run in f64 and benchmarks in f32, each in its own process (one Taichi runtime per
process); GIFs and hard cases run in the report's process (f64).
"""
import html
import json
import math
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from typing import Callable

from .errors import InstabilityError, ParamError


@dataclass
class HardCase:
    """A hard case: ``preset`` with ``overrides`` for ``frames`` frames, labelled by ``method``
    and ``case``. ``expect`` is what theory predicts ("stable" or "stopped") and ``limit`` that
    prediction in words. ``error(scene)`` measures a finished run; above ``bound`` (or not
    finite) a run the guard let through counts as *not caught*."""
    method: str
    case: str
    preset: str
    overrides: dict
    frames: int
    expect: str
    limit: str = ""
    error: Callable = None
    error_name: str = ""
    bound: float = math.inf


@dataclass
class Outcome:
    method: str
    case: str
    expect: str
    verdict: str          # "stable", "stopped" or "not caught"
    detail: str
    seconds: float = 0.0
    extra: dict = field(default_factory=dict)


def judge(lesson, hard):
    """Run one hard case and return its :class:`Outcome`."""
    from .registry import load
    start = time.perf_counter()
    try:
        scene = load(lesson, hard.preset, **hard.overrides)
        scene.run(hard.frames)
    except InstabilityError as e:
        return Outcome(hard.method, hard.case, hard.expect, "stopped",
                       f"stopped at frame {e.frame} on {e.metric}" + (f"; limit: {e.limit}" if e.limit else ""),
                       time.perf_counter() - start)
    error = hard.error(scene) if hard.error else 0.0
    seconds = time.perf_counter() - start
    name = hard.error_name or "error"
    if not math.isfinite(error) or error > hard.bound:
        return Outcome(hard.method, hard.case, hard.expect, "not caught",
                       f"ran {hard.frames} frames with {name} = {error:.3g} (bound {hard.bound:.3g})", seconds)
    return Outcome(hard.method, hard.case, hard.expect, "stable",
                   f"{hard.frames} frames, {name} = {error:.3g}" if hard.error else f"{hard.frames} frames", seconds)


def hard_cases(lesson, quick):
    from .registry import lesson_module
    module = lesson_module(lesson, "stability")
    return module.cases(quick=quick) if module is not None else []


def _subprocess(args, timeout):
    done = subprocess.run([sys.executable, "-m", "sandbox.cli", *args], capture_output=True, text=True,
                          timeout=timeout)
    return done.returncode, done.stdout, done.stderr.strip()


def build(out="report", quick=False, lessons=None, progress=print):
    """Build the report into ``out`` (a str or ``pathlib.Path``); returns the path of index.html.

    The folder and the lessons are checked first; everything is written into a temporary folder
    and moved into ``out`` (index.html last) only when the whole report is done, so a failed or
    interrupted build leaves ``out`` as it was.
    """
    from .atomic import StagedFolder, check_output_folder
    from .registry import lessons as all_lessons
    out = check_output_folder(out, "report folder")
    known = all_lessons()
    if isinstance(lessons, str):
        lessons = [lessons]
    for name in lessons or ():
        if name not in known:
            raise ParamError(f"unknown lesson {name!r}; lessons: {', '.join(known)}")
    with StagedFolder(out) as stage:
        _build(stage.path, quick, lessons or known, progress)
        stage.commit(last="index.html")
    return os.path.join(out, "index.html")


def _build(out, quick, names, progress):
    from .bench import machine
    from .registry import scene_class
    from .render import render
    from .registry import load
    progress = progress or (lambda msg: None)
    frames, size = (24, 192) if quick else (120, 320)
    started = time.perf_counter()
    sections = []
    for name in names:
        cls = scene_class(name)
        folder = os.path.join(out, name)
        os.makedirs(folder, exist_ok=True)
        section = {"name": name, "doc": (cls.__doc__ or "").strip().splitlines()[0], "gifs": [],
                   "study": None, "stability": [], "bench": [], "errors": []}
        skip = cls.REPORT_QUICK_SKIP if quick else ()
        for preset in cls.PRESETS:
            if preset in skip:
                section["gifs"].append((preset, cls.PRESET_DOCS.get(preset, ""), None, "skipped in --quick"))
                continue
            progress(f"{name}/{preset}: rendering")
            gif = os.path.join(name, f"{preset}.gif")
            try:
                rec = render(load(name, preset), os.path.join(out, gif), frames=frames, size=size)
                section["gifs"].append((preset, cls.PRESET_DOCS.get(preset, ""), gif,
                                        f"{rec.final.get('time', 0):.3g} s simulated"))
            except InstabilityError as e:
                section["gifs"].append((preset, cls.PRESET_DOCS.get(preset, ""), None, f"stopped by the guard: {e}"))
        progress(f"{name}: study")
        code, _, err = _subprocess(["study", name, "--out", folder] + (["--quick"] if quick else []), 3600)
        if code == 0:
            with open(os.path.join(folder, f"{name}-study.md")) as f:
                section["study"] = {"md": f.read(), "png": os.path.join(name, f"{name}-study.png")
                                    if os.path.exists(os.path.join(folder, f"{name}-study.png")) else None}
        elif "has no study" not in err:
            section["errors"].append(f"study failed: {err.splitlines()[-1] if err else code}")
        progress(f"{name}: hard cases")
        section["stability"] = [judge(name, hard) for hard in hard_cases(name, quick)]
        progress(f"{name}: bench")
        bench_json = os.path.join(folder, "bench.json")
        code, _, err = _subprocess(["bench", name, "--json", bench_json] + (["--quick"] if quick else []), 3600)
        if code == 0 and os.path.exists(bench_json):
            with open(bench_json) as f:
                section["bench"] = json.load(f).get(name, [])
        else:
            section["errors"].append(f"bench failed: {err.splitlines()[-1] if err else code}")
        sections.append(section)
    progress("core: bench")
    core_json = os.path.join(out, "core-bench.json")
    code, _, err = _subprocess(["bench", "core", "--json", core_json] + (["--quick"] if quick else []), 3600)
    core = json.load(open(core_json)).get("core", []) if code == 0 else []
    meta = {"machine": machine(), "quick": quick, "seconds": time.perf_counter() - started,
            "date": time.strftime("%Y-%m-%d %H:%M"), "core": core,
            "core_error": "" if code == 0 else f"core bench failed: {err.splitlines()[-1] if err else code}"}
    _write(os.path.join(out, "index.md"), markdown(sections, meta))
    path = os.path.join(out, "index.html")
    _write(path, page(sections, meta, size))
    return path


def not_caught(sections):
    """The hard cases that ran on unstable without the guard noticing (must be none)."""
    return [(s["name"], o) for s in sections for o in s["stability"] if o.verdict == "not caught"]


def _stability_rows(section):
    return [(o.method, o.case, o.expect, o.verdict, o.detail) for o in section["stability"]]


def markdown(sections, meta):
    lines = ["# Deformable bodies: the report", "",
             f"Machine: {meta['machine']}. Built {meta['date']} in {meta['seconds']:.0f} s"
             + (" (--quick)." if meta["quick"] else "."), "", "## The sandbox's own figures", "",
             "| figure | value | unit | note |", "|---|---|---|---|"]
    lines += [f"| {b['name']} | {b['value']:.4g} | {b['unit']} | {b['note'].replace('|', '/')} |" for b in meta["core"]]
    lines += [meta["core_error"], ""]
    for s in sections:
        lines += [f"## {s['name']}", "", s["doc"], ""]
        for preset, doc, gif, note in s["gifs"]:
            lines.append(f"![{s['name']} {preset}: {doc}]({gif})" if gif else f"- {preset}: {note}")
        if s["study"]:
            lines += ["", s["study"]["md"].replace("# ", "### ", 1)]
        if s["stability"]:
            lines += ["", "### Stability", "", "| method | hard case | theory | outcome | detail |", "|---|---|---|---|---|"]
            lines += ["| " + " | ".join(cell.replace("|", "\\|") for cell in row) + " |" for row in _stability_rows(s)]
        if s["bench"]:
            lines += ["", "### Benchmark", "", "| figure | value | unit | note |", "|---|---|---|---|"]
            lines += [f"| {b['name']} | {b['value']:.4g} | {b['unit']} | {b['note'].replace('|', '/')} |" for b in s["bench"]]
        lines += [f"- {e}" for e in s["errors"]] + [""]
    return "\n".join(lines) + "\n"


_STYLE = """body{font-family:sans-serif;max-width:1150px;margin:2em auto;padding:0 1em;color:#222}
figure{display:inline-block;margin:0 1em 1em 0;vertical-align:top}figcaption{font-size:.8em;max-width:200px}
table{border-collapse:collapse;margin:.5em 0 1.5em}td,th{border:1px solid #ccc;padding:.2em .5em;font-size:.85em}
.stable{background:#e6f4e6}.stopped{background:#fff4d6}.notcaught{background:#f8d0d0}nav a{margin-right:1em}"""


def page(sections, meta, size):
    e = html.escape
    parts = ["<!doctype html>", "<html lang='en'><head><meta charset='utf-8'>",
             "<title>Deformable bodies: the report</title>", f"<style>{_STYLE}</style></head><body>",
             "<h1>Deformable bodies: the report</h1>",
             f"<p>Machine: {e(meta['machine'])}. Built {e(meta['date'])} in {meta['seconds']:.0f} s"
             + (" (--quick)" if meta["quick"] else "") + ".</p>",
             "<nav>" + "".join(f"<a href='#{s['name']}'>{e(s['name'])}</a>" for s in sections) + "</nav>",
             "<h2>The sandbox's own figures</h2>", _figures_table(meta["core"])]
    if meta["core_error"]:
        parts.append(f"<p class='notcaught'>{e(meta['core_error'])}</p>")
    for s in sections:
        parts.append(f"<section id='{s['name']}'><h2>{e(s['name'])}</h2><p>{e(s['doc'])}</p>")
        for preset, doc, gif, note in s["gifs"]:
            if gif:
                parts.append(f"<figure><img src='{e(gif)}' width='{size}' height='{size}' "
                             f"alt='{e(s['name'])}, preset {e(preset)}: {e(doc)}'>"
                             f"<figcaption><b>{e(preset)}</b>: {e(doc)} ({e(note)})</figcaption></figure>")
            else:
                parts.append(f"<p><b>{e(preset)}</b>: {e(note)}</p>")
        if s["study"]:
            parts.append("<h3>Error against run time</h3>")
            if s["study"]["png"]:
                parts.append(f"<img src='{e(s['study']['png'])}' width='640' height='440' "
                             f"alt='{e(s['name'])}: error against run time, log-log, one curve per method'>")
            parts.append(_md_table_html(s["study"]["md"]))
        if s["stability"]:
            parts.append("<h3>Stability on hard cases</h3><table><tr><th>method</th><th>hard case</th>"
                         "<th>theory</th><th>outcome</th><th>detail</th></tr>")
            for m, c, ex, v, d in _stability_rows(s):
                parts.append(f"<tr class='{v.replace(' ', '')}'><td>{e(m)}</td><td>{e(c)}</td><td>{e(ex)}</td>"
                             f"<td>{e(v)}</td><td>{e(d)}</td></tr>")
            parts.append("</table>")
        if s["bench"]:
            parts += ["<h3>Benchmark</h3>", _figures_table(s["bench"])]
        parts += [f"<p class='notcaught'>{e(err)}</p>" for err in s["errors"]]
        parts.append("</section>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def _figures_table(figures):
    e = html.escape
    rows = "".join(f"<tr><td>{e(b['name'])}</td><td>{b['value']:.4g}</td><td>{e(b['unit'])}</td>"
                   f"<td>{e(b['note'])}</td></tr>" for b in figures)
    return f"<table><tr><th>figure</th><th>value</th><th>unit</th><th>note</th></tr>{rows}</table>"


def _md_table_html(md):
    """The study's markdown (paragraphs, one table, a list) as HTML, without a markdown library."""
    e = html.escape
    out, rows = [], []
    for line in md.splitlines()[1:]:
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            if not set("".join(cells)) <= set("-: "):
                rows.append(cells)
            continue
        if rows:
            out.append("<table>" + "".join("<tr>" + "".join(f"<{'th' if i == 0 else 'td'}>{e(c)}</{'th' if i == 0 else 'td'}>"
                                                              for c in r) + "</tr>" for i, r in enumerate(rows)) + "</table>")
            rows = []
        if line.startswith("- "):
            out.append(f"<li>{e(line[2:])}</li>")
        elif line.strip():
            out.append(f"<p>{e(line)}</p>")
    if rows:
        out.append("<table>" + "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in rows) + "</table>")
    return "\n".join(out)


def _write(path, text):
    with open(path, "w") as f:  # inside the report's temporary folder
        f.write(text)
