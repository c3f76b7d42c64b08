"""The ``sandbox`` command: list, info, render, play, study, bench (see DESIGN.md, "CLI").

Exit codes: 0 done; 2 bad usage or parameter (one line, no traceback); 3 instability caught by
the guard (one line: frame, metric, limit); 1 anything else, an interrupt (SIGINT) or SIGTERM
included, after the cleanup. Every option and output path is checked before the
runtime starts, and no file is written or replaced unless the command succeeds.
"""
import argparse
import errno
import os
import re
import signal
import sys
import warnings

from .errors import InstabilityError, SandboxError

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_UNSTABLE = 0, 1, 2, 3


class UsageError(SandboxError):
    """Bad command-line usage."""


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread so that temporary files are removed on the way out."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, not argparse's usage block; main() adds "sandbox: "
        command = self.prog.split(" ", 1)[1] if " " in self.prog else ""
        raise UsageError(_shorten_quoted(f"{command}: {message}" if command else message))


def _shorten_quoted(text, limit=240):
    """Quoted values longer than ``limit`` characters cut short (a 100 kB value is not echoed)."""
    return re.sub(r"'([^']{%d,})'" % (limit + 1),
                  lambda m: f"'{m.group(1)[:limit // 2]}…{m.group(1)[-limit // 6:]}' ({len(m.group(1))} characters)",
                  text)


def _runtime_options(p):
    p.add_argument("--arch", choices=("cpu", "gpu"), default="cpu")
    p.add_argument("--precision", choices=("f32", "f64"), default=None,
                   help="default: f32 for render/play/bench, f64 for study")
    p.add_argument("--seed", type=int, default=0, help="0 to 2147483647")
    p.add_argument("--threads", type=int, default=None, help="CPU threads, 1 to 1024 (default: all cores)")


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
    p.add_argument("--frames", type=int, default=120, help="1 to 10000")
    p.add_argument("--size", type=int, default=512, help="pixels, 16 to 4096")
    p.add_argument("--fps", type=int, default=30, help="1 to 50")
    p.add_argument("--out", default=None, help="GIF path (default: LESSON-SCENE.gif)")
    p.add_argument("--metrics", default=None, help="CSV path for the per-frame metrics")
    _runtime_options(p)
    p = sub.add_parser("play", help="the interactive window")
    _scene_options(p)
    p.add_argument("--size", type=int, default=640, help="window width in pixels, 16 to 4096")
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
    p.add_argument("--lang", default="en", help="the feedback's language: en or sv")
    p.add_argument("--seed", type=int, default=None,
                   help="the student's seed for the checks' random inputs, 0 to 2147483647 (default: the lesson's)")
    p.add_argument("--seed-from", default=None, metavar="NAME",
                   help="the seed from a student id or name (hashed); for a folder, any value seeds each "
                        "student from their file's name")
    p = sub.add_parser("autograder", help="a Gradescope autograder zip (setup.sh, run_autograder) for a lesson")
    p.add_argument("lesson")
    p.add_argument("--out", default="autograder.zip")
    p.add_argument("--deadline", type=float, default=540.0, help="seconds for a whole submission")
    p.add_argument("--timeout", type=float, default=60.0, help="seconds per check")
    p.add_argument("--lang", default="en", help="the feedback's language: en or sv")
    p.add_argument("--seeded", action="store_true",
                   help="each student's own random inputs, seeded from their Gradescope user id")
    return parser


def _check(args):
    """The checks that need no runtime: the settings and the --with file."""
    from .runtime import check_settings
    check_settings(args.arch, args.precision or "f32", args.seed, args.threads)
    if getattr(args, "submission", None):
        from .submission import check_submission_path
        check_submission_path(args.submission)


def cmd_autograder(args):
    from .autograder import build
    path = build(args.lesson, args.out, deadline=args.deadline, timeout=args.timeout, lang=args.lang,
                 seeded=args.seeded)
    print(f"wrote {path}")


def _init(args, default_precision):
    from .runtime import init
    return init(arch=args.arch, precision=args.precision or default_precision, seed=args.seed,
                threads=args.threads)


