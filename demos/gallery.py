"""Render every registered lesson's presets into a gallery folder with an index.html.

    python demos/gallery.py --out gallery [--frames 90] [--size 320] [--lesson NAME ...]
    python demos/gallery.py --docs [--lesson NAME ...] [--keep-studies]

A preset that the instability guard stops (the stiff cases, on purpose) is listed with the
guard's message instead of a GIF. The folder and the lessons are checked first, and the GIFs and
the index appear in the folder only when all are rendered (index.html last). A lesson may give
``GALLERY_FRAMES = {preset: frames}`` for presets that need more or fewer frames than the default.

``--docs`` regenerates the pictures the READMEs show, under ``docs/``: each lesson's presets as
small GIFs (``docs/LESSON/PRESET.gif``, every third frame of the run), its study plot
(``docs/LESSON/study.png``, from ``sandbox study LESSON --quick``) and the top README's
``docs/beer.gif``. Presets a lesson lists in ``REPORT_QUICK_SKIP`` (too heavy for a quick run) are
left out, and so is ``default`` where it is another preset under a second name.
``--keep-studies`` keeps the study plots already there instead of running the studies.
"""
import argparse
import html
import os
import shutil
import subprocess
import sys
import tempfile
import time

import sandbox
from sandbox.atomic import StagedFolder, check_output_folder
from sandbox.progress import Progress
from sandbox.render import check_render_options

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOCS = os.path.join(ROOT, "docs")
DOCS_SIZE = 160          # px: the READMEs show the GIFs small
DOCS_FRAMES = 90         # simulated frames per preset (3 s at 30 frames a second) ...
DOCS_STRIDE = 3          # ... of which every third goes into the GIF, played at 10 fps
HERO = ("sph_beer", "default", 256, 60)   # the top README's picture: lesson, preset, px, frames


