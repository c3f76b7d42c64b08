"""The shape_matching lab: the grader gives the lesson's own functions full marks and the stubs
zero with their hints; each broken submission loses exactly the checks its mistake breaks, with
feedback naming the symptom; the hard cases are stable or stopped as theory says, and never slip
past the guard."""
import pytest

from helpers import (assert_full_marks, assert_judged_as_theory_predicts, assert_lost_scores, assert_not_implemented,
                     grade_lab, marks)
from lessons.shape_matching import stability

LESSON = "shape_matching"

ROTATION = "optimal_rotation: R of A_pq, always a rotation"
GOAL = "goal_position: g = T q + x_cm"
PULL = "goal_pull_velocity: v' = v + α (g − x)/dt + dt g"
ONE_STEP = "scene: one step from rest goes α of the way to the goals"
MOMENTUM = "scene: free bodies keep their momentum"
MIRRORED = "scene: a mirrored body turns back, R a rotation"
SQUASH = "scene: squash: the box recovers within 1 %"
STIFFNESS = ("answer: a point's stiffness α m / dt² in the default scene, task 5 (N/m) "
             "(ANSWERS['point_stiffness'])")


def test_the_lessons_own_functions_get_full_marks():
    assert_full_marks(grade_lab(LESSON, "reference"), score=15, checks=11)  # and 2 numeric answers


def test_untouched_stubs_get_zero_with_their_hints():
    report = grade_lab(LESSON, "stubs")
    assert_not_implemented(report)
    assert "divided by dt" in marks(report)[PULL][2]
    assert "p first, then q" in marks(report)["moment_matrix: A_pq = Σ w p qᵀ"][2]


@pytest.mark.parametrize("name, lost, symptoms", [
    ("reflected_rotation", {ROTATION: 0, MIRRORED: 0},
     {ROTATION: "R has det −1", MIRRORED: "R has det −1 (8 of 8 bodies at the end"}),
    ("pull_without_dt", {PULL: 0, ONE_STEP: 0, SQUASH: 0, STIFFNESS: 0},
     {PULL: "not divided by dt", ONE_STEP: "the points barely move", SQUASH: "slumps before the plate",
      STIFFNESS: "ANSWERS['point_stiffness'] = 0.9 N/m is too small: not within ±2% of the lesson's value — that "
                 "is α m / dt"}),
    ("goal_without_centre", {GOAL: 0, ONE_STEP: 0, MOMENTUM: 0, SQUASH: 0},
     {GOAL: "lacks the centre of mass", ONE_STEP: "placed at the origin (0, 0)", MOMENTUM: "pushes the bodies as a whole"}),
])
def test_broken_submissions_lose_what_their_mistake_breaks(name, lost, symptoms):
    assert_lost_scores(grade_lab(LESSON, name), lost, symptoms)


@pytest.mark.parametrize("case", stability.cases(quick=True), ids=lambda c: f"{c.method}: {c.case}")
def test_the_hard_cases_are_stable_or_stopped_by_the_energy_guard(case):
    assert_judged_as_theory_predicts(LESSON, case, "energy.total")


def test_functions_that_do_nothing_score_0():
    # The stubs with only their todo() lines deleted: every check, the scene checks too, must fail.
    report = grade_lab("shape_matching", "do_nothing")
    assert report["score"] == 0, [(t["name"], t["output"]) for t in report["tests"] if t["score"]]
