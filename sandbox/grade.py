"""``sandbox grade LESSON SUBMISSION.py|DIR``: the lesson's checks run against a student's work.

A submission never runs in the grader's process: a worker subprocess (``python -m
sandbox.grade worker ...``), started in an empty temporary folder, runs the checks one by one and
reports each as a JSON line. A check that outlives its time limit (an infinite loop) costs its
points; the worker is killed and a fresh one goes on with the next check. Whatever happens, the
results JSON (Gradescope's ``results.json`` format) is written.
"""
import csv
import json
import os
import queue
import subprocess
import sys
import tempfile
import threading
import time

from .errors import ParamError

MAX_OUTPUT = 4000  # characters of feedback kept per check: students' prints can be huge


def _clip(text):
    text = text.strip()
    return text if len(text) <= MAX_OUTPUT else text[:MAX_OUTPUT] + f"\n… ({len(text) - MAX_OUTPUT} more characters cut)"


def check_names(lesson):
    """The names and max scores of the lesson's checks, without running any."""
    from .registry import lesson_module
    grading = lesson_module(lesson, "grading")
    if grading is None:
        raise ParamError(f"lesson {lesson} has no grader (lessons/{lesson}/grading.py)")
    return [(c.name, c.max_score) for c in grading.checks()]


def grade(lesson, submission, json_path=None, timeout=60.0, stream=sys.stdout):
    """Grade one submission file; returns the Gradescope-style results dict (and writes it)."""
    checks = check_names(lesson)
    submission = os.path.abspath(submission)
    results, start = {}, time.perf_counter()
    while len(results) < len(checks):
        first = len(results)
        for name, outcome in _run_worker(lesson, submission, first, timeout):
            if name is None:  # the submission never got as far as a check: all the rest fail
                results.update({n: outcome for n, _ in checks[first:]})
                break
            results[name] = outcome
        if len(results) == first:  # the worker died before its first check: charge that check
            name = checks[first][0]
            results[name] = {"score": 0.0, "output": "the check crashed the grader's worker"}
    tests = []
    for name, max_score in checks:
        outcome = results[name]
        tests.append({"name": name, "score": round(outcome["score"] * max_score, 4),
                      "max_score": max_score, "output": _clip(outcome["output"])})
    report = {"score": round(sum(t["score"] for t in tests), 4),
              "max_score": sum(t["max_score"] for t in tests),
              "execution_time": round(time.perf_counter() - start, 2),
              "output": f"lesson {lesson}, submission {os.path.basename(submission)}",
              "tests": tests}
    if json_path:
        _write_json(json_path, report)
    if stream:
        print_report(report, stream)
    return report


def _run_worker(lesson, submission, first, timeout):
    """Yield (check name, {"score", "output"}) from a worker that starts at check ``first``;
    (None, outcome) if it never reaches a check."""
    with tempfile.TemporaryDirectory(prefix="sandbox-grade-") as cwd:
        env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", SANDBOX_DEBUG="")
        proc = subprocess.Popen([sys.executable, "-m", "sandbox.grade", "worker", lesson, submission, str(first)],
                                cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                stdin=subprocess.DEVNULL, text=True, errors="replace")
        lines = queue.Queue()
        threading.Thread(target=_pump, args=(proc.stdout, lines), daemon=True).start()
        current, deadline = None, time.monotonic() + timeout
        try:
            while True:
                try:
                    line = lines.get(timeout=max(deadline - time.monotonic(), 0.0))
                except queue.Empty:
                    what = "the check" if current else "loading the submission"
                    yield current, {"score": 0.0, "output": f"{what} timed out after {timeout:g} s "
                                                            "(an infinite loop, or far too slow)"}
                    return
                if line is None:  # the worker ended
                    if current:
                        yield current, {"score": 0.0, "output": "the check crashed the grader's worker"}
                    return
                message = json.loads(line[2:])
                if "begin" in message:
                    current, deadline = message["begin"], time.monotonic() + timeout
                else:
                    yield message["name"], {"score": message["score"], "output": message["output"]}
                    current = None
        finally:
            proc.kill()
            proc.wait()