def _say(line):
    print(f"sandbox: {line}", file=sys.stderr)


def _install_with(args):
    """``--with``: the student's written functions, the lesson's own for the stubs (one line)."""
    if getattr(args, "submission", None):
        from .submission import install_written
        install_written(args.lesson, args.submission, say=_say)


def _load(args):
    from .params import parse_assignments
    from .registry import scene_class
    cls = scene_class(args.lesson)
    overrides = parse_assignments(cls.PARAMS, args.sets, args.lesson)
    _install_with(args)
    return cls(args.scene, **overrides)


def cmd_list(args):
    from .registry import lessons, scene_class
    from .runtime import ensure_init
    ensure_init()
    for name in lessons():
        cls = scene_class(name)
        print(f"{name:16s} presets: {', '.join(cls.PRESETS)}")


def cmd_info(args):
    _check(args)
    _init(args, "f32")
    scene = _load(args)
    cls = type(scene)
    print(f"lesson {cls.lesson} — {(cls.__doc__ or '').strip().splitlines()[0]}")
    print("\nparameters (* interactive):")
    for p in cls.PARAMS:
        unit = f" {p.unit}" if p.unit else ""
        allowed = "a text" if p.free_text else p.allowed()
        print(f"  {p.name:14s}{'*' if p.interactive else ' '} default {p.default!r:<22} "
              f"allowed {allowed}{unit}  — {p.doc}")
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
    from .render import check_metrics_path, check_render_options, render
    _check(args)
    check_render_options(args.frames, args.size, args.fps)
    out = check_writable(f"{args.lesson}-{args.scene}.gif" if args.out is None else args.out)
    if args.metrics is not None:
        check_metrics_path(args.metrics)
    _init(args, "f32")
    scene = _load(args)
    rec = render(scene, out, frames=args.frames, size=args.size, fps=args.fps, metrics=args.metrics,
                 progress=Progress(f"render {args.lesson}/{args.scene}"))
    final = rec.final
    print("  ".join(f"{k}={v:.6g}" for k, v in final.items() if k != "frame"))
    print(f"wrote {out}" + (f" and {args.metrics}" if args.metrics else ""))


def cmd_play(args):
    from .render import MAX_SIZE
    from .window import play
    _check(args)
    if not 16 <= args.size <= MAX_SIZE:
        raise UsageError(f"play: --size {args.size} is not allowed; give an integer in [16, {MAX_SIZE}]")
    if args.state_out is not None:
        from .atomic import check_output_file
        check_output_file(args.state_out, "state", (".npz",))
    _init(args, "f32")
    scene = _load(args)
    play(scene, size=args.size, frames=args.frames, state_out=args.state_out)


def cmd_study(args):
    from .atomic import check_output_folder
    from .study import run_study
    _check(args)
    check_output_folder(args.out, "study output folder")
    _init(args, "f64")
    _install_with(args)
    paths = run_study(args.lesson, args.out, quick=args.quick)
    print("wrote " + ", ".join(paths))


def cmd_bench(args):
    from .atomic import check_output_file, write_text
    from .bench import run_bench
    _check(args)
    if args.json is not None:
        check_output_file(args.json, "bench JSON", (".json",))
    if args.lesson not in (None, "core"):
        from .registry import lessons
        if args.lesson not in lessons():
            raise UsageError(f"bench: unknown lesson {args.lesson!r}; give core or one of {', '.join(lessons())}")
    _init(args, "f32")
    results = run_bench(args.lesson, quick=args.quick)
    if args.json:
        import json
        write_text(args.json, json.dumps(results, indent=1))


def cmd_report(args):
    from .atomic import check_output_folder
    from .registry import lessons
    from .report import build
    _check(args)
    unknown = [name for name in args.lesson or () if name not in lessons()]
    if unknown:
        raise UsageError(f"report: unknown lesson {unknown[0]!r}; lessons: {', '.join(lessons())}")
    check_output_folder(args.out, "report folder")
    _init(args, "f64")
    path = build(args.out, quick=args.quick, lessons=args.lesson,
                 progress=lambda msg: print(msg, file=sys.stderr) if sys.stderr.isatty() else None)
    print(f"wrote {path}")


