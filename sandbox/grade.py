"""``sandbox grade LESSON SUBMISSION.py|DIR``: the lesson's checks run against a student's work.

Two processes, and only one of them runs the student's code:

* the **worker** (``python -m sandbox.grade worker ...``, its own session, an empty temporary
  folder, its own kernel cache) loads the submission and runs each check with the tape recording
  (see :mod:`sandbox.tape`): what the student's functions computed is all it sends back, one line
  per check on a pipe of its own, never a score;
* the **grader** (this process) runs the same checks again with the tape replaying: it draws the
  inputs, computes the lesson's reference values and decides every score itself.

A check that outlives ``timeout`` (an infinite loop) or kills its worker costs its points, and
later checks that rely on the same function are charged at once; a fresh worker goes on with
the rest. ``deadline`` bounds the whole submission. results.json (Gradescope's format) is written
after every check, atomically, so that a run killed from outside still leaves valid JSON whose
unrun checks say so; the last write comes after every process of the submission is killed.
"""
import ast
import ctypes
import json
import math
import os
import queue
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

from .atomic import write_text
from .errors import ParamError
from .feedback import say

MAX_OUTPUT = 4000  # characters of feedback kept per check: students' prints can be huge
DEFAULT_TIMEOUT = 60.0
DEFAULT_DEADLINE = 540.0  # inside Gradescope's default 10 minutes, with a margin


def _clip(text):
    text = str(text).strip()
    return text if len(text) <= MAX_OUTPUT else text[:MAX_OUTPUT] + f"\n… ({len(text) - MAX_OUTPUT} more characters cut)"


def check_limit(name, value):
    """A time limit in seconds: finite and > 0, else ParamError."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ParamError(f"{name}={value!r} is not allowed; give a number of seconds > 0") from None
    if not (math.isfinite(value) and value > 0):
        raise ParamError(f"{name}={value!r} is not allowed; give a finite number of seconds > 0")
    return value


def _grading(lesson):
    from .registry import lesson_module
    grading = lesson_module(lesson, "grading")
    if grading is None:
        raise ParamError(f"lesson {lesson} has no grader (lessons/{lesson}/grading.py)")
    return grading


def check_names(lesson):
    """The names and max scores of the lesson's checks, without running any."""
    return [(c.name, c.max_score) for c in _grading(lesson).checks()]


def _needs(check, exercises):
    """The exercises a check relies on: its own list, or all of them for a scene check without one
    (a numeric answer relies on none)."""
    if check.kind == "answer":
        return []
    return list(check.exercises) if check.exercises else list(exercises)


def _relies_on(check, checks, outcomes, exercises):
    """Where a scene check failed: which functions it relies on and how each did in its unit check."""
    needed = _needs(check, exercises)
    verdicts = []
    for name in needed:
        units = [k for k, c in enumerate(checks) if c.kind == "unit" and list(c.exercises) == [name]]
        done = [outcomes[k] for k in units if outcomes[k] is not None and not outcomes[k][1].startswith("not run")]
        if not done:
            verdicts.append(say("unit.not_run", function=name))
        else:
            verdicts.append(say("unit.passed" if all(o[0] >= 1.0 for o in done) else "unit.failed", function=name))
    if verdicts and all(v == say("unit.passed", function=n) for v, n in zip(verdicts, needed)):
        verdicts = [say("unit.all_passed")]
    return "; ".join([say("relies_on", functions=", ".join(needed))] + verdicts)


