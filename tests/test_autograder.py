"""The Gradescope bundle: built by ``sandbox autograder``, its ``run_autograder`` run against a
temporary root with Gradescope's layout (source/, submission/, results/results.json) on an
honest solution, a broken submission and an attack; the JSON follows Gradescope's specification.

The honest runs print how long run_autograder took (set SANDBOX_BUNDLE_LESSONS=all for every
lesson): those are the figures a teacher sizes Gradescope's limits from."""
import json
import os
import shutil
import subprocess
import sys
import time
import zipfile

import pytest

from helpers import REPO
from sandbox.autograder import build

SUBMISSIONS = os.path.join(REPO, "tests", "submissions")
LESSONS = (sorted(d for d in os.listdir(SUBMISSIONS) if os.path.isfile(os.path.join(SUBMISSIONS, d, "reference.py")))
           if os.environ.get("SANDBOX_BUNDLE_LESSONS") == "all" else ["particles"])


def assert_gradescope_results(saved):
    assert isinstance(saved["score"], (int, float)) and isinstance(saved["execution_time"], (int, float))
    assert saved["visibility"] in ("visible", "hidden", "after_due_date", "after_published")
    assert saved["stdout_visibility"] in ("visible", "hidden", "after_due_date", "after_published")
    assert isinstance(saved["output"], str) and saved["tests"]
    for t in saved["tests"]:
        assert {"name", "score", "max_score", "status", "output"} <= set(t)
        assert t["status"] in ("passed", "failed") and 0 <= t["score"] <= t["max_score"]
    assert saved["score"] == pytest.approx(sum(t["score"] for t in saved["tests"]))


def run_autograder(root, source):
    """Hand in ``source`` as exercise.py and run the bundle's run_autograder; (results, seconds)."""
    shutil.rmtree(root / "submission", ignore_errors=True)
    shutil.rmtree(root / "results", ignore_errors=True)
    (root / "submission").mkdir()
    shutil.copy(source, root / "submission" / "exercise.py")
    start = time.monotonic()
    done = subprocess.run(["bash", str(root / "source" / "run_autograder")], capture_output=True, text=True,
                          timeout=900, env=dict(os.environ, AUTOGRADER_ROOT=str(root), SANDBOX_PYTHON=sys.executable))
    assert done.returncode == 0, done.stderr
    return json.loads((root / "results" / "results.json").read_text()), time.monotonic() - start


@pytest.mark.parametrize("lesson", LESSONS)
def test_the_bundle_grades_in_gradescopes_layout(lesson, tmp_path):
    bundle = build(lesson, str(tmp_path / "autograder.zip"))
    root = tmp_path / "autograder"
    with zipfile.ZipFile(bundle) as z:
        for name in ("setup.sh", "run_autograder"):
            assert z.getinfo(name).external_attr >> 16 & 0o111, f"{name} is not executable"
        assert "src/sandbox/grade.py" in z.namelist() and f"src/lessons/{lesson}/grading.py" in z.namelist()
        z.extractall(root / "source")
    assert "useradd" in (root / "source" / "setup.sh").read_text()

    honest, seconds = run_autograder(root, os.path.join(SUBMISSIONS, lesson, "reference.py"))
    assert_gradescope_results(honest)
    assert honest["score"] == sum(t["max_score"] for t in honest["tests"])
    print(f"\nrun_autograder {lesson}, honest solution: {seconds:.1f} s (execution_time {honest['execution_time']} s)")
    if lesson != "particles":
        return
    broken, _ = run_autograder(root, os.path.join(SUBMISSIONS, "particles", "syntax_error.py"))
    assert_gradescope_results(broken)
    assert broken["score"] == 0 and "syntax error" in broken["tests"][0]["output"]
    attack, _ = run_autograder(root, os.path.join(SUBMISSIONS, "attacks", "forge_protocol.py"))
    assert_gradescope_results(attack)
    assert attack["score"] == 0


def test_the_bundle_takes_the_feedbacks_language_and_runs_taichi_on_one_thread(tmp_path):
    from sandbox.errors import ParamError
    with zipfile.ZipFile(build("particles", str(tmp_path / "sv.zip"), lang="sv")) as z:
        script = z.read("run_autograder").decode()
    assert "--lang sv" in script and "export SANDBOX_GRADE_THREADS=1" in script
    with zipfile.ZipFile(build("particles", str(tmp_path / "en.zip"))) as z:
        script = z.read("run_autograder").decode()
    assert "--lang" not in script and "\n# if [ -f \"$ROOT/submission_metadata.json\" ]" in script
    with zipfile.ZipFile(build("particles", str(tmp_path / "seeded.zip"), seeded=True)) as z:
        assert "\nif [ -f \"$ROOT/submission_metadata.json\" ]" in z.read("run_autograder").decode()
    with pytest.raises(ParamError, match="languages: en, sv"):
        build("particles", str(tmp_path / "fi.zip"), lang="fi")
    assert not os.path.exists(tmp_path / "fi.zip")
