"""The sph_beer lab: the lesson's own functions get full marks, the stubs zero with their hints,
each broken submission loses exactly the checks its mistake breaks, with feedback naming the
symptom; and the lesson's hard cases are judged as theory predicts, none of them "not caught"."""
import os

import pytest

from helpers import REPO
from lessons.sph_beer.stability import cases
from sandbox.grade import grade
from sandbox.report import judge

SUBMISSIONS = os.path.join(REPO, "tests", "submissions", "sph_beer")
STUBS = os.path.join(REPO, "lessons", "sph_beer", "exercise.py")
REST = "scene: a lattice at rest sums to ρ0"
HYDROSTATIC = "scene: the still column is hydrostatic (WCSPH)"
POSITION_BASED = "scene: pbf and pbf_gs hold the column at ρ0"


def lost(report):
    return {t["name"].split(":")[0] if not t["name"].startswith("scene") else t["name"]
            for t in report["tests"] if t["score"] < t["max_score"]}


def test_the_lessons_own_functions_get_full_marks():
    report = grade("sph_beer", os.path.join(SUBMISSIONS, "reference.py"), stream=None)
    assert report["score"] == report["max_score"] == 11, [t["output"] for t in report["tests"]]
    assert len(report["tests"]) == 9


def test_untouched_stubs_get_zero_with_their_hints():
    report = grade("sph_beer", STUBS, stream=None)
    assert report["score"] == 0
    assert all(t["output"].startswith("not implemented yet") for t in report["tests"])
    assert "TINY * TINY < r2" in next(t["output"] for t in report["tests"] if t["name"].startswith("spiky"))


@pytest.mark.parametrize("name, expected_lost, symptoms", [
    ("unnormalised_kernel", {"poly6", REST, HYDROSTATIC, POSITION_BASED},
     ["is the normalisation missing?", "× ρ0 at rest: is the kernel's normalisation missing?"]),
    ("kernel_3d_constant", {"poly6", REST, HYDROSTATIC, POSITION_BASED},
     ["a 3D constant (h⁹ in its denominator) in a 2D kernel?",
      "× ρ0 at rest: is the kernel's normalisation missing? It goes as 1/h"]),
    ("flipped_pressure", {"pressure_acceleration", HYDROSTATIC},
     ["every result has the wrong sign", "the fluid clumps"]),
])
def test_broken_submissions_lose_what_their_mistake_breaks(name, expected_lost, symptoms):
    report = grade("sph_beer", os.path.join(SUBMISSIONS, f"{name}.py"), stream=None)
    assert lost(report) == expected_lost, [(t["name"], t["output"]) for t in report["tests"]]
    failed = [t["output"] for t in report["tests"] if t["score"] < t["max_score"]]
    for symptom in symptoms:
        assert any(symptom in text for text in failed), (symptom, failed)


def test_hard_cases_are_judged_as_theory_predicts_and_none_escapes_the_guard():
    for case in cases(quick=True):
        outcome = judge("sph_beer", case)
        assert outcome.verdict != "not caught", (case.case, outcome.detail)
        assert outcome.verdict == case.expect, (case.case, outcome.detail)
        if outcome.verdict == "stopped":
            assert "limit: CFL number" in outcome.detail and "> 0.4" in outcome.detail, outcome.detail
