"""The fem lab: the grader gives the lesson's own functions full marks and the stubs zero with their
hints; each broken submission loses exactly the checks its mistake breaks, with feedback naming the
symptom; the hard cases are stable or stopped as theory says, and never slip past the guard."""
import pytest

from helpers import (assert_full_marks, assert_judged_as_theory_predicts, assert_lost_scores, assert_not_implemented,
                     grade_lab, marks)
from lessons.fem import stability

LESSON = "fem"

LAME = "lame: μ = E/(2(1+ν)), λ = Eν/((1+ν)(1−2ν))"
NEO_HOOKEAN = "piola_stress, neo_hookean: P = μ(F − F⁻ᵀ) + λ ln(J) F⁻ᵀ, extended"
CORNER = "corner_force: H = −W P D_m⁻ᵀ"
FORCES = "scene: forces are −∂E/∂x, zero at rest"
CANTILEVER = "scene: the cantilever sags as Euler–Bernoulli says"
SWING = "scene: the swinging beam keeps its energy"
CRUSH = "scene: crush: triangles invert and recover"
GROWTH = ("answer: the factor by which ω_max grew from the default beam to the stiff one, task 5 "
          "(ANSWERS['omega_growth'])")


def test_the_lessons_own_functions_get_full_marks():
    assert_full_marks(grade_lab(LESSON, "reference"), score=14, checks=11)  # and 2 numeric answers


def test_untouched_stubs_get_zero_with_their_hints():
    report = grade_lab(LESSON, "stubs")
    assert_not_implemented(report)
    assert "TRANSPOSE" in marks(report)[CORNER][2]
    assert "neo_hookean_volume" in marks(report)[NEO_HOOKEAN][2]


@pytest.mark.parametrize("name, lost, symptoms", [
    ("missing_transpose", {CORNER: 0, FORCES: 0, CANTILEVER: 0, SWING: 0, CRUSH: 0},
     {CORNER: "needs its transpose", FORCES: "not −∂E/∂x", SWING: "missing transpose"}),
    ("flipped_neo_hookean", {NEO_HOOKEAN: 0, FORCES: 1.5, CRUSH: 0},
     {NEO_HOOKEAN: "wrong sign", FORCES: "neo_hookean: deformed: f = +∂E/∂x", CRUSH: "sign of P"}),
    ("swapped_lame", {LAME: 0, CANTILEVER: 0, GROWTH: 0},
     {LAME: "μ and λ come out swapped", CANTILEVER: "are μ and λ swapped?",
      GROWTH: "is too large: not within ±2% of the lesson's value — that is E's factor: ω_max grows as √E"}),
])
def test_broken_submissions_lose_what_their_mistake_breaks(name, lost, symptoms):
    assert_lost_scores(grade_lab(LESSON, name), lost, symptoms)


@pytest.mark.parametrize("case", stability.cases(quick=True), ids=lambda c: f"{c.method}: {c.case}")
def test_the_hard_cases_are_stable_or_stopped_at_the_named_limit(case):
    assert_judged_as_theory_predicts(LESSON, case, "dt·ω_max", "> 2")


def test_functions_that_do_nothing_score_0():
    # The stubs with only their todo() lines deleted: every check, the scene checks too, must fail.
    report = grade_lab("fem", "do_nothing")
    assert report["score"] == 0, [(t["name"], t["output"]) for t in report["tests"] if t["score"]]
