"""The ragdoll lab: the lesson's own functions get full marks, the stubs zero with their hints,
each broken submission loses exactly the checks its mistake breaks, with feedback naming the
symptom; and the lesson's hard cases are judged as theory predicts, none of them "not caught"."""
import pytest

from helpers import (assert_full_marks, assert_judged_as_theory_predicts, assert_lost, assert_not_implemented,
                     feedback, grade_lab, lost_unit_feedback)
from lessons.ragdoll.stability import cases

pytestmark = pytest.mark.xdist_group("ragdoll_lab")  # one worker grades the submissions, once

BROKEN = {  # submission: (the checks it loses, a symptom its feedback names)
    "missing_dt2": ({"verlet_step", "scene: free fall follows the parabola",
                     "scene: friction stops a slide after v²/(2 μ g)",
                     "scene: the default drop keeps its joints and stays out of the surfaces",
                     "answer"},  # the energy's factor per second given for the velocity's
                    "is the acceleration multiplied by dt instead of dt²?"),
    "sequential": ({"sticks_in_parallel", "scene: the mirror-symmetric ragdoll stays symmetric"},
                   "the mirror-symmetric ragdoll lost its symmetry"),
    "flipped_stick": ({"stick_correction", "scene: a stretched ragdoll comes back to its rest lengths",
                       "scene: a tumbling ragdoll keeps Σ m v", "scene: the mirror-symmetric ragdoll stays symmetric",
                       "scene: the default drop keeps its joints and stays out of the surfaces"},
                      "the stretched ragdoll's joints stretch further instead of coming back"),
}


@pytest.fixture(scope="module")
def reports():
    """Every submission graded once (one after the other: the grader judges in this process's
    Taichi runtime, which only its main thread may use)."""
    return {name: grade_lab("ragdoll", name) for name in ["reference", "stubs", *BROKEN]}


def test_the_lessons_own_functions_get_full_marks(reports):
    assert_full_marks(reports["reference"], score=14, checks=13)  # 12 for the functions, 2 for the numeric answers


def test_untouched_stubs_get_zero_with_their_hints(reports):
    report = reports["stubs"]
    assert_not_implemented(report)
    assert "sequential (Gauss–Seidel)" in feedback(report, "sticks_in_parallel")


@pytest.mark.parametrize("name", sorted(BROKEN))
def test_broken_submissions_lose_what_their_mistake_breaks(reports, name):
    expected_lost, symptom = BROKEN[name]
    report = reports[name]
    assert_lost(report, expected_lost, symptom)
    unit = lost_unit_feedback(report)
    assert "it matches" in unit or "opposite sign" in unit, unit  # the unit check names the pattern too
    if name == "missing_dt2":
        assert feedback(report, "answer: the factor on the velocity").endswith(
            "— that is the energy's factor, not the velocity's")


def test_hard_cases_are_judged_as_theory_predicts_and_none_escapes_the_guard():
    for case in cases(quick=True):
        assert_judged_as_theory_predicts("ragdoll", case, "limit: largest move per substep")


def test_functions_that_do_nothing_score_0():
    # The stubs with only their todo() lines deleted: every check, the scene checks too, must fail.
    report = grade_lab("ragdoll", "do_nothing")
    assert report["score"] == 0, [(t["name"], t["output"]) for t in report["tests"] if t["score"]]
