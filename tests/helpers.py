"""Helpers shared by the tests."""
import hashlib
import json
import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

_DIGEST_SCRIPT = r"""
import hashlib, json, sys
import numpy as np
import sandbox
lesson, scene, overrides, frames, threads, precision = json.loads(sys.argv[1])
sandbox.init(precision=precision, threads=threads)
s = sandbox.load(lesson, scene, **overrides)
s.run(frames)
h = hashlib.sha256()
for k, v in sorted(s.state().items()):
    h.update(k.encode()); h.update(np.ascontiguousarray(v).tobytes())
print(h.hexdigest())
"""


def state_digest(lesson, scene="default", overrides=None, frames=10, threads=None, precision="f64"):
    """SHA-256 of the state after ``frames`` frames, computed in a fresh process (one Taichi
    runtime per process, so this is how a thread count is chosen)."""
    arg = json.dumps([lesson, scene, overrides or {}, frames, threads, precision])
    out = subprocess.run([sys.executable, "-c", _DIGEST_SCRIPT, arg], capture_output=True, text=True,
                         cwd=REPO, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip().splitlines()[-1]


_DIGESTS_SCRIPT = r"""
import hashlib, json, sys
import numpy as np
import sandbox
runs, threads, precision = json.loads(sys.argv[1])
sandbox.init(precision=precision, threads=threads)
for lesson, scene, overrides, frames in runs:
    s = sandbox.load(lesson, scene, **overrides)
    s.run(frames)
    h = hashlib.sha256()
    for k, v in sorted(s.state().items()):
        h.update(k.encode()); h.update(np.ascontiguousarray(v).tobytes())
    print("digest", h.hexdigest())
"""


def state_digests(runs, threads=None, precision="f64"):
    """:func:`state_digest` of several runs, ``(lesson, scene, overrides, frames)`` each, made one
    after the other in one fresh process (one Python and Taichi start-up for all); a list."""
    arg = json.dumps([[list(run) for run in runs], threads, precision])
    out = subprocess.run([sys.executable, "-c", _DIGESTS_SCRIPT, arg], capture_output=True, text=True,
                         cwd=REPO, timeout=300)
    assert out.returncode == 0, out.stderr
    digests = [line.split()[1] for line in out.stdout.splitlines() if line.startswith("digest ")]
    assert len(digests) == len(runs), out.stdout
    return digests


# -- the CLI, run as a user runs it ---------------------------------------------------------------
# A fresh Python process costs a Taichi start-up and a load of every kernel from the cache, a few
# seconds here; most CLI tests are about what a command does, not about starting a process. So
# commands run in a long-lived CLI process (one per runtime the commands ask for: a render's f32,
# a study's f64), each with its own working folder and captured output, exactly as
# ``sandbox.cli.main`` runs them from a shell. What cannot share a process gets a fresh one: a run
# ``--with`` a submission (its functions replace the lesson's before the kernels compile), or one
# with its own environment.
_SERVER_SCRIPT = r"""
import contextlib, io, json, os, sys
reply = os.fdopen(os.dup(1), "w")  # the replies' channel; fd 1 goes to Taichi's own prints
os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
from sandbox.cli import main
for line in sys.stdin:
    argv, cwd = json.loads(line)
    out, err = io.StringIO(), io.StringIO()
    os.chdir(cwd)
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else 2
    reply.write(json.dumps([code, out.getvalue(), err.getvalue()]) + "\n")
    reply.flush()
"""
_OTHER_RUNTIME = "already called with other settings"
_servers = []


class _CliServer:
    def __init__(self):
        self.proc = subprocess.Popen([sys.executable, "-c", _SERVER_SCRIPT], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, cwd=REPO)

    def alive(self):
        return self.proc.poll() is None

    def run(self, argv, cwd, timeout):
        import select
        self.proc.stdin.write(json.dumps([argv, str(cwd)]) + "\n")
        self.proc.stdin.flush()
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        if not ready:
            self.proc.kill()
            raise subprocess.TimeoutExpired(argv, timeout)
        line = self.proc.stdout.readline()
        if not line:  # the process died (a crash, a signal): report it as a shell would
            code = self.proc.wait()
            return subprocess.CompletedProcess(argv, code, "", f"the CLI process died with {code}")
        code, out, err = json.loads(line)
        return subprocess.CompletedProcess(argv, code, out, err)


def cli_servers_cpu_seconds():
    """User + system CPU seconds of the long-lived CLI processes so far (Linux /proc; 0 elsewhere)."""
    total = 0.0
    for server in _servers:
        try:
            with open(f"/proc/{server.proc.pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        except (OSError, ValueError, IndexError):
            pass
    return total


def _fresh_process(args, cwd, timeout, env):
    full_env = dict(os.environ, **(env or {}))
    return subprocess.run([sys.executable, "-m", "sandbox.cli", *args], capture_output=True,
                          text=True, cwd=cwd or REPO, timeout=timeout, env=full_env)


def run_cli(*args, cwd=None, timeout=300, env=None, fresh=False):
    """Run ``sandbox ARGS...`` as from a shell in ``cwd``; returns a CompletedProcess (text).
    ``fresh=True`` (or ``env``, or ``--with``) runs it in a new process of its own."""
    args = [str(a) for a in args]
    if fresh or env or "--with" in args:
        return _fresh_process(args, cwd, timeout, env)
    _servers[:] = [server for server in _servers if server.alive()]
    for server in _servers + [None]:
        if server is None:  # every running CLI process holds another runtime: start one more
            server = _CliServer()
            _servers.append(server)
        done = server.run(args, cwd or REPO, timeout)
        if not (done.returncode == 2 and _OTHER_RUNTIME in done.stderr):
            return done


def numerical_gradient(energy, x, eps=1e-6):
    """Central-difference gradient of ``energy(x)`` (x a float64 array of any shape)."""
    import numpy as np
    x = np.array(x, dtype=np.float64)
    grad = np.zeros_like(x)
    flat, g = x.reshape(-1), grad.reshape(-1)
    for i in range(flat.size):
        old = flat[i]
        flat[i] = old + eps
        e_plus = energy(x)
        flat[i] = old - eps
        e_minus = energy(x)
        flat[i] = old
        g[i] = (e_plus - e_minus) / (2 * eps)
    return grad


def digest_of(arrays):
    h = hashlib.sha256()
    for k, v in sorted(arrays.items()):
        h.update(k.encode())
        h.update(v.tobytes())
    return h.hexdigest()


# -- the labs: grading the test submissions -----------------------------------------------------
def grade_lab(lesson, submission):
    """The grader's report on tests/submissions/LESSON/SUBMISSION.py, or on the lesson's untouched
    exercise.py (the stubs) for ``submission="stubs"``; nothing printed."""
    from sandbox.grade import grade
    path = (os.path.join(REPO, "lessons", lesson, "exercise.py") if submission == "stubs" else
            os.path.join(REPO, "tests", "submissions", lesson, f"{submission}.py"))
    return grade(lesson, path, stream=None)


def marks(report):
    """{check name: (score, max score, feedback)}."""
    return {t["name"]: (t["score"], t["max_score"], t["output"]) for t in report["tests"]}


def lost_scores(report):
    """{check name: score} of the checks that lost points."""
    return {t["name"]: t["score"] for t in report["tests"] if t["score"] < t["max_score"]}


def lost(report):
    """The checks that lost points: a unit check by its function's name (its name before the
    colon), a scene check by its whole name."""
    return {t["name"] if t["name"].startswith("scene") else t["name"].split(":")[0]
            for t in report["tests"] if t["score"] < t["max_score"]}


def failed_feedback(report):
    """The feedback of every check that lost points."""
    return [t["output"] for t in report["tests"] if t["score"] < t["max_score"]]


def lost_unit_feedback(report):
    """The feedback of the first unit check (not a scene check) that lost points."""
    return next(t["output"] for t in report["tests"]
                if t["score"] < t["max_score"] and not t["name"].startswith("scene"))


def feedback(report, name_start):
    """The feedback of the first check whose name starts with ``name_start``."""
    return next(t["output"] for t in report["tests"] if t["name"].startswith(name_start))


def assert_full_marks(report, score, checks):
    """The lesson's own functions pass every one of the lab's ``checks`` checks, ``score`` points."""
    assert report["score"] == report["max_score"] == score, marks(report)
    assert len(report["tests"]) == checks


def assert_not_implemented(report):
    """The untouched stubs score 0, and every check says the exercise is not implemented yet."""
    assert report["score"] == 0, marks(report)
    assert all(t["output"].startswith("not implemented yet") for t in report["tests"]), marks(report)


def assert_lost(report, expected, *symptoms):
    """A broken submission loses points on exactly the checks ``expected`` (as :func:`lost` names
    them), and the feedback of one of them names each of ``symptoms``."""
    assert lost(report) == expected, [(t["name"], t["output"]) for t in report["tests"]]
    failed = failed_feedback(report)
    for symptom in symptoms:
        assert any(symptom in text for text in failed), (symptom, failed)


def assert_lost_scores(report, expected, symptoms):
    """A broken submission keeps exactly the scores ``expected`` ({check name: score}) on the
    checks that lose points, and each check's feedback in ``symptoms`` ({check name: text}) names
    its text."""
    got = marks(report)
    assert lost_scores(report) == expected, got
    for check, symptom in symptoms.items():
        assert symptom in got[check][2], got[check][2]


def assert_judged_as_theory_predicts(lesson, case, *stopped_says):
    """The report's judge on one of the lesson's hard cases: the verdict theory predicts, never
    "not caught" (past the guard); where the guard stopped it, its message says each of
    ``stopped_says`` (the limit it names)."""
    from sandbox.report import judge
    outcome = judge(lesson, case)
    assert outcome.verdict != "not caught", (case.method, case.case, outcome.detail)
    assert outcome.verdict == case.expect, (case.method, case.case, outcome.detail)
    if outcome.verdict == "stopped":
        for said in stopped_says:
            assert said in outcome.detail, outcome.detail