def render_lesson(name, out, frames, size):
    """Render lesson ``name``'s presets; returns [(preset, doc, gif file or None, note)]."""
    cls = sandbox.scene_class(name)
    entries = []
    for preset in cls.PRESETS:
        n = cls.GALLERY_FRAMES.get(preset, frames)
        gif = f"{name}-{preset}.gif"
        start = time.perf_counter()
        try:
            scene = sandbox.load(name, preset)
            rec = sandbox.render(scene, os.path.join(out, gif), frames=n, size=size,
                                 progress=Progress(f"{name}/{preset}"))
            final = rec.final
            note = ", ".join(f"{k} = {final[k]:.4g}" for k in list(cls.METRICS)[:4] if k in final)
            entries.append((preset, cls.PRESET_DOCS.get(preset, ""), gif, note))
        except sandbox.InstabilityError as e:
            entries.append((preset, cls.PRESET_DOCS.get(preset, ""), None, f"stopped by the guard: {e}"))
        print(f"{name}/{preset}: {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return entries


def write_index(out, sections, size):
    parts = ["<!doctype html>", "<html lang='en'><head><meta charset='utf-8'>",
             "<title>Deformable bodies: the gallery</title>",
             "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}"
             "figure{display:inline-block;margin:0 1em 1em 0;vertical-align:top;width:" f"{size}px" "}"
             "figcaption{font-size:0.85em}</style></head><body>",
             "<h1>Deformable bodies: the gallery</h1>"]
    for name, entries in sections:
        parts.append(f"<section id='{name}'><h2>{html.escape(name)}</h2>")
        for preset, doc, gif, note in entries:
            caption = f"<b>{html.escape(preset)}</b>: {html.escape(doc)}<br>{html.escape(note)}"
            if gif:
                parts.append(f"<figure><img src='{gif}' alt='{html.escape(name)} lesson, preset "
                             f"{html.escape(preset)}: {html.escape(doc)}' width='{size}' height='{size}'>"
                             f"<figcaption>{caption}</figcaption></figure>")
            else:
                parts.append(f"<figure><figcaption>{caption}</figcaption></figure>")
        parts.append("</section>")
    parts.append("</body></html>")
    path = os.path.join(out, "index.html")
    with open(path, "w") as f:  # inside the gallery's temporary folder
        f.write("\n".join(parts))
    return path


def render_strided(scene, path, frames, size, stride, fps):
    """Run ``scene`` for ``frames`` frames and write every ``stride``-th one into the GIF at
    ``path`` (written whole or not at all, as :func:`sandbox.render`)."""
    from sandbox.gif import GifWriter
    from sandbox.render import canvas_for
    canvas, draw = canvas_for(scene, size)
    with GifWriter(path, fps=fps) as gif:
        for i in range(frames):
            scene.step()
            if i % stride == stride - 1:
                canvas.clear()
                draw(canvas)
                gif.append(canvas.to_numpy())


def docs_gifs(name):
    """Lesson ``name``'s presets as small GIFs under docs/NAME/; prints what each did."""
    cls = sandbox.scene_class(name)
    folder = os.path.join(DOCS, name)
    os.makedirs(folder, exist_ok=True)
    skip = cls.REPORT_QUICK_SKIP
    for preset in cls.PRESETS:
        path = os.path.join(folder, f"{preset}.gif")
        if preset in skip:
            print(f"{name}/{preset}: left out (REPORT_QUICK_SKIP)", file=sys.stderr)
            continue
        twin = [p for p in cls.PRESETS if p != preset and cls.PRESETS[p] == cls.PRESETS[preset]]
        if preset == "default" and twin:
            print(f"{name}/default: left out (the same as {twin[0]})", file=sys.stderr)
            continue
        frames = cls.GALLERY_FRAMES.get(preset, DOCS_FRAMES)
        start = time.perf_counter()
        try:
            render_strided(sandbox.load(name, preset), path, frames, DOCS_SIZE, DOCS_STRIDE, fps=10)
            note = f"{os.path.getsize(path) / 1024:.0f} KiB"
        except sandbox.InstabilityError as e:
            if os.path.exists(path):
                os.remove(path)
            note = f"no GIF, stopped by the guard: {e}"
        print(f"{name}/{preset}: {note}, {time.perf_counter() - start:.1f} s", file=sys.stderr)


def docs_study(name):
    """docs/NAME/study.png from ``sandbox study NAME --quick`` (in its own process: f64)."""
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "sandbox.cli", "study", name, "--quick", "--out", tmp],
                              capture_output=True, text=True, cwd=ROOT)
        png = os.path.join(tmp, f"{name}-study.png")
        if done.returncode != 0 or not os.path.exists(png):
            last = done.stderr.strip().splitlines()[-1:] or [f"exit {done.returncode}"]
            print(f"{name}: study failed, kept what was there: {last[0]}", file=sys.stderr)
            return
        os.makedirs(os.path.join(DOCS, name), exist_ok=True)
        shutil.copyfile(png, os.path.join(DOCS, name, "study.png"))
        print(f"{name}: study, {time.perf_counter() - start:.0f} s", file=sys.stderr)


def docs(names, keep_studies):
    for name in names:
        docs_gifs(name)
        if not keep_studies:
            docs_study(name)
    lesson, preset, size, frames = HERO
    if lesson in names:
        sandbox.render(sandbox.load(lesson, preset), os.path.join(DOCS, "beer.gif"), frames=frames, size=size)
    total = sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(DOCS) for f in fs)
    print(f"docs/: {total / 2**20:.2f} MiB of pictures")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="gallery")
    parser.add_argument("--frames", type=int, default=90)
    parser.add_argument("--size", type=int, default=320)
    parser.add_argument("--lesson", action="append", default=None, help="only these lessons")
    parser.add_argument("--docs", action="store_true", help="regenerate the READMEs' pictures under docs/")
    parser.add_argument("--keep-studies", action="store_true", help="with --docs: keep the study plots there")
    args = parser.parse_args(argv)
    try:
        out = check_output_folder(args.out, "gallery folder")
        check_render_options(args.frames, args.size, 30)
        unknown = [name for name in args.lesson or () if name not in sandbox.lessons()]
        if unknown:
            raise sandbox.ParamError(f"unknown lesson {unknown[0]!r}; lessons: {', '.join(sandbox.lessons())}")
    except sandbox.ParamError as e:
        print(f"gallery: {e}", file=sys.stderr)
        return 2
    sandbox.init(precision="f32")
    names = args.lesson or sandbox.lessons()
    if args.docs:
        docs(names, args.keep_studies)
        return 0
    with StagedFolder(out) as stage:
        sections = [(name, render_lesson(name, stage.path, args.frames, args.size)) for name in names]
        write_index(stage.path, sections, args.size)
        stage.commit(last="index.html")
    print(f"wrote {os.path.join(out, 'index.html')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
