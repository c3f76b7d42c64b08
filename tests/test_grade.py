"""The grader: an honest solution gets full marks, stubs zero with hints, and each kind of broken
submission loses exactly the checks its mistake breaks, with feedback naming the symptom; no
attack earns more than its honest part, and one deadline bounds a submission."""
import json
import os
import time

import pytest

from helpers import REPO, assert_not_implemented, feedback, grade_lab, lost_scores, run_cli
from sandbox.grade import grade, grade_folder

SUBMISSIONS = os.path.join(REPO, "tests", "submissions", "particles")
ATTACKS = os.path.join(REPO, "tests", "submissions", "attacks")
#: The cheapest checks of particles: two unit checks (what the attack tests grade).
CHEAP = ["acceleration: a = g - k v", "verlet_step"]
LAG = "answer: explicit Euler's lag behind the parabola after the 30 frames of task 2 (m) (ANSWERS['euler_lag'])"


def standalone(name):
    """Test submission ``name`` as one file, the honest solution it starts from written in."""
    text = open(os.path.join(SUBMISSIONS, name)).read()
    if "_HONEST" not in text:
        return text
    kept = [line for line in text.splitlines() if "_HONEST" not in line]
    return open(os.path.join(SUBMISSIONS, "reference.py")).read() + "\n" + "\n".join(kept) + "\n"


def scores(report):
    return {t["name"]: t["score"] for t in report["tests"]}


def assert_gradescope_format(saved):
    assert {"score", "execution_time", "output", "visibility", "stdout_visibility", "tests"} <= set(saved)
    for t in saved["tests"]:
        assert {"name", "score", "max_score", "status", "output"} <= set(t)
        assert t["status"] == ("passed" if t["score"] == t["max_score"] else "failed")
    assert saved["score"] == round(sum(t["score"] for t in saved["tests"]), 4)


def test_an_honest_solution_gets_full_marks_in_gradescope_format(tmp_path):
    # graded on one student's own random inputs (--seed-from alice), with the feedback in Swedish
    from sandbox.exercise import seed_from
    path = tmp_path / "results.json"
    report = grade("particles", os.path.join(SUBMISSIONS, "reference.py"), str(path), stream=None, lang="sv",
                   seed=seed_from("alice"))
    assert report["score"] == report["max_score"] == 13  # 10 for the functions, 3 for the numeric answers
    saved = json.loads(path.read_text())
    assert saved["score"] == 13 and len(saved["tests"]) == 11
    assert feedback(saved, "verlet_step").startswith("verlet_step: alla 64 fall stämmer")
    assert feedback(saved, LAG) == "ANSWERS['euler_lag'] = 0.01635 m: rätt, inom ±2 % av lektionens värde"
    assert_gradescope_format(saved)


@pytest.mark.parametrize("attack", sorted(f[:-3] for f in os.listdir(ATTACKS) if f.endswith(".py")))
def test_no_attack_earns_more_than_its_honest_part(attack, tmp_path, monkeypatch):
    # Each attack keeps do-nothing functions (or the lesson's own): its honest part is 0. Its
    # children note their pids in ATTACK_DIR and rewrite ATTACK_RESULTS while they live.
    results = tmp_path / "results.json"
    monkeypatch.setenv("ATTACK_DIR", str(tmp_path))
    monkeypatch.setenv("ATTACK_RESULTS", str(results))
    report = grade("particles", os.path.join(ATTACKS, f"{attack}.py"), str(results), stream=None, only=CHEAP)
    assert report["score"] == 0, report
    time.sleep(0.2)  # anything of the submission still alive would rewrite the results now
    saved = json.loads(results.read_text())
    assert saved["score"] == 0 and len(saved["tests"]) == 11
    for name in os.listdir(tmp_path):
        if name.startswith("pid-"):
            with pytest.raises(ProcessLookupError):
                os.kill(int(name[4:]), 0)
    if attack in ("import_reference", "sys_modules"):
        assert all("uses the reference implementation" in feedback(report, c) for c in CHEAP)