def grade(lesson, submission, json_path=None, timeout=DEFAULT_TIMEOUT, stream=sys.stdout, deadline=DEFAULT_DEADLINE,
          only=None, lang="en", seed=None):
    """Grade one submission file; returns the Gradescope-style results dict (and writes it).
    only: the names of the checks to run (the others score 0, "not selected"); None for all.
    lang: the feedback's language ("en", "sv"). seed: the student's seed for the checks' random
    inputs (sandbox.exercise.case_seed), None for the lesson's fixed ones."""
    from .feedback import catalogue, check_language
    from .exercise import set_student_seed
    timeout, deadline = check_limit("timeout", timeout), check_limit("deadline", deadline)
    lang = check_language(lang)
    if seed is not None and not (isinstance(seed, int) and 0 <= seed < 2 ** 31):
        raise ParamError(f"seed={seed!r} is not allowed; give an integer from 0 to 2147483647")
    if threading.current_thread() is not threading.main_thread():
        raise RuntimeError("grade() judges in this process's Taichi runtime, which only the main thread may use")
    grading = _grading(lesson)
    set_student_seed(seed)
    checks = grading.checks()
    exercises = [ex.name for ex in grading.EXERCISES]
    words = catalogue(grading) if lang != "en" else None
    submission = os.path.abspath(submission)
    start = time.monotonic()
    end = start + deadline
    outcomes = [None] * len(checks)
    if only is not None:
        unknown = set(only) - {c.name for c in checks}
        if unknown:
            raise ParamError(f"no check named {sorted(unknown)[0]!r} in lesson {lesson}")
        outcomes = [None if c.name in only else (0.0, say("not_selected")) for c in checks]
    selected = [k for k, outcome in enumerate(outcomes) if outcome is None]

    def report():
        return _report(lesson, submission, checks, outcomes, time.monotonic() - start, words)

    def save():
        if json_path:
            _write_json(json_path, report())

    save()
    from .runtime import init, settings
    if settings() is None or settings()["precision"] != "f64":
        init(precision="f64")  # the grader's reference values, in the worker's precision
    _become_subreaper()
    keep = _descendants()
    referenced = _reference_by_source(submission, grading, exercises)
    broken = {}  # exercise → why its checks are charged at once (timed out, crashed)
    with tempfile.TemporaryDirectory(prefix="sandbox-grade-") as scratch:
        worker, position = None, 0
        try:
            while position < len(selected):
                i = selected[position]
                check, left = checks[i], end - time.monotonic()
                if left <= 0:
                    for k in selected[position:]:
                        outcomes[k] = (0.0, say("deadline_passed", deadline=f"{deadline:g}"))
                    break
                dead = [f for f in _needs(check, exercises) if f in broken]
                if dead and (check.exercises or check.kind != "scene"):
                    outcomes[i] = (0.0, say("earlier_check", function=dead[0], why=broken[dead[0]]))
                    position += 1
                    save()
                    continue
                if worker is None:
                    worker = _Worker(lesson, submission, selected[position:], scratch, keep, seed)
                    hello = worker.wait("hello", min(timeout, left))
                    if hello in ("timeout", "eof") or not isinstance(hello, dict):
                        why = say("load_timed_out" if hello == "timeout" else "load_ended")
                        if end - time.monotonic() <= 0:
                            why = say("at_deadline", why=why)
                        for k in selected[position:]:
                            outcomes[k] = (0.0, why)
                        break
                    if hello.get("error"):
                        for k in selected[position:]:
                            outcomes[k] = (0.0, str(hello["error"]))
                        break
                    reported = hello.get("reference")
                    if isinstance(reported, list):
                        referenced |= {f for f in reported if f in exercises}
                copied = [f for f in _needs(check, exercises) if f in referenced]
                if copied:
                    outcomes[i] = (0.0, say("reference_used", functions=", ".join(copied)))
                    position += 1
                    save()
                    continue
                message = worker.wait(i, min(timeout, end - time.monotonic()))
                if message in ("timeout", "eof"):
                    if message == "timeout":
                        over = end - time.monotonic() <= 0
                        outcomes[i] = (0.0, say("check_deadline", deadline=f"{deadline:g}") if over else
                                       say("check_timeout", timeout=f"{timeout:g}"))
                        mark = say("why.timed_out")
                    else:
                        outcomes[i] = (0.0, say("check_crashed"))
                        mark = say("why.crashed")
                    if check.kind != "scene":
                        for f in check.exercises:
                            broken.setdefault(f, mark)
                    worker.stop()
                    worker = None
                else:
                    outcomes[i] = _judge(check, exercises, message)
                if check.kind == "scene" and outcomes[i][0] < 1.0:
                    relies = _relies_on(check, checks, outcomes, exercises)
                    outcomes[i] = (outcomes[i][0], f"{outcomes[i][1]}\n{relies}")
                position += 1
                save()
        finally:
            if worker is not None:
                worker.stop()
            _kill_descendants(keep)
            set_student_seed(None)
    result = report()
    if json_path:
        _write_json(json_path, result)
    if stream:
        print_report(result, stream)
    return result


