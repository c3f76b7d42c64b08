"""The springs lab: the lesson's own functions get full marks, the stubs zero with their hints,
each broken submission loses exactly the checks its mistake breaks, with feedback naming the
symptom; and the lesson's hard cases are judged as theory predicts, none of them "not caught"."""
import os

import pytest

from helpers import REPO
from lessons.springs.stability import cases
from sandbox.grade import grade
from sandbox.report import judge

SUBMISSIONS = os.path.join(REPO, "tests", "submissions", "springs")
STUBS = os.path.join(REPO, "lessons", "springs", "exercise.py")
ONE_SPRING = {"scene: one spring rings at √(2 k_s/m)", "scene: one spring's damping decays as exp(-k_d t/m)"}
CLOTH = "scene: the default cloth hangs"
IMPLICIT = {"scene: implicit Euler carries the stiff cloth", "scene: implicit Euler crushes the jelly"}


def lost(report):
    """The checks that lost points, a unit check by its function's name."""
    return {t["name"].split(":")[0] if not t["name"].startswith("scene") else t["name"]
            for t in report["tests"] if t["score"] < t["max_score"]}


def feedback(report, name):
    return next(t["output"] for t in report["tests"] if t["name"].startswith(name))


def test_the_lessons_own_functions_get_full_marks():
    report = grade("springs", os.path.join(SUBMISSIONS, "reference.py"), stream=None)
    assert report["score"] == report["max_score"] == 12, [t["output"] for t in report["tests"]]
    assert len(report["tests"]) == 11


def test_untouched_stubs_get_zero_with_their_hints():
    report = grade("springs", STUBS, stream=None)
    assert report["score"] == 0
    assert all(t["output"].startswith("not implemented yet") for t in report["tests"])
    assert "mind the ½" in feedback(report, "spring_energy")
    assert "dt in both" in feedback(report, "symplectic_euler_step")


@pytest.mark.parametrize("name, expected_lost, symptoms", [
    # The springs push: every scene with springs explodes, and each says why.
    ("flipped_force", {"spring_force", "scene: the chain keeps its energy", CLOTH} | ONE_SPRING | IMPLICIT,
     {"spring_force": "opposite sign", CLOTH: "the cloth explodes", "scene: one spring rings": "flies apart"}),
    # x' = x + v': the free fall is 1/dt too fast and the cloth explodes, though its springs pull.
    ("missing_dt", {"symplectic_euler_step", "scene: free fall follows symplectic Euler", CLOTH},
     {"symplectic_euler_step": "missing its dt", "scene: free fall": "the position update is missing its dt",
      CLOTH: "the springs pull as they should"}),
    # Reversed damping: the spring still rings at its frequency, but grows; the cloth gains energy.
    ("damping_sign", {"spring_force", "scene: one spring's damping decays as exp(-k_d t/m)", CLOTH},
     {"spring_force": "damping has the opposite sign", "scene: one spring's damping": "GROWS",
      CLOTH: "energy grew"}),
])
def test_broken_submissions_lose_what_their_mistake_breaks(name, expected_lost, symptoms):
    report = grade("springs", os.path.join(SUBMISSIONS, f"{name}.py"), stream=None)
    assert lost(report) == expected_lost, [(t["name"], t["output"]) for t in report["tests"]]
    for check, symptom in symptoms.items():
        assert symptom in feedback(report, check), feedback(report, check)
    if name == "flipped_force":
        assert "the springs push instead of pull" in feedback(report, CLOTH)


def test_hard_cases_are_judged_as_theory_predicts_and_none_escapes_the_guard():
    for case in cases(quick=True):
        outcome = judge("springs", case)
        assert outcome.verdict != "not caught", (case.case, outcome.detail)
        assert outcome.verdict == case.expect, (case.method, case.case, outcome.detail)
        if outcome.verdict == "stopped":
            assert "limit: dt·ω" in outcome.detail and "dt·ω < 2" in outcome.detail, outcome.detail
