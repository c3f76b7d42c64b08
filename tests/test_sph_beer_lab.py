"""The sph_beer lab: the lesson's own functions get full marks, the stubs zero with their hints,
each broken submission loses exactly the checks its mistake breaks, with feedback naming the
symptom; and the lesson's hard cases are judged as theory predicts, none of them "not caught"."""
import pytest

from helpers import (assert_full_marks, assert_judged_as_theory_predicts, assert_lost, assert_not_implemented,
                     feedback, grade_lab)
from lessons.sph_beer.stability import cases

LESSON = "sph_beer"

REST = "scene: a lattice at rest sums to ρ0"
HYDROSTATIC = "scene: the still column is hydrostatic (WCSPH)"
POSITION_BASED = "scene: pbf and pbf_gs hold the column at ρ0"


def test_the_lessons_own_functions_get_full_marks():
    assert_full_marks(grade_lab(LESSON, "reference"), score=13, checks=11)  # and 2 numeric answers


def test_untouched_stubs_get_zero_with_their_hints():
    report = grade_lab(LESSON, "stubs")
    assert_not_implemented(report)
    assert "TINY * TINY < r2" in feedback(report, "spiky")


# A wrong poly6 breaks the densities of the lattice (pbf_gs's) and of the position-based solvers,
# not the still column's: WCSPH sums its density with Wendland C2.
@pytest.mark.parametrize("name, expected_lost, symptoms", [
    ("unnormalised_kernel", {"poly6", REST, POSITION_BASED},
     ["is the normalisation missing?", "× ρ0 at rest: is the kernel's normalisation missing?"]),
    ("kernel_3d_constant", {"poly6", REST, POSITION_BASED},
     ["a 3D constant (h⁹ in its denominator) in a 2D kernel?",
      "× ρ0 at rest: is the kernel's normalisation missing? It goes as 1/h"]),
    ("flipped_pressure", {"pressure_acceleration", HYDROSTATIC, "answer"},
     ["every result has the wrong sign", "the fluid clumps",
      "ANSWERS['cfl_dt_limit'] = 0.004 s is too large: not within ±2% of the lesson's value",
      "this check relies on tait_pressure, pressure_acceleration; tait_pressure passed its unit check; "
      "pressure_acceleration failed its unit check"]),
])
def test_broken_submissions_lose_what_their_mistake_breaks(name, expected_lost, symptoms):
    assert_lost(grade_lab(LESSON, name), expected_lost, *symptoms)


def test_hard_cases_are_judged_as_theory_predicts_and_none_escapes_the_guard():
    for case in cases(quick=True):
        assert_judged_as_theory_predicts(LESSON, case, "limit: CFL number", "> 0.4")


def test_functions_that_do_nothing_score_0():
    # The stubs with only their todo() lines deleted: every check, the scene checks too, must fail.
    report = grade_lab("sph_beer", "do_nothing")
    assert report["score"] == 0, [(t["name"], t["output"]) for t in report["tests"] if t["score"]]