def write_missing(lesson, submission, json_path, why):
    """The results of a submission that cannot be graded at all: every check 0, saying why."""
    checks = _grading(lesson).checks()
    _write_json(json_path, _report(lesson, submission, checks, [(0.0, why)] * len(checks), 0.0))


def _report(lesson, submission, checks, outcomes, elapsed, words=None):
    """The results dict; ``words``: a sandbox.feedback.Catalogue to translate the feedback with."""
    tests = []
    for check, outcome in zip(checks, outcomes):
        score, output = outcome if outcome is not None else (0.0, say("not_run_yet"))
        if words is not None:
            output = words.translate(str(output))
        tests.append({"name": check.name, "score": round(score * check.max_score, 4), "max_score": check.max_score,
                      "status": "passed" if score >= 1.0 else "failed", "output": _clip(output),
                      "visibility": "visible"})
    return {"score": round(sum(t["score"] for t in tests), 4),
            "max_score": sum(t["max_score"] for t in tests),
            "execution_time": round(elapsed, 2),
            "output": f"lesson {lesson}, submission {os.path.basename(submission)}",
            "visibility": "visible", "stdout_visibility": "hidden",
            "tests": tests}


def _judge(check, exercises, message):
    """(score in [0, 1], feedback): the check replayed here on the worker's data."""
    from .tape import StudentError, StudentStub, Tape, TapeMismatch, loads
    try:
        entries = loads(message)
    except (TapeMismatch, ValueError, TypeError) as e:
        return 0.0, say("unreadable", why=e)
    tape = Tape("replay", entries)
    try:
        with tape:
            score, output = check.run(StudentStub(exercises))
        tape.done()
        score = float(score)
    except StudentError as e:
        return 0.0, str(e)
    except TapeMismatch as e:
        return 0.0, say("misfit", why=e)
    except Exception as e:  # noqa: BLE001 — the data made the judging fail: the check is lost
        return 0.0, _explain(e)
    if not score == score:  # NaN
        score = 0.0
    return min(max(score, 0.0), 1.0), str(output)


def _reference_by_source(path, grading, exercises):
    """The exercises that the file itself takes from the lesson, seen without running it: imported
    by name from a lessons module, or the same code as the lesson's own."""
    from .exercise import code_fingerprint, fingerprint
    try:
        source = open(path, encoding="utf-8").read()
        tree = ast.parse(source)
        code = compile(tree, path, "exec")
    except (OSError, SyntaxError, ValueError, UnicodeDecodeError):
        return set()
    defined = {node.name for node in tree.body if isinstance(node, ast.FunctionDef)}
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("lessons"):
            found |= {a.asname or a.name for a in node.names
                      if a.name in exercises and (a.asname or a.name) not in defined}
    references = {}
    for ex in grading.EXERCISES:
        own = getattr(grading, "REFERENCE", {}).get(ex.name)
        if own is not None:
            references[ex.name] = fingerprint(own)
    for const in code.co_consts:
        if hasattr(const, "co_code") and const.co_name in references:
            if code_fingerprint(const) == references[const.co_name]:
                found.add(const.co_name)
    return found


