"""The ragdoll lab: the lesson's own functions get full marks, the stubs zero with their hints,
each broken submission loses exactly the checks its mistake breaks, with feedback naming the
symptom; and the lesson's hard cases are judged as theory predicts, none of them "not caught"."""
import os
from concurrent.futures import ThreadPoolExecutor

import pytest

from helpers import REPO
from lessons.ragdoll.stability import cases
from sandbox.grade import grade
from sandbox.report import judge

SUBMISSIONS = os.path.join(REPO, "tests", "submissions", "ragdoll")
STUBS = os.path.join(REPO, "lessons", "ragdoll", "exercise.py")
BROKEN = {  # submission: (the checks it loses, a symptom its feedback names)
    "missing_dt2": ({"verlet_step", "scene: free fall follows the parabola",
                     "scene: friction stops a slide after v²/(2 μ g)",
                     "scene: the default drop keeps its joints and stays out of the surfaces"},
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
    """Every submission graded once, side by side (each grade runs in its own worker process)."""
    paths = {name: os.path.join(SUBMISSIONS, f"{name}.py") for name in ["reference", *BROKEN]}
    paths["stubs"] = STUBS
    with ThreadPoolExecutor(len(paths)) as pool:
        futures = {name: pool.submit(grade, "ragdoll", path, stream=None) for name, path in paths.items()}
        return {name: f.result() for name, f in futures.items()}


def lost(report):
    return {t["name"] if t["name"].startswith("scene") else t["name"].split(":")[0]
            for t in report["tests"] if t["score"] < t["max_score"]}


def test_the_lessons_own_functions_get_full_marks(reports):
    report = reports["reference"]
    assert report["score"] == report["max_score"] == 12, [t["output"] for t in report["tests"]]
    assert len(report["tests"]) == 11


def test_untouched_stubs_get_zero_with_their_hints(reports):
    report = reports["stubs"]
    assert report["score"] == 0
    assert all(t["output"].startswith("not implemented yet") for t in report["tests"]), report["tests"]
    sweep = next(t["output"] for t in report["tests"] if t["name"].startswith("sticks_in_parallel"))
    assert "sequential (Gauss–Seidel)" in sweep


@pytest.mark.parametrize("name", sorted(BROKEN))
def test_broken_submissions_lose_what_their_mistake_breaks(reports, name):
    expected_lost, symptom = BROKEN[name]
    report = reports[name]
    assert lost(report) == expected_lost, [(t["name"], t["output"]) for t in report["tests"]]
    failed = [t["output"] for t in report["tests"] if t["score"] < t["max_score"]]
    assert any(symptom in text for text in failed), failed
    unit = next(t["output"] for t in report["tests"] if t["name"].split(":")[0] in expected_lost)
    assert "it matches" in unit or "opposite sign" in unit, unit  # the unit check names the pattern too


def test_hard_cases_are_judged_as_theory_predicts_and_none_escapes_the_guard():
    for case in cases(quick=True):
        outcome = judge("ragdoll", case)
        assert outcome.verdict != "not caught", (case.case, outcome.detail)
        assert outcome.verdict == case.expect, (case.case, outcome.detail)
        if outcome.verdict == "stopped":
            assert "limit: largest move per substep" in outcome.detail, outcome.detail
