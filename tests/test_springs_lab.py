"""The springs lab: the lesson's own functions get full marks, the stubs zero with their hints,
each broken submission loses exactly the checks its mistake breaks, with feedback naming the
symptom; and the lesson's hard cases are judged as theory predicts, none of them "not caught"."""
import pytest

from helpers import (assert_full_marks, assert_judged_as_theory_predicts, assert_lost, assert_not_implemented, feedback,
                     grade_lab)
from lessons.springs.stability import cases

ONE_SPRING = {"scene: one spring rings at √(2 k_s/m)", "scene: one spring's damping decays as exp(-k_d t/m)"}
CLOTH = "scene: the default cloth hangs"
IMPLICIT = {"scene: implicit Euler carries the stiff cloth", "scene: implicit Euler crushes the jelly"}


def test_the_lessons_own_functions_get_full_marks():
    report = grade_lab("springs", "reference")
    assert_full_marks(report, score=15, checks=14)  # 12 for the functions, 3 for the numeric answers
    assert feedback(report, "answer: the period of one free spring").endswith("right, within ±2% of the lesson's value")


def test_untouched_stubs_get_zero_with_their_hints():
    report = grade_lab("springs", "stubs")
    assert_not_implemented(report)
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
    # (Its damped energy is answered with the amplitude's factor.)
    ("damping_sign", {"spring_force", "scene: one spring's damping decays as exp(-k_d t/m)", CLOTH, "answer"},
     {"spring_force": "damping has the opposite sign", "scene: one spring's damping": "GROWS",
      CLOTH: "energy grew", "answer: the damped spring's energy": "is too large: not within ±2% of the lesson's "
      "value — that is the amplitude's factor: the energy goes as its square"}),
])
def test_broken_submissions_lose_what_their_mistake_breaks(name, expected_lost, symptoms):
    report = grade_lab("springs", name)
    assert_lost(report, expected_lost)
    for check, symptom in symptoms.items():
        assert symptom in feedback(report, check), feedback(report, check)
    if name == "flipped_force":
        assert "the springs push instead of pull" in feedback(report, CLOTH)


def test_hard_cases_are_judged_as_theory_predicts_and_none_escapes_the_guard():
    for case in cases(quick=True):
        assert_judged_as_theory_predicts("springs", case, "limit: dt·ω", "dt·ω < 2")


def test_functions_that_do_nothing_score_0():
    # The stubs with only their todo() lines deleted: every check, the scene checks too, must fail.
    report = grade_lab("springs", "do_nothing")
    assert report["score"] == 0, [(t["name"], t["output"]) for t in report["tests"] if t["score"]]


def test_zero_forces_and_a_step_that_moves_nothing_score_0():
    report = grade_lab("springs", "zero_forces")
    assert report["score"] == 0, [(t["name"], t["output"]) for t in report["tests"] if t["score"]]
    assert "does not sag" in feedback(report, CLOTH)
    assert "does not carry the disc" in feedback(report, "scene: implicit Euler crushes the jelly")
