"""The pressure lab: the lesson's own functions get full marks, the stubs zero with their hints,
each broken submission loses exactly the checks its mistake breaks, with feedback naming the
symptom; and the lesson's hard cases are judged as theory predicts, none of them "not caught"."""
import os

import pytest

from helpers import REPO
from lessons.pressure.stability import cases
from sandbox.grade import grade
from sandbox.report import judge

SUBMISSIONS = os.path.join(REPO, "tests", "submissions", "pressure")
STUBS = os.path.join(REPO, "lessons", "pressure", "exercise.py")
BREATHING = {"scene: the free balloon breathes around A_eq", "scene: the breathing's frequency",
             "scene: the damping's decay rate"}


def lost(report):
    return {t["name"].split(":")[0] if not t["name"].startswith("scene") else t["name"]
            for t in report["tests"] if t["score"] < t["max_score"]}


def test_the_lessons_own_functions_get_full_marks():
    report = grade("pressure", os.path.join(SUBMISSIONS, "reference.py"), stream=None)
    assert report["score"] == report["max_score"] == 10, [t["output"] for t in report["tests"]]
    assert len(report["tests"]) == 9


def test_untouched_stubs_get_zero_with_their_hints():
    report = grade("pressure", STUBS, stream=None)
    assert report["score"] == 0
    assert all(t["output"].startswith("not implemented yet") for t in report["tests"])
    assert "mind the ½" in next(t["output"] for t in report["tests"] if t["name"].startswith("shoelace_term"))


@pytest.mark.parametrize("name, expected_lost, symptom", [
    ("flipped_pressure", {"pressure_force", "scene: free flight keeps Σ m v",
                          "scene: the default balloon lands and bounces"} | BREATHING,
     "the balloon collapses inwards"),
    ("area_without_half", {"shoelace_term", "scene: the free balloon breathes around A_eq",
                           "scene: the breathing's frequency"}, "is the shoelace area missing its ½?"),
    ("undamped_spring", {"spring_force", "scene: the damping's decay rate"},
     "is the damping term k_d (v_i - v_j)·d̂ missing?"),
])
def test_broken_submissions_lose_what_their_mistake_breaks(name, expected_lost, symptom):
    report = grade("pressure", os.path.join(SUBMISSIONS, f"{name}.py"), stream=None)
    assert lost(report) == expected_lost, [(t["name"], t["output"]) for t in report["tests"]]
    failed = [t["output"] for t in report["tests"] if t["score"] < t["max_score"]]
    assert any(symptom in text for text in failed), failed
    unit = next(t["output"] for t in report["tests"] if t["name"].split(":")[0] in expected_lost)
    assert "every result" in unit or "it matches" in unit, unit  # the unit check names the pattern too


def test_hard_cases_are_judged_as_theory_predicts_and_none_escapes_the_guard():
    for case in cases(quick=True):
        outcome = judge("pressure", case)
        assert outcome.verdict != "not caught", (case.case, outcome.detail)
        assert outcome.verdict == case.expect, (case.case, outcome.detail)
        if outcome.verdict == "stopped":
            assert "limit: dt·ω" in outcome.detail, outcome.detail
