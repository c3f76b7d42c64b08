"""Render every registered lesson's presets into a gallery folder with an index.html.

    python demos/gallery.py --out gallery [--frames 90] [--size 320] [--lesson NAME ...]

A preset that the instability guard stops (the stiff cases, on purpose) is listed with the
guard's message instead of a GIF. The folder and the lessons are checked first, and the GIFs and
the index appear in the folder only when all are rendered (index.html last). A lesson may give ``GALLERY_FRAMES = {preset: frames}`` for
presets that need more or fewer frames than the default.
"""
import argparse
import html
import os
import sys
import time

import sandbox
from sandbox.atomic import StagedFolder, check_output_folder
from sandbox.progress import Progress
from sandbox.render import check_render_options


def render_lesson(name, out, frames, size):
    """Render lesson ``name``'s presets; returns [(preset, doc, gif file or None, note)]."""
    cls = sandbox.scene_class(name)
    entries = []
    for preset in cls.PRESETS:
        n = getattr(cls, "GALLERY_FRAMES", {}).get(preset, frames)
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


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="gallery")
    parser.add_argument("--frames", type=int, default=90)
    parser.add_argument("--size", type=int, default=320)
    parser.add_argument("--lesson", action="append", default=None, help="only these lessons")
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
    with StagedFolder(out) as stage:
        sections = [(name, render_lesson(name, stage.path, args.frames, args.size)) for name in names]
        write_index(stage.path, sections, args.size)
        stage.commit(last="index.html")
    print(f"wrote {os.path.join(out, 'index.html')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