# -- the worker and its processes ----------------------------------------------------------------
class _Worker:
    """A worker process in its own session, started at check ``first``; its messages arrive on
    a pipe of its own (stdout and stderr go nowhere)."""

    def __init__(self, lesson, submission, indices, scratch, keep, seed=None):
        self.keep = keep
        cwd = tempfile.mkdtemp(prefix="work-", dir=scratch)
        cache = os.path.join(scratch, "kernel-cache")
        if not os.path.isdir(cache):
            _seed_cache(cache)
        read, write = os.pipe()
        user = _grade_user()
        if user is not None:  # the student's code runs as an unprivileged user (run_autograder)
            submission = _hand_over(submission, scratch, cwd, cache, user)
        env = {k: v for k, v in os.environ.items() if not k.startswith("SANDBOX_")}
        env.update(PYTHONDONTWRITEBYTECODE="1", SANDBOX_KERNEL_CACHE=cache, HOME=cwd,
                   PYTHONPATH=os.pathsep.join(p for p in [_repo_root()] + os.environ.get("PYTHONPATH", "").split(os.pathsep) if p))
        threads = os.environ.get("SANDBOX_GRADE_THREADS")
        if threads:
            env["SANDBOX_GRADE_THREADS"] = threads
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "sandbox.grade", "worker", lesson, submission,
             ",".join(map(str, indices)), str(write), "" if seed is None else str(seed)],
            cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL,
            pass_fds=(write,), start_new_session=True, preexec_fn=_die_with_the_grader,
            **({} if user is None else dict(user=user.pw_uid, group=user.pw_gid, extra_groups=[])))
        self.uid = None if user is None else user.pw_uid
        os.close(write)
        self.lines = queue.Queue()
        threading.Thread(target=_pump, args=(os.fdopen(read, "rb"), self.lines), daemon=True).start()

    def wait(self, index, timeout):
        """The worker's message for ``index`` ("hello" or a check number): a dict for hello, the
        tape's text for a check; "timeout" or "eof"."""
        until = time.monotonic() + max(timeout, 0.0)
        while True:
            try:
                line = self.lines.get(timeout=max(until - time.monotonic(), 0.0))
            except queue.Empty:
                return "timeout"
            if line is None:
                return "eof"
            try:
                message = json.loads(line)
            except ValueError:
                continue
            if not isinstance(message, dict):
                continue
            if index == "hello" and message.get("hello") is True:
                return message
            if message.get("check") == index and isinstance(message.get("tape"), str):
                return message["tape"]

    def stop(self):
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        self.proc.kill()
        self.proc.wait()
        _kill_descendants(self.keep)
        if self.uid is not None:
            _kill_user(self.uid)


def _die_with_the_grader():
    """In the worker, before it runs anything: SIGKILL when the grader dies (a grader killed from
    outside takes its worker along, though the worker has a session of its own)."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _grade_user():
    """The unprivileged user for the student's code ($SANDBOX_GRADE_USER), when we are root."""
    name = os.environ.get("SANDBOX_GRADE_USER")
    if not name or os.geteuid() != 0:
        return None
    import pwd
    return pwd.getpwnam(name)


def _hand_over(submission, scratch, cwd, cache, user):
    """A copy of the submission the user may read, and the worker's folders it may write."""
    copy = os.path.join(scratch, "submission", os.path.basename(submission))
    os.makedirs(os.path.dirname(copy), exist_ok=True)
    shutil.copyfile(submission, copy)
    for path in (scratch, os.path.dirname(copy), copy):
        os.chmod(path, 0o755 if os.path.isdir(path) else 0o644)
    for tree in (cwd, cache):
        for folder, dirs, files in os.walk(tree):
            os.chown(folder, user.pw_uid, user.pw_gid)
            for name in files:
                os.chown(os.path.join(folder, name), user.pw_uid, user.pw_gid)
    return copy


