"""The pressure lab: the lesson's own functions get full marks, the stubs zero with their hints,
each broken submission loses exactly the checks its mistake breaks, with feedback naming the
symptom; and the lesson's hard cases are judged as theory predicts, none of them "not caught"."""
import pytest

from helpers import (assert_full_marks, assert_judged_as_theory_predicts, assert_lost, assert_not_implemented,
                     feedback, grade_lab, lost_unit_feedback)
from lessons.pressure.stability import cases

BREATHING = {"scene: the free balloon breathes around A_eq", "scene: the breathing's frequency",
             "scene: the damping's decay rate"}


def test_the_lessons_own_functions_get_full_marks():
    assert_full_marks(grade_lab("pressure", "reference"), score=11, checks=10)  # and 1 numeric answer


def test_untouched_stubs_get_zero_with_their_hints():
    report = grade_lab("pressure", "stubs")
    assert_not_implemented(report)
    assert "mind the ½" in feedback(report, "shoelace_term")


@pytest.mark.parametrize("name, expected_lost, symptom", [
    ("flipped_pressure", {"pressure_force", "scene: free flight keeps Σ m v",
                          "scene: the default balloon lands and bounces"} | BREATHING,
     "the balloon collapses inwards"),
    ("area_without_half", {"shoelace_term", "scene: the free balloon breathes around A_eq",
                           "scene: the breathing's frequency"}, "is the shoelace area missing its ½?"),
    # (and γ answered as the amplitude's rate γ/2)
    ("undamped_spring", {"spring_force", "scene: the damping's decay rate", "answer"},
     "is the damping term k_d (v_i - v_j)·d̂ missing?"),
])
def test_broken_submissions_lose_what_their_mistake_breaks(name, expected_lost, symptom):
    report = grade_lab("pressure", name)
    assert_lost(report, expected_lost, symptom)
    unit = lost_unit_feedback(report)
    assert "every result" in unit or "it matches" in unit, unit  # the unit check names the pattern too
    if name == "undamped_spring":
        assert feedback(report, "answer: the breathing's damping rate").endswith(
            "is too small: not within ±2% of the lesson's value — that is γ/2, the amplitude's rate: γ is the energy's")
        assert "spring_force failed its unit check" in feedback(report, "scene: the damping's decay rate")


def test_hard_cases_are_judged_as_theory_predicts_and_none_escapes_the_guard():
    for case in cases(quick=True):
        assert_judged_as_theory_predicts("pressure", case, "limit: dt·ω")


def test_functions_that_do_nothing_score_0():
    # The stubs with only their todo() lines deleted: every check, the scene checks too, must fail.
    report = grade_lab("pressure", "do_nothing")
    assert report["score"] == 0, [(t["name"], t["output"]) for t in report["tests"] if t["score"]]
