"""``sandbox autograder LESSON --out autograder.zip``: a Gradescope autograder for one lesson.

The zip holds what Gradescope's documented layout asks for: ``setup.sh`` (run once, as root,
when the image is built: Python, the sandbox's dependencies, an unprivileged user ``student``)
and ``run_autograder`` (run per submission: grades ``/autograder/submission/*.py`` into
``/autograder/results/results.json``), plus the sandbox itself under ``src/``.

``run_autograder`` runs the grader as root and the student's code (the worker) as ``student``,
Taichi on one thread, within ``--deadline`` of Gradescope's own limit. Its root folder is
``$AUTOGRADER_ROOT`` (default ``/autograder``), so that a test can run it in a temporary folder
with the same layout.
"""
import os
import stat
import zipfile

from .errors import ParamError

SETUP = """#!/usr/bin/env bash
# Gradescope runs this once, as root, while it builds the autograder's image.
set -euo pipefail
apt-get update
apt-get install -y python3 python3-pip python3-venv
python3 -m venv /opt/sandbox-venv
/opt/sandbox-venv/bin/pip install --no-cache-dir {dependencies}
id -u student >/dev/null 2>&1 || useradd --create-home --shell /usr/sbin/nologin student
"""

RUN = """#!/usr/bin/env bash
# Gradescope runs this per submission, as root: grade it into results/results.json.
set -u
ROOT="${{AUTOGRADER_ROOT:-/autograder}}"
PYTHON="${{SANDBOX_PYTHON:-/opt/sandbox-venv/bin/python}}"
RESULTS="$ROOT/results/results.json"
mkdir -p "$ROOT/results"
export PYTHONPATH="$ROOT/source/src"
export SANDBOX_GRADE_THREADS=1            # Gradescope's default container has half a CPU
export SANDBOX_KERNEL_CACHE="$ROOT/source/kernel-cache"
if [ "$(id -u)" = 0 ] && id -u student >/dev/null 2>&1; then
    export SANDBOX_GRADE_USER=student     # the student's code runs unprivileged
fi
SUBMISSION="$ROOT/submission/exercise.py"
if [ ! -f "$SUBMISSION" ]; then
    SUBMISSION="$(find "$ROOT/submission" -maxdepth 2 -name '*.py' -type f | sort | head -n 1)"
fi
SEED=()
{seeded}if [ -f "$ROOT/submission_metadata.json" ]; then  # the student's own inputs, from their Gradescope id
{seeded}    STUDENT="$("$PYTHON" -c 'import json, sys; print(json.load(open(sys.argv[1]))["users"][0]["id"])' \\
{seeded}        "$ROOT/submission_metadata.json" 2>/dev/null)"
{seeded}    if [ -n "$STUDENT" ]; then SEED=(--seed-from "$STUDENT"); fi
{seeded}fi
"$PYTHON" -m sandbox.cli grade {lesson} "${{SUBMISSION:-$ROOT/submission/exercise.py}}" --json "$RESULTS" \\
    --deadline {deadline} --timeout {timeout}{lang} ${{SEED[@]+"${{SEED[@]}}"}}
status=$?
if [ ! -s "$RESULTS" ]; then  # the grader itself failed: say so rather than leave nothing
    printf '{{"score": 0, "output": "the autograder failed (exit %s); ask your teacher", "tests": []}}\\n' \\
        "$status" > "$RESULTS"
fi
exit 0
"""


def build(lesson, out, deadline=540.0, timeout=60.0, lang="en", seeded=False):
    """Write the autograder zip for ``lesson`` to ``out``, its feedback in ``lang``; returns its path.
    seeded: each student's checks drawn from their Gradescope user id (submission_metadata.json)."""
    from .feedback import check_language
    from .grade import check_limit, check_names
    check_names(lesson)
    check_language(lang)
    deadline, timeout = check_limit("--deadline", deadline), check_limit("--timeout", timeout)
    if not out.endswith(".zip"):
        raise ParamError(f"--out {out!r}: give a .zip path")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    dependencies = " ".join(_dependencies(root))
    tmp = out + ".tmp"
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        _add(z, "setup.sh", SETUP.format(dependencies=dependencies), executable=True)
        _add(z, "run_autograder", RUN.format(lesson=lesson, deadline=f"{deadline:g}", timeout=f"{timeout:g}",
                                             lang="" if lang == "en" else f" --lang {lang}",
                                             seeded="" if seeded else "# "), executable=True)
        for package in ("sandbox", "lessons"):
            for folder, dirs, files in os.walk(os.path.join(root, package)):
                dirs[:] = [d for d in dirs if d != "__pycache__"]
                for name in files:
                    if name.endswith((".py", ".md", ".json", ".txt")):
                        path = os.path.join(folder, name)
                        z.write(path, os.path.join("src", os.path.relpath(path, root)))
    os.replace(tmp, out)
    return out


def _dependencies(root):
    """pyproject.toml's ``dependencies`` (the grader needs nothing else)."""
    import re
    text = open(os.path.join(root, "pyproject.toml")).read()
    found = re.search(r"^dependencies\s*=\s*\[([^\]]*)\]", text, re.M)
    return [d.strip().strip("\"'") for d in found.group(1).split(",") if d.strip()] if found else []


def _add(z, name, text, executable=False):
    info = zipfile.ZipInfo(name)
    info.external_attr = ((0o755 if executable else 0o644) | stat.S_IFREG) << 16
    info.compress_type = zipfile.ZIP_DEFLATED
    z.writestr(info, text)