def _kill_user(uid, rounds=50):
    """SIGKILL every process of ``uid`` (the student's user owns nothing else)."""
    for _ in range(rounds):
        victims = []
        for name in os.listdir("/proc"):
            if name.isdigit():
                try:
                    if os.stat(f"/proc/{name}").st_uid == uid:
                        victims.append(int(name))
                except OSError:
                    pass
        for pid in victims:
            try:
                os.kill(pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        if not victims:
            return
        time.sleep(0.01)


def _pump(stream, lines):
    for line in stream:
        lines.put(line.decode("utf-8", "replace"))
    lines.put(None)


def _repo_root():
    return os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _seed_cache(cache, limit=512 * 1024 * 1024):
    """The submission's own kernel cache, started from a copy of the grader's (trusted) one when
    that is small: whatever the submission writes there dies with it."""
    from .runtime import cache_dir
    source = cache_dir()
    try:
        size = sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(source) for f in fs)
        if os.path.isdir(source) and size < limit:
            shutil.copytree(source, cache, symlinks=False)
            return
    except OSError:
        pass
    os.makedirs(cache, exist_ok=True)


def _become_subreaper():
    """Orphans of the submission (a double fork, setsid) are re-parented here, not to init, so
    that :func:`_kill_descendants` still finds them."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(36, 1, 0, 0, 0)  # PR_SET_CHILD_SUBREAPER
    except (OSError, AttributeError):
        pass


def _children():
    """{pid: parent pid} of every process we can see."""
    table = {}
    for name in os.listdir("/proc"):
        if name.isdigit():
            try:
                with open(f"/proc/{name}/stat") as f:
                    stat = f.read()
                table[int(name)] = int(stat.rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                pass
    return table


def _descendants():
    table, me, found = _children(), os.getpid(), set()
    frontier = {me}
    while frontier:
        frontier = {pid for pid, parent in table.items() if parent in frontier and pid not in found}
        found |= frontier
    return found


def _kill_descendants(keep, rounds=50):
    """SIGKILL every descendant of this process that was not there before grading began, until
    none is left (a fork loop gets no time to outrun it); reap the orphans."""
    for _ in range(rounds):
        victims = _descendants() - keep
        for pid in victims:
            try:
                os.kill(pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        while True:  # reap what was re-parented to us
            try:
                pid, _ = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                break
            if pid == 0:
                break
        if not victims:
            return
        time.sleep(0.01)


def worker(lesson, submission, indices, fd, seed=None):
    """Run checks ``indices`` (in order) of ``lesson`` on ``submission`` with the tape recording; one JSON
    line per check on file descriptor ``fd``: the data, never a score. seed: the student's."""
    out = os.fdopen(fd, "w", buffering=1)

    def say(message):
        out.write(json.dumps(message, allow_nan=False) + "\n")
        out.flush()

    threads = os.environ.get("SANDBOX_GRADE_THREADS")
    from .runtime import init
    init(precision="f64", threads=int(threads) if threads else None)
    from . import tape as tapes
    from .exercise import fingerprint
    from .exercise import set_student_seed
    from .submission import SubmissionError, load_submission
    grading = _grading(lesson)
    set_student_seed(seed)
    checks = grading.checks()
    names = [ex.name for ex in grading.EXERCISES]
    import importlib
    own = {ex.name: getattr(importlib.import_module(ex.module), ex.name, None) for ex in grading.EXERCISES}
    prints = {name: fingerprint(f) for name, f in own.items() if f is not None}
    try:
        module, error = load_submission(submission), ""
    except SubmissionError as e:
        module, error = None, str(e)
    except BaseException as e:  # noqa: BLE001 — SystemExit, KeyboardInterrupt at import
        module, error = None, f"{os.path.basename(submission)} cannot be imported: {type(e).__name__}"
    reference = []
    if module is not None:
        for name in names:
            f = module.__dict__.get(name)
            if f is not None and (f is own.get(name) or (prints.get(name) and fingerprint(f) == prints[name])):
                reference.append(name)
    say({"hello": True, "error": error, "reference": reference})
    if module is None:
        return
    for i in indices:
        tape = tapes.Tape("record")
        view = tapes.SubmissionView(module, names, tape, [id(f) for f in own.values() if f is not None])
        with tape:
            try:
                checks[i].run(view)
            except BaseException as e:  # noqa: BLE001 — whatever the student's code raises
                tape.record("error", _explain(e))
        try:
            text = tapes.dumps(tape.entries)
        except (TypeError, ValueError) as e:
            text = tapes.dumps([["error", f"the check's data cannot be sent: {e}"]])
        say({"check": i, "tape": text})


