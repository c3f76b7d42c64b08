"""The fem lab: the grader gives the lesson's own functions full marks and the stubs zero with their
hints; each broken submission loses exactly the checks its mistake breaks, with feedback naming the
symptom; the hard cases are stable or stopped as theory says, and never slip past the guard."""
import os

import pytest

from helpers import REPO
from lessons.fem import stability
from sandbox.grade import grade
from sandbox.report import judge

LESSON = "fem"
SUBMISSIONS = os.path.join(REPO, "tests", "submissions", LESSON)
STUBS = os.path.join(REPO, "lessons", LESSON, "exercise.py")

LAME = "lame: μ = E/(2(1+ν)), λ = Eν/((1+ν)(1−2ν))"
NEO_HOOKEAN = "piola_stress, neo_hookean: P = μ(F − F⁻ᵀ) + λ ln(J) F⁻ᵀ, extended"
CORNER = "corner_force: H = −W P D_m⁻ᵀ"
FORCES = "scene: forces are −∂E/∂x, zero at rest"
CANTILEVER = "scene: the cantilever sags as Euler–Bernoulli says"
SWING = "scene: the swinging beam keeps its energy"
CRUSH = "scene: crush: triangles invert and recover"


def marks(report):
    return {t["name"]: (t["score"], t["max_score"], t["output"]) for t in report["tests"]}


def test_the_lessons_own_functions_get_full_marks():
    report = grade(LESSON, os.path.join(SUBMISSIONS, "reference.py"), stream=None)
    assert report["score"] == report["max_score"] == 12, marks(report)
    assert len(report["tests"]) == 9


def test_untouched_stubs_get_zero_with_their_hints():
    report = grade(LESSON, STUBS, stream=None)
    assert report["score"] == 0
    assert all(t["output"].startswith("not implemented yet") for t in report["tests"])
    assert "TRANSPOSE" in marks(report)[CORNER][2]
    assert "neo_hookean_volume" in marks(report)[NEO_HOOKEAN][2]


@pytest.mark.parametrize("name, lost, symptoms", [
    ("missing_transpose", {CORNER: 0, FORCES: 0, CANTILEVER: 0, SWING: 0, CRUSH: 0},
     {CORNER: "needs its transpose", FORCES: "not −∂E/∂x", SWING: "missing transpose"}),
    ("flipped_neo_hookean", {NEO_HOOKEAN: 0, FORCES: 1.5, CRUSH: 0},
     {NEO_HOOKEAN: "wrong sign", FORCES: "neo_hookean: deformed: f = +∂E/∂x", CRUSH: "sign of P"}),
    ("swapped_lame", {LAME: 0, CANTILEVER: 0},
     {LAME: "μ and λ come out swapped", CANTILEVER: "are μ and λ swapped?"}),
])
def test_broken_submissions_lose_what_their_mistake_breaks(name, lost, symptoms):
    report = grade(LESSON, os.path.join(SUBMISSIONS, f"{name}.py"), stream=None)
    got = marks(report)
    assert {n: s for n, (s, m, _) in got.items() if s < m} == lost, got
    for check, symptom in symptoms.items():
        assert symptom in got[check][2], got[check][2]


@pytest.mark.parametrize("case", stability.cases(quick=True), ids=lambda c: f"{c.method}: {c.case}")
def test_the_hard_cases_are_stable_or_stopped_at_the_named_limit(case):
    outcome = judge(LESSON, case)
    assert outcome.verdict == case.expect, outcome.detail
    if outcome.verdict == "stopped":
        assert "dt·ω_max" in outcome.detail and "> 2" in outcome.detail, outcome.detail