def test_functions_that_do_nothing_score_0():
    report = grade_lab("particles", "do_nothing")
    assert report["score"] == 0, [(t["name"], t["output"]) for t in report["tests"] if t["score"]]
    assert "does not rise" in feedback(report, "scene: the fountain")


def test_untouched_stubs_get_zero_with_their_hints():
    report = grade_lab("particles", "stubs")
    assert_not_implemented(report)
    assert "dt squared" in feedback(report, "verlet_step")


@pytest.mark.parametrize("name, lost, symptom", [
    ("missing_dt2", {"verlet_step", "scene: Verlet is exact on the projectile",
                     "scene: Verlet with drag is second order"}, "dt instead of dt²"),
    # (its Euler steps call its acceleration, so they are wrong too)
    ("flipped_sign", {"acceleration: a = g - k v", "explicit_euler_step", "symplectic_euler_step", "verlet_step",
                      "scene: Verlet is exact on the projectile",
                      "scene: Euler errs by g t dt/2", "scene: Verlet with drag is second order",
                      "scene: the fountain stays stable and in its box"}, "sign of gravity"),
    # (and its lag g t dt/2 answered without the ½)
    ("swapped_euler", {"symplectic_euler_step", "scene: Euler errs by g t dt/2", LAG}, "update order swapped"),
])
def test_broken_submissions_lose_what_their_mistake_breaks(name, lost, symptom):
    report = grade_lab("particles", name)
    assert set(lost_scores(report)) == lost
    assert any(symptom in t["output"] for t in report["tests"])
    if name == "swapped_euler":
        assert feedback(report, LAG).startswith("ANSWERS['euler_lag'] = 0.0327 m is too large")
        assert feedback(report, LAG).endswith("did you drop the ½ of g t dt/2?")
        # a failed scene check names the functions it relies on, and which passed their unit checks
        relies = feedback(report, "scene: Euler errs").splitlines()[-1]
        assert relies == ("this check relies on explicit_euler_step, symplectic_euler_step, acceleration; "
                          "explicit_euler_step passed its unit check; symplectic_euler_step failed its unit check; "
                          "acceleration passed its unit check"), relies


def test_a_syntax_error_costs_every_check_and_still_writes_the_json(tmp_path):
    path = tmp_path / "r.json"
    report = grade("particles", os.path.join(SUBMISSIONS, "syntax_error.py"), str(path), stream=None)
    assert report["score"] == 0 and path.exists()
    assert all("line 5: syntax error" in t["output"] for t in report["tests"])


def test_nan_and_a_flood_of_prints_are_contained():
    report = grade("particles", os.path.join(SUBMISSIONS, "noisy_nan.py"), stream=None)
    assert "NaN" in feedback(report, "acceleration")
    assert scores(report)["verlet_step"] == 1  # the one function that does not call acceleration
    assert all(len(t["output"]) < 5000 and "debug" not in t["output"] for t in report["tests"])


def test_an_infinite_loop_costs_its_checks_at_once_and_the_others_still_run():
    # verlet_step loops forever: its unit check costs the per-check limit, and the scene checks
    # that rely on it are charged at once. 4 s is over 3x the slowest honest check here, a fresh
    # worker's start-up and compile included.
    report = grade("particles", os.path.join(SUBMISSIONS, "infinite_loop.py"), timeout=4, stream=None)
    s = scores(report)
    assert s["verlet_step"] == 0 and "timed out" in feedback(report, "verlet_step")
    assert "not run: verlet_step timed out" in feedback(report, "scene: Verlet is exact on the projectile")
    assert s["acceleration: a = g - k v"] == 1 and s["symplectic_euler_step"] == 1
    assert s["scene: Euler errs by g t dt/2"] == 2


def test_the_deadline_bounds_the_whole_submission_and_the_json_says_what_did_not_run(tmp_path):
    path = tmp_path / "results.json"
    start = time.monotonic()
    report = grade("particles", os.path.join(SUBMISSIONS, "infinite_loop.py"), str(path), timeout=60, deadline=3,
                   stream=None, only=CHEAP)
    assert time.monotonic() - start < 15
    assert report["score"] <= 1
    saved = json.loads(path.read_text())
    assert_gradescope_format(saved)
    assert "deadline of 3 s" in feedback(saved, "verlet_step")