def _pump(stream, lines):
    """Forward the worker's protocol lines (those starting with @@) to ``lines``; None at the end.
    The student's own output, however much, is read and dropped."""
    for line in stream:
        if line.startswith("@@"):
            lines.put(line)
    lines.put(None)


def worker(lesson, submission, first):
    """Run checks ``first``... of ``lesson`` on ``submission``, one JSON line each on stdout."""
    import io
    import contextlib
    out = sys.stdout
    sys.stdout = io.StringIO()  # the student's prints must not reach the protocol

    def say(message):
        out.write("@@" + json.dumps(message) + "\n")
        out.flush()

    from .runtime import init
    init(precision="f64")
    from .registry import lesson_module
    from .submission import SubmissionError, load_submission
    checks = lesson_module(lesson, "grading").checks()
    try:
        module, load_error = load_submission(submission), None
    except SubmissionError as e:
        module, load_error = None, str(e)
    for check in checks[first:]:
        say({"begin": check.name})
        if load_error:
            score, output = 0.0, load_error
        else:
            try:
                with contextlib.redirect_stderr(io.StringIO()):
                    score, output = check.run(module)
                score = min(max(float(score), 0.0), 1.0)
                if score != score:  # NaN
                    score = 0.0
            except Exception as e:  # noqa: BLE001 — whatever the student's code raises
                score, output = 0.0, _explain(e)
        sys.stdout = io.StringIO()
        say({"name": check.name, "score": score, "output": output})


def _explain(error):
    """Feedback for an exception: the hint of an unwritten exercise, else its type and message."""
    text = str(error)
    from .errors import InstabilityError
    if isinstance(error, InstabilityError):
        return f"the scene became unstable (the guard stopped it): {text}"
    marker = "not implemented yet — "
    if marker in text:
        return "not implemented yet — " + text.rsplit(marker, 1)[1].strip().splitlines()[0]
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    return f"{type(error).__name__}: {lines[-1] if lines else ''}"


def print_report(report, stream=sys.stdout):
    stream.write(f"{report['output']}: {report['score']:g} / {report['max_score']:g}\n")
    for t in report["tests"]:
        mark = "PASS" if t["score"] == t["max_score"] else "FAIL" if t["score"] == 0 else "PART"
        first_line = t["output"].splitlines()[0] if t["output"] else ""
        stream.write(f"  [{mark}] {t['score']:g}/{t['max_score']:g}  {t['name']}: {first_line}\n")
    stream.flush()


def grade_folder(lesson, folder, out_dir, timeout=60.0, stream=sys.stdout):
    """Grade every ``*.py`` in ``folder``: ``out_dir/STUDENT.json`` each and ``out_dir/grades.csv``."""
    files = sorted(f for f in os.listdir(folder) if f.endswith(".py"))
    if not files:
        raise ParamError(f"no submissions (*.py) in {folder}")
    os.makedirs(out_dir, exist_ok=True)
    names = [name for name, _ in check_names(lesson)]
    rows = []
    for f in files:
        student = f[:-3]
        report = grade(lesson, os.path.join(folder, f), os.path.join(out_dir, f"{student}.json"),
                       timeout=timeout, stream=stream)
        scores = {t["name"]: t["score"] for t in report["tests"]}
        rows.append([student] + [scores[n] for n in names] + [report["score"]])
    from .recording import write_csv_atomic
    path = os.path.join(out_dir, "grades.csv")
    write_csv_atomic(path, ["student"] + names + ["total"], rows)
    return path


def _write_json(path, data):
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".json", dir=folder)
    with os.fdopen(fd, "w") as f:
        json.dump(data, f, indent=2)
    os.replace(tmp, path)


if __name__ == "__main__" and len(sys.argv) >= 5 and sys.argv[1] == "worker":
    worker(sys.argv[2], sys.argv[3], int(sys.argv[4]))