def cmd_grade(args):
    from .grade import check_limit, check_names, grade, grade_folder, write_missing
    from .registry import scene_class
    from .runtime import init
    from .exercise import seed_from
    from .feedback import check_language
    timeout, deadline = check_limit("--timeout", args.timeout), check_limit("--deadline", args.deadline)
    check_language(args.lang)
    if args.seed is not None and args.seed_from is not None:
        raise UsageError("give --seed or --seed-from, not both")
    if args.seed is not None and not 0 <= args.seed < 2 ** 31:
        raise UsageError(f"--seed {args.seed} is not allowed; give an integer from 0 to 2147483647")
    seed = args.seed if args.seed_from is None else seed_from(args.seed_from)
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
        path = grade_folder(args.lesson, args.submission, args.out, timeout=timeout, deadline=deadline,
                            lang=args.lang, seeded=args.seed_from is not None)
        print(f"wrote {path}")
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
    grade(args.lesson, args.submission, args.json, timeout=timeout, deadline=deadline, lang=args.lang, seed=seed)
    if args.json:
        print(f"wrote {args.json}")


COMMANDS = {"list": cmd_list, "info": cmd_info, "render": cmd_render, "play": cmd_play,
            "study": cmd_study, "bench": cmd_bench,
            "grade": cmd_grade, "autograder": cmd_autograder, "report": cmd_report}


def _not_implemented(exc):
    """The NotImplementedYet (an exercise stub's todo()) behind ``exc``, or None."""
    from .exercise import NotImplementedYet
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, NotImplementedYet):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


def _one_line(text):
    return _shorten_quoted(" ".join(str(text).split()))


def _show_warning(message, category, filename, lineno, file=None, line=None):
    print(f"sandbox: warning: {_one_line(message)}", file=sys.stderr)


def _on_sigterm(signum, frame):
    raise _Terminated()


def main(argv=None):
    """Run the command line ``argv`` (default: sys.argv[1:]); returns the exit code."""
    in_main_thread = _main_thread()
    old_term = signal.signal(signal.SIGTERM, _on_sigterm) if in_main_thread else None
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        # A stub's todo() is not a Taichi function; Taichi warns before the hint is raised.
        warnings.filterwarnings("ignore", message=r'(?s).*non-taichi function "todo"')
        try:
            return _run(argv)
        finally:
            if in_main_thread:
                signal.signal(signal.SIGTERM, old_term)


def _main_thread():
    import threading
    return threading.current_thread() is threading.main_thread()


def _run(argv):
    try:
        args = build_parser().parse_args(argv)
        COMMANDS[args.command](args)
        return EXIT_OK
    except InstabilityError as e:
        print(f"sandbox: instability: {_one_line(e)}", file=sys.stderr)
        return EXIT_UNSTABLE
    except SandboxError as e:
        print(f"sandbox: {_one_line(e)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("sandbox: interrupted", file=sys.stderr)
        return EXIT_ERROR
    except _Terminated:
        print("sandbox: terminated", file=sys.stderr)
        return EXIT_ERROR
    except OSError as e:
        if e.errno not in (errno.EFBIG, errno.ENOSPC, errno.EDQUOT) or os.environ.get("SANDBOX_DEBUG"):
            return _other_error(e)
        print(f"sandbox: error: {e.strerror} (a file-size limit or a full disk); no file was written "
              "or replaced", file=sys.stderr)
        return EXIT_ERROR
    except Exception as e:  # anything else: one line, the traceback on request
        return _other_error(e)


def _other_error(e):
    """One line for an unexpected error (exit 1), or the stub's hint (exit 2)."""
    stub = _not_implemented(e)
    if stub is not None:
        print(f"sandbox: the submission's exercise is a stub still: {_one_line(stub)}", file=sys.stderr)
        return EXIT_USAGE
    if os.environ.get("SANDBOX_DEBUG"):
        raise e
    print(f"sandbox: error: {type(e).__name__}: {_one_line(e)} (set SANDBOX_DEBUG=1 for the traceback)",
          file=sys.stderr)
    return EXIT_ERROR


if __name__ == "__main__":
    sys.exit(main())
