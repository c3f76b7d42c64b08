"""The ``sandbox`` command: list, info, render, play, study, bench (see DESIGN.md, "CLI").

Exit codes: 0 done; 2 bad usage or parameter (one line, no traceback); 3 instability caught by
the guard (one line: frame, metric, limit); 1 anything else.
"""
import argparse
import os
import sys

from .errors import InstabilityError, SandboxError

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_UNSTABLE = 0, 1, 2, 3


class UsageError(SandboxError):
    """Bad command-line usage."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, not argparse's usage block
        raise UsageError(f"{self.prog}: {message}")


def _runtime_options(p):
    p.add_argument("--arch", choices=("cpu", "gpu"), default="cpu")
    p.add_argument("--precision", choices=("f32", "f64"), default=None,
                   help="default: f32 for render/play/bench, f64 for study")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=None, help="CPU threads (default: all cores)")


def _scene_options(p):
    p.add_argument("lesson")
    p.add_argument("--scene", default="default", help="preset name")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="K=V",
                   help="override a parameter (repeatable)")
    p.add_argument("--with", dest="submission", default=None, metavar="SUBMISSION.py",
                   help="run with a student's functions in place of the lesson's")


def build_parser():
    parser = _Parser(prog="sandbox", description="Deformable-bodies teaching sandbox (Taichi).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sub.add_parser("list", help="the lessons and their presets")
    p = sub.add_parser("info", help="parameters, presets, metrics and the allocated fields")
    p.add_argument("lesson")
    p.add_argument("--scene", default="default")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="K=V")
    _runtime_options(p)
    p = sub.add_parser("render", help="run a scene off-screen into a GIF")
    _scene_options(p)
    p.add_argument("--frames", type=int, default=120)
    p.add_argument("--size", type=int, default=512)
    p.add_argument("--fps", type=int, default=30)
    p.add_argument("--out", default=None, help="GIF path (default: LESSON-SCENE.gif)")
    p.add_argument("--metrics", default=None, help="CSV path for the per-frame metrics")
    _runtime_options(p)
    p = sub.add_parser("play", help="the interactive window")
    _scene_options(p)
    p.add_argument("--size", type=int, default=640)
    p.add_argument("--frames", type=int, default=None, help=argparse.SUPPRESS)  # tests: quit after N
    p.add_argument("--state-out", default=None, help=argparse.SUPPRESS)  # tests: final state (.npz)
    _runtime_options(p)
    p = sub.add_parser("study", help="error against run time: CSV, markdown table, PNG plot")
    p.add_argument("lesson")
    p.add_argument("--out", default=".", help="folder for LESSON-study.{csv,md,png}")
    p.add_argument("--quick", action="store_true", help="a short sweep")
    p.add_argument("--with", dest="submission", default=None, metavar="SUBMISSION.py")
    _runtime_options(p)
    p = sub.add_parser("bench", help="throughput, scaling and ratios against references")
    p.add_argument("lesson", nargs="?", default=None, help="a lesson, or 'core'; default: everything")
    p.add_argument("--quick", action="store_true", help="fewer repeats")
    p.add_argument("--json", default=None, help="also write the figures to this JSON file")
    _runtime_options(p)
    p = sub.add_parser("report", help="every lesson's GIFs, study, stability and bench on one page")
    p.add_argument("--out", default="report")
    p.add_argument("--quick", action="store_true", help="a few minutes instead of the full runs")
    p.add_argument("--lesson", action="append", default=None, help="only these lessons")
    _runtime_options(p)
    p = sub.add_parser("grade", help="grade a submission (or a folder of them) headlessly")
    p.add_argument("lesson")
    p.add_argument("submission", help="SUBMISSION.py, or a folder of them")
    p.add_argument("--json", default=None, help="results.json path (Gradescope format)")
    p.add_argument("--out", default="grades", help="for a folder: where the CSV and JSON files go")
    p.add_argument("--timeout", type=float, default=60.0, help="seconds allowed per check")
    p.add_argument("--deadline", type=float, default=540.0,
                   help="seconds allowed for the whole submission (the checks not run by then score 0)")
    p = sub.add_parser("autograder", help="a Gradescope autograder zip (setup.sh, run_autograder) for a lesson")
    p.add_argument("lesson")
    p.add_argument("--out", default="autograder.zip")
    p.add_argument("--deadline", type=float, default=540.0, help="seconds for a whole submission")
    p.add_argument("--timeout", type=float, default=60.0, help="seconds per check")
    return parser


def cmd_autograder(args):
    from .autograder import build
    print(f"wrote {build(args.lesson, args.out, deadline=args.deadline, timeout=args.timeout)}")


def _init(args, default_precision):
    from .runtime import init
    return init(arch=args.arch, precision=args.precision or default_precision, seed=args.seed,
                threads=args.threads)


def _load(args):
    from .params import parse_assignments
    from .registry import scene_class
    cls = scene_class(args.lesson)
    if getattr(args, "submission", None):
        from .submission import install
        install(args.lesson, args.submission)
    overrides = parse_assignments(cls.PARAMS, args.sets, args.lesson)
    return cls(args.scene, **overrides)


def cmd_list(args):
    from .registry import lessons, scene_class
    from .runtime import ensure_init
    ensure_init()
    for name in lessons():
        cls = scene_class(name)
        print(f"{name:16s} presets: {', '.join(cls.PRESETS)}")


def cmd_info(args):
    _init(args, "f32")
    scene = _load(args)
    cls = type(scene)
    print(f"lesson {cls.lesson} — {(cls.__doc__ or '').strip().splitlines()[0]}")
    print("\nparameters (* interactive):")
    for p in cls.PARAMS:
        unit = f" {p.unit}" if p.unit else ""
        print(f"  {p.name:14s}{'*' if p.interactive else ' '} default {p.default!r:<22} "
              f"allowed {p.allowed()}{unit}  — {p.doc}")
    print("\npresets:")
    for name in cls.PRESETS:
        print(f"  {name:16s} {cls.PRESET_DOCS.get(name, '')}")
    print("\nmetrics:")
    for name, doc in cls.METRICS.items():
        print(f"  {name:28s} {doc}")
    print(f"\nfields allocated by scene {scene.preset!r}:")
    for f in scene.fields:
        shape = "×".join(str(s) for s in f["shape"])
        print(f"  {f['name']:20s} {f['dtype']:6s} {shape:>14s} {f['bytes']:>12,d} B")
    print(f"  {'total':20s} {'':6s} {'':>14s} {scene.allocated_bytes():>12,d} B")


def cmd_render(args):
    from .gif import check_writable
    from .progress import Progress
    from .render import render
    _init(args, "f32")
    out = args.out or f"{args.lesson}-{args.scene}.gif"
    check_writable(out)
    scene = _load(args)
    rec = render(scene, out, frames=args.frames, size=args.size, fps=args.fps, metrics=args.metrics,
                 progress=Progress(f"render {args.lesson}/{args.scene}"))
    final = rec.final
    print("  ".join(f"{k}={v:.6g}" for k, v in final.items() if k != "frame"))
    print(f"wrote {out}" + (f" and {args.metrics}" if args.metrics else ""))


def cmd_play(args):
    from .window import play
    _init(args, "f32")
    scene = _load(args)
    play(scene, size=args.size, frames=args.frames, state_out=args.state_out)


def cmd_study(args):
    from .study import run_study
    _init(args, "f64")
    if args.submission:
        from .submission import install
        install(args.lesson, args.submission)
    paths = run_study(args.lesson, args.out, quick=args.quick)
    print("wrote " + ", ".join(paths))


def cmd_bench(args):
    from .bench import run_bench
    _init(args, "f32")
    results = run_bench(args.lesson, quick=args.quick)
    if args.json:
        import json
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


def cmd_report(args):
    from .report import build, not_caught  # noqa: F401
    _init(args, "f64")
    path = build(args.out, quick=args.quick, lessons=args.lesson,
                 progress=lambda msg: print(msg, file=sys.stderr) if sys.stderr.isatty() else None)
    print(f"wrote {path}")


def cmd_grade(args):
    from .grade import check_limit, check_names, grade, grade_folder, write_missing
    from .registry import scene_class
    from .runtime import init
    timeout, deadline = check_limit("--timeout", args.timeout), check_limit("--deadline", args.deadline)
    if args.json and os.path.isdir(args.json):
        raise UsageError(f"--json {args.json!r} is a folder; give the path of the results file")
    threads = os.environ.get("SANDBOX_GRADE_THREADS")
    init(precision="f64", threads=int(threads) if threads and threads.isdigit() and int(threads) > 0 else None)
    scene_class(args.lesson)
    check_names(args.lesson)
    if os.path.isdir(args.submission):
        if args.json:
            raise UsageError("--json is for one submission; a folder gets one JSON per student and grades.csv "
                             f"under --out ({args.out})")
        print(f"wrote {grade_folder(args.lesson, args.submission, args.out, timeout=timeout, deadline=deadline)}")
        return
    if args.json:
        folder = os.path.dirname(os.path.abspath(args.json))
        if not os.path.isdir(folder) or not os.access(folder, os.W_OK):
            raise UsageError(f"--json {args.json!r}: folder {folder} is missing or not writable")
    if not os.path.isfile(args.submission):
        why = f"submission {args.submission!r} is neither a file nor a folder"
        if args.json:
            write_missing(args.lesson, args.submission, args.json, why)
        raise UsageError(why)
    if not args.submission.endswith(".py"):
        why = f"submission {args.submission!r} is not a Python file (SUBMISSION.py)"
        if args.json:
            write_missing(args.lesson, args.submission, args.json, why)
        raise UsageError(why)
    grade(args.lesson, args.submission, args.json, timeout=timeout, deadline=deadline)
    if args.json:
        print(f"wrote {args.json}")


COMMANDS = {"list": cmd_list, "info": cmd_info, "render": cmd_render, "play": cmd_play,
            "study": cmd_study, "bench": cmd_bench,
            "grade": cmd_grade, "autograder": cmd_autograder, "report": cmd_report}


def main(argv=None):
    try:
        args = build_parser().parse_args(argv)
        COMMANDS[args.command](args)
        return EXIT_OK
    except InstabilityError as e:
        print(f"sandbox: instability: {e}", file=sys.stderr)
        return EXIT_UNSTABLE
    except SandboxError as e:
        print(f"sandbox: {e}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("sandbox: interrupted", file=sys.stderr)
        return EXIT_ERROR
    except Exception as e:  # anything else: one line, the traceback on request
        if os.environ.get("SANDBOX_DEBUG"):
            raise
        print(f"sandbox: error: {type(e).__name__}: {e} (set SANDBOX_DEBUG=1 for the traceback)",
              file=sys.stderr)
        return EXIT_ERROR


if __name__ == "__main__":
    sys.exit(main())
