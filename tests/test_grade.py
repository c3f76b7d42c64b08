"""The grader: the lesson's own functions get full marks, stubs zero with hints, and each kind of
broken submission loses exactly the checks its mistake breaks, with feedback naming the symptom."""
import json
import os
import shutil

import pytest

from helpers import REPO, assert_not_implemented, feedback, grade_lab, lost_scores, run_cli
from sandbox.grade import grade, grade_folder

SUBMISSIONS = os.path.join(REPO, "tests", "submissions", "particles")


def scores(report):
    return {t["name"]: t["score"] for t in report["tests"]}


def test_the_lessons_own_functions_get_full_marks_in_gradescope_format(tmp_path):
    path = tmp_path / "results.json"
    report = grade("particles", os.path.join(SUBMISSIONS, "reference.py"), str(path), stream=None)
    assert report["score"] == report["max_score"] == 10
    saved = json.loads(path.read_text())
    assert saved["score"] == 10 and len(saved["tests"]) == 8
    assert {"name", "score", "max_score", "output"} <= set(saved["tests"][0])


def test_untouched_stubs_get_zero_with_their_hints():
    report = grade_lab("particles", "stubs")
    assert_not_implemented(report)
    assert "dt squared" in feedback(report, "verlet_step")


@pytest.mark.parametrize("name, lost, symptom", [
    ("missing_dt2", {"verlet_step", "scene: Verlet is exact on the projectile",
                     "scene: Verlet with drag is second order"}, "dt instead of dt²"),
    ("flipped_sign", {"acceleration: a = g - k v", "verlet_step", "scene: Verlet is exact on the projectile",
                      "scene: Euler errs by g t dt/2", "scene: Verlet with drag is second order",
                      "scene: the fountain stays stable and in its box"}, "sign of gravity"),
    ("swapped_euler", {"symplectic_euler_step", "scene: Euler errs by g t dt/2"}, "update order swapped"),
])
def test_broken_submissions_lose_what_their_mistake_breaks(name, lost, symptom):
    report = grade_lab("particles", name)
    assert set(lost_scores(report)) == lost
    assert any(symptom in t["output"] for t in report["tests"])


def test_a_syntax_error_costs_every_check_and_still_writes_the_json(tmp_path):
    path = tmp_path / "r.json"
    report = grade("particles", os.path.join(SUBMISSIONS, "syntax_error.py"), str(path), stream=None)
    assert report["score"] == 0 and path.exists()
    assert all("line 5: syntax error" in t["output"] for t in report["tests"])


def test_nan_and_a_flood_of_prints_are_contained():
    report = grade("particles", os.path.join(SUBMISSIONS, "noisy_nan.py"), stream=None)
    assert "NaN" in feedback(report, "acceleration")
    assert scores(report)["explicit_euler_step"] == 1
    assert all(len(t["output"]) < 5000 and "debug" not in t["output"] for t in report["tests"])


def test_an_infinite_loop_costs_its_checks_and_the_others_still_run():
    # Three checks loop forever and each costs the whole time limit; the grader's default (60 s)
    # stays as it is. 4 s is over 3x the slowest honest check here, a fresh worker's start-up
    # and compile on an empty kernel cache included (1.3 s measured on the 2-core machine).
    report = grade("particles", os.path.join(SUBMISSIONS, "infinite_loop.py"), timeout=4, stream=None)
    s = scores(report)
    assert s["verlet_step"] == 0 and "timed out" in feedback(report, "verlet_step")
    assert s["acceleration: a = g - k v"] == 1 and s["symplectic_euler_step"] == 1
    assert s["scene: Euler errs by g t dt/2"] == 2


def test_a_folder_is_graded_into_one_csv_and_a_json_per_student(tmp_path):
    folder = tmp_path / "handins"
    folder.mkdir()
    for student, source in (("alice", "reference.py"), ("bob", "swapped_euler.py"), ("carol", "syntax_error.py")):
        shutil.copy(os.path.join(SUBMISSIONS, source), folder / f"{student}.py")
    csv_path = grade_folder("particles", str(folder), str(tmp_path / "grades"), stream=None)
    lines = open(csv_path).read().strip().splitlines()
    assert lines[0].startswith("student,acceleration") and lines[0].endswith(",total")
    totals = {row.split(",")[0]: float(row.split(",")[-1]) for row in lines[1:]}
    assert totals == {"alice": 10.0, "bob": 8.0, "carol": 0.0}
    assert sorted(os.listdir(tmp_path / "grades")) == ["alice.json", "bob.json", "carol.json", "grades.csv"]
    assert sorted(os.listdir(folder)) == ["alice.py", "bob.py", "carol.py"]  # nothing written beside them


def test_grade_cli_prints_the_report_and_exits_0(tmp_path):
    out = run_cli("grade", "particles", os.path.join(SUBMISSIONS, "reference.py"), "--json", tmp_path / "r.json")
    assert out.returncode == 0, out.stderr
    assert "10 / 10" in out.stdout and (tmp_path / "r.json").exists()