def _explain(error):
    """Feedback for an exception: the hint of an unwritten exercise, else its type and message."""
    text = str(error)
    from .errors import InstabilityError
    if isinstance(error, InstabilityError):
        return say("unstable", why=text)
    marker = "not implemented yet — "
    if marker in text:
        return say("not_implemented", hint=text.rsplit(marker, 1)[1].strip().splitlines()[0])
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    return f"{type(error).__name__}: {lines[-1] if lines else ''}"


def print_report(report, stream=sys.stdout):
    stream.write(f"{report['output']}: {report['score']:g} / {report['max_score']:g}\n")
    for t in report["tests"]:
        mark = "PASS" if t["score"] == t["max_score"] else "FAIL" if t["score"] == 0 else "PART"
        first_line = t["output"].splitlines()[0] if t["output"] else ""
        stream.write(f"  [{mark}] {t['score']:g}/{t['max_score']:g}  {t['name']}: {first_line}\n")
    stream.flush()


def grade_folder(lesson, folder, out_dir, timeout=DEFAULT_TIMEOUT, stream=sys.stdout, deadline=DEFAULT_DEADLINE,
                 lang="en", seeded=False):
    """Grade every ``*.py`` in ``folder``: ``out_dir/STUDENT.json`` each and ``out_dir/grades.csv``.
    seeded: each student's inputs drawn from their file's name (sandbox.exercise.seed_from)."""
    from .exercise import seed_from
    files = sorted(f for f in os.listdir(folder) if f.endswith(".py"))
    if not files:
        raise ParamError(f"no submissions (*.py) in {folder}")
    os.makedirs(out_dir, exist_ok=True)
    names = [name for name, _ in check_names(lesson)]
    rows = []
    for f in files:
        student = f[:-3]
        report = grade(lesson, os.path.join(folder, f), os.path.join(out_dir, f"{student}.json"),
                       timeout=timeout, stream=stream, deadline=deadline, lang=lang,
                       seed=seed_from(student) if seeded else None)
        scores = {t["name"]: t["score"] for t in report["tests"]}
        rows.append([student] + [scores[n] for n in names] + [report["score"]])
    from .recording import write_csv_atomic
    path = os.path.join(out_dir, "grades.csv")
    write_csv_atomic(path, ["student"] + names + ["total"], rows)
    return path


def _write_json(path, data):
    """Atomically (sandbox.atomic: a temporary file beside it, then a rename); whatever stands at ``path`` (a
    folder, a link the submission put there) is replaced."""
    path = os.path.abspath(path)
    folder = os.path.dirname(path)
    if os.path.islink(folder) or (os.path.exists(folder) and not os.path.isdir(folder)):
        os.unlink(folder)
    os.makedirs(folder, exist_ok=True)
    if os.path.islink(path) or os.path.isfile(path):
        pass  # os.replace overwrites a file or a link itself
    elif os.path.isdir(path):
        shutil.rmtree(path)
    write_text(path, json.dumps(data, indent=2))  # a temporary file and a rename, the user's umask


if __name__ == "__main__" and len(sys.argv) >= 6 and sys.argv[1] == "worker":
    worker(sys.argv[2], sys.argv[3], [int(k) for k in sys.argv[4].split(",")], int(sys.argv[5]),
           int(sys.argv[6]) if len(sys.argv) > 6 and sys.argv[6] else None)