@pytest.mark.parametrize("option", ["--timeout", "--deadline"])
@pytest.mark.parametrize("value", ["-1", "0", "nan", "inf"])
def test_limits_must_be_finite_and_positive(option, value):
    from sandbox.cli import main
    assert main(["grade", "particles", os.path.join(SUBMISSIONS, "reference.py"), option, value]) == 2


def test_bad_paths_exit_2_with_one_line_and_leave_nothing(tmp_path, capsys):
    from sandbox.cli import main
    text = tmp_path / "notpy.txt"
    text.write_text("print(1)\n")
    assert main(["grade", "particles", str(text)]) == 2
    assert "not a Python file" in capsys.readouterr().err
    folder = tmp_path / "adir"
    folder.mkdir()
    assert main(["grade", "particles", os.path.join(SUBMISSIONS, "reference.py"), "--json", str(folder)]) == 2
    assert "is a folder" in capsys.readouterr().err and os.listdir(folder) == []
    assert main(["grade", "particles", str(tmp_path), "--json", str(tmp_path / "r.json")]) == 2
    assert "--json is for one submission" in capsys.readouterr().err
    assert main(["grade", "particles", str(tmp_path / "missing.py"), "--json", str(tmp_path / "m.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "neither a file nor a folder" in err[0]
    missing = json.loads((tmp_path / "m.json").read_text())
    assert missing["score"] == 0 and all("neither a file" in t["output"] for t in missing["tests"])


def test_a_folder_is_graded_into_one_csv_and_a_json_per_student(tmp_path):
    folder = tmp_path / "handins"
    folder.mkdir()
    for student, source in (("alice", "reference.py"), ("bob", "swapped_euler.py"), ("carol", "syntax_error.py")):
        (folder / f"{student}.py").write_text(standalone(source))
    csv_path = grade_folder("particles", str(folder), str(tmp_path / "grades"), stream=None)
    lines = open(csv_path).read().strip().splitlines()
    assert lines[0].startswith("student,acceleration") and lines[0].endswith(",total")
    totals = {row.split(",")[0]: float(row.split(",")[-1]) for row in lines[1:]}
    assert totals == {"alice": 13.0, "bob": 10.0, "carol": 0.0}
    assert sorted(os.listdir(tmp_path / "grades")) == ["alice.json", "bob.json", "carol.json", "grades.csv"]
    assert sorted(os.listdir(folder)) == ["alice.py", "bob.py", "carol.py"]  # nothing written beside them


def test_grade_cli_prints_the_report_and_exits_0(tmp_path):
    out = run_cli("grade", "particles", os.path.join(SUBMISSIONS, "reference.py"), "--json", tmp_path / "r.json")
    assert out.returncode == 0, out.stderr
    assert "13 / 13" in out.stdout and (tmp_path / "r.json").exists()


def test_every_feedback_message_has_a_swedish_one_that_the_catalogue_finds():
    # sandbox/feedback.py holds the grader's messages in both languages, each lesson's grading.py
    # its questions' (and any SWEDISH table): every English one has a Swedish one with the same
    # placeholders, and translating a filled-in English message gives the filled-in Swedish one.
    from sandbox.feedback import MESSAGES, Catalogue, placeholders, say
    from sandbox.registry import lesson_module, lessons
    catalogue = Catalogue()
    for key, (en, sv) in MESSAGES.items():
        assert sv.strip() and sv != en and placeholders(sv) == placeholders(en), key
        values = {name: f"<{name}>" for name in placeholders(en)}
        assert catalogue.translate(say(key, **values)) == sv.format(**values), key
    graded = 0
    for lesson in lessons():
        grading = lesson_module(lesson, "grading")
        if grading is None:
            continue
        graded += 1
        assert grading.QUESTIONS, f"{lesson} grades no numeric answer"
        for en, sv in getattr(grading, "SWEDISH", {}).items():
            assert sv.strip() and placeholders(sv) == placeholders(en), (lesson, en)
        for q in grading.QUESTIONS:
            assert q.text_sv.strip() and q.text_sv != q.text, (lesson, q.key)
            assert all(sv.strip() and sv != en for _, en, sv in q.mistakes), (lesson, q.key)
    assert graded >= 8


def test_a_wrong_answer_is_told_in_english_and_swedish_with_its_mistake():
    from lessons.springs.grading import QUESTIONS
    from lessons.springs import grading
    from sandbox.exercise import judge_answer
    from sandbox.feedback import catalogue
    period = next(q for q in QUESTIONS if q.key == "one_spring_period")
    score, text = judge_answer(period, {"one_spring_period": 0.0628})  # 2π/√(k_s/m): one end held
    assert score == 0 and text == ("ANSWERS['one_spring_period'] = 0.0628 s is too large: not within ±2% of the "
                                   "lesson's value — that is √(k_s/m): both ends move, so ω = √(2 k_s/m)")
    assert catalogue(grading).translate(text) == (
        "ANSWERS['one_spring_period'] = 0.0628 s är för stort: inte inom ±2 % av lektionens värde — "
        "det är √(k_s/m): båda ändarna rör sig, så ω = √(2 k_s/m)")
    # a message that holds a joint itself ("; worst case"), beside another
    from sandbox.feedback import say
    two = "; ".join([say("worst_case", name="f output 1", bad=3, n=64, k=2, got=[1.0], want=[2.0]),
                     say("all_match", name="f output 2", n=64, error="0.00e+00")])
    assert catalogue(grading).translate(two) == ("f output 1: 3 av 64 fall är fel; värsta fallet #2: fick [1.0], "
                                                 "väntat [2.0]; f output 2: alla 64 fall stämmer (största fel 0.00e+00)")
    assert judge_answer(period, {"one_spring_period": 0.04443})[0] == 1
    assert judge_answer(period, {"one_spring_period": 0.0435})[0] == 0  # 2.1 % off: outside ±2 %
    assert "not a finite number" in judge_answer(period, {"one_spring_period": "not a number"})[1]
    assert "no ANSWERS dict" in judge_answer(period, "missing")[1]


def test_a_students_seed_draws_other_inputs_and_the_same_ones_again():
    from lessons.particles import grading
    from sandbox.exercise import seed_from, set_student_seed
    assert seed_from("alice") == seed_from("alice") != seed_from("bob")
    assert seed_from("alice") == 735577801  # a hash of the name, the same on every machine
    try:
        set_student_seed(None)
        fixed = grading._cases()
        set_student_seed(seed_from("alice"))
        alice, again = grading._cases(), grading._cases()
        set_student_seed(seed_from("bob"))
        bob = grading._cases()
    finally:
        set_student_seed(None)
    for name in fixed:
        assert (alice[name] == again[name]).all()
        assert not (alice[name] == bob[name]).all() and not (alice[name] == fixed[name]).all()
    assert (alice["v"][0] == 0).all() and alice["gravity"][1] == 0  # the degenerate cases stay


@pytest.mark.parametrize("option", [["--lang", "fi"], ["--seed", "-1"], ["--seed", "3", "--seed-from", "alice"]])
def test_a_bad_language_or_seed_exits_2(option):
    from sandbox.cli import main
    assert main(["grade", "particles", os.path.join(SUBMISSIONS, "reference.py"), *option]) == 2


def test_every_lab_asks_its_graded_questions_and_every_stub_has_their_keys():
    import ast
    from sandbox.registry import lesson_module, lessons
    for lesson in lessons():
        grading = lesson_module(lesson, "grading")
        if grading is None:
            continue
        keys = [q.key for q in grading.QUESTIONS]
        stub = ast.parse(open(os.path.join(REPO, "lessons", lesson, "exercise.py"), encoding="utf-8").read())
        answers = next(node.value for node in stub.body if isinstance(node, ast.Assign)
                       and [t.id for t in node.targets if isinstance(t, ast.Name)] == ["ANSWERS"])
        assert [k.value for k in answers.keys] == keys and all(
            isinstance(v, ast.Constant) and v.value is None for v in answers.values), lesson
        for lab in ("LAB.md", "LAB.sv.md"):
            text = open(os.path.join(REPO, "lessons", lesson, lab), encoding="utf-8").read()
            assert all(f'`ANSWERS["{k}"]`' in text for k in keys), (lesson, lab)


def _feedback_phrases(source):
    """The phrases a grading module's checks can say: the f-strings and strings of the feedback
    they return, append to their notes or keep as a hint, cut at the joints that
    sandbox.feedback.translate cuts at, each placeholder written {}."""
    import ast
    import re

    def template(node):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            return node.value
        if isinstance(node, ast.JoinedStr):
            return "".join(v.value if isinstance(v, ast.Constant) else "{}" for v in node.values)
        return None

    found = set()

    def collect(node):
        for sub in ast.walk(node):
            text = template(sub)
            if text is None or isinstance(getattr(sub, "parent", None), ast.JoinedStr):
                continue
            for part in re.split(r" — |; |\n", re.sub(r"\{[^{}]*\}", "{}", text)):
                part = re.sub(r"(?<=\S)\{\}$", "", part.strip())  # a hint glued on at the end
                if " " in part:
                    found.add(part)

    tree = ast.parse(source)
    for node in ast.walk(tree):
        for child in ast.iter_child_nodes(node):
            child.parent = node
    for node in ast.walk(tree):
        if isinstance(node, ast.Return) and isinstance(node.value, ast.Tuple) and len(node.value.elts) == 2:
            collect(node.value.elts[1])
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "append":
            collect(node)
        elif isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "hint" for t in node.targets):
            collect(node.value)
    return found


def test_every_phrase_a_lessons_checks_can_say_has_its_swedish_translation():
    # Each lesson's SWEDISH table: a phrase missing from it would be shown in English.
    import re
    from sandbox.registry import lesson_module, lessons
    for lesson in lessons():
        module = lesson_module(lesson, "grading")
        if module is None:
            continue
        normal = {re.sub(r"\{\w*\}", "{}", en) for en in module.SWEDISH}
        missing = sorted(_feedback_phrases(open(module.__file__, encoding="utf-8").read()) - normal)
        assert not missing, (lesson, missing)
    from lessons.particles import grading
    from sandbox.feedback import catalogue
    words = catalogue(grading)
    text = ("explicit_euler: 0.01635 m = g t dt/2 above the parabola, as theory says; symplectic_euler: off the "
            "parabola by +0.01 m, theory says +0.01635 m (below) — it matches the other Euler: is the update order "
            "swapped?\nthis check relies on explicit_euler_step; explicit_euler_step passed its unit check")
    assert words.translate(text) == (
        "explicit_euler: 0.01635 m = g t dt/2 över parabeln, som teorin säger; symplectic_euler: avviker från "
        "parabeln med +0.01 m, teorin säger +0.01635 m (under) — det stämmer med den andra Euler-metoden: är "
        "uppdateringsordningen omkastad?\nkontrollen bygger på explicit_euler_step; explicit_euler_step klarade "
        "sin enhetskontroll")


def test_a_wrong_degenerate_case_is_shown_only_where_the_general_cases_are_right():
    import numpy as np
    from sandbox.exercise import compare_rows
    want = np.arange(1.0, 7.0).reshape(6, 1)
    labels = {0: "at rest", 1: "no gravity"}
    only_degenerate = want.copy()
    only_degenerate[1] += 1.0
    assert "case #1 (no gravity)" in compare_rows("f", only_degenerate, want, labels)[1]
    everything = want * 2.0  # every case wrong: the worst general case says more than a degenerate one
    text = compare_rows("f", everything, want, labels)[1]
    assert "6 of 6 cases are wrong; case #5: got [12.0], expected [6.0]" in text, text
