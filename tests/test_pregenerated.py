"""Lesson pregenerated: the blend is exact and affine, masks keep dents local, weights are clamped,
hits dent the side they hit, different impacts give the same dent, and nothing physical exists."""
import csv
import math
import os

import numpy as np
import pytest

import sandbox
from helpers import REPO, run_cli, state_digest
from lessons.pregenerated import stability
from sandbox.grade import grade
from sandbox.report import judge
from sandbox.study import run_study

LESSON = "pregenerated"
NO_PHYSICS = {"rest", "kind", "phase", "mask", "offsets", "base", "damage", "weight", "hits", "contact",
              "x_local", "terms"}


def still(**overrides):
    """A scene whose body never moves, so only the weights set here shape it."""
    return sandbox.load(LESSON, speed=0.0, **overrides)


def arrays(scene):
    rest = scene.rest.to_numpy()
    return rest, scene.offsets.to_numpy(), scene.mask.to_numpy(), scene.x_local.to_numpy()


def test_zero_weights_give_the_rest_shape_exactly():
    scene = still()
    scene.run(5)
    rest, offsets, _, x = arrays(scene)
    assert np.abs(offsets).max() > 0.1  # the library is not empty: the zero weights do the work
    assert np.array_equal(x[0], rest)
    assert scene.metrics()["targets.active"] == 0 and scene.metrics()["shape.max_offset"] == 0


@pytest.mark.parametrize("name", ["dent_front", "dent_rear", "dent_left", "dent_right", "squash", "bend"])
def test_one_weight_of_one_gives_its_target_exactly(name):
    scene = still(**{f"w_{name}": 1.0})
    rest, offsets, _, x = arrays(scene)
    k = scene.names.index(name)
    assert np.array_equal(x[0], rest + offsets[k])
    assert np.abs(offsets[k]).max() > 0.05


def test_the_blend_is_affine_a_constant_field_stays_constant():
    # Replace the library by constant offsets c_k: the blend must move every vertex by Σ w_k c_k.
    rng = np.random.default_rng(3)
    weights = dict(zip([f"w_{n}" for n in ("dent_front", "dent_rear", "squash", "bend")], rng.uniform(0, 1, 4)))
    scene = still(**weights)
    rest, offsets, _, _ = arrays(scene)
    c = rng.normal(0, 1, (len(scene.names), 2))
    scene.offsets.from_numpy(np.repeat(c[:, None, :], len(rest), axis=1))
    scene.blend(scene.time, np.zeros((1, 4), dtype=np.int32))
    moved = scene.x_local.to_numpy()[0] - rest
    w = scene.weight.to_numpy()[0]
    assert np.allclose(moved, w @ c, rtol=0, atol=1e-12)
    # and with the authored targets the blend superposes: offset(w_a + w_b) = offset(w_a) + offset(w_b)
    shape = {}
    for key, ws in (("a", dict(w_squash=0.3)), ("b", dict(w_bend=0.5)), ("ab", dict(w_squash=0.3, w_bend=0.5))):
        shape[key] = still(**ws).x_local.to_numpy()[0] - rest
    assert np.allclose(shape["ab"], shape["a"] + shape["b"], rtol=0, atol=1e-12)


def test_a_mask_keeps_the_vertices_outside_it_fixed():
    scene = still(w_dent_front=1.0, dent_radius=0.9, dent_depth=0.35)
    rest, offsets, mask, x = arrays(scene)
    k = scene.names.index("dent_front")
    r = np.linalg.norm(rest - [scene.half[0], 0.0], axis=1)
    outside = r >= 0.9
    assert 0 < np.count_nonzero(~outside) < len(rest) // 3  # a local dent, not the whole front
    assert np.array_equal(x[0][outside], rest[outside]) and np.all(mask[k][outside] == 0)
    # inside, each vertex is pushed in along -x by depth (1 - (r/R)²)², the full depth at the centre
    expected = 0.35 * (1 - (r[~outside] / 0.9) ** 2) ** 2
    assert np.allclose(rest[~outside, 0] - x[0][~outside, 0], expected, rtol=0, atol=1e-12)
    assert np.array_equal(x[0][~outside, 1], rest[~outside, 1])
    assert rest[0, 0] - x[0][0, 0] == pytest.approx(0.35, abs=1e-15)


@pytest.mark.parametrize("wall, dent", [(0, "dent_front"), (1, "dent_left"), (2, "dent_rear"), (3, "dent_right")])
def test_a_hit_dents_the_side_nearest_its_contact_point(wall, dent):
    scene = still(damage_per_hit=0.25)
    scene.slam(wall)
    w = dict(zip(scene.names, scene.weight.to_numpy()[0]))
    assert w[dent] == 0.25 and sum(w.values()) == 0.25
    assert scene.metrics()["impacts"] == 1


def test_the_crash_key_dents_the_front():
    scene = still()
    assert scene.key("c") and not scene.key("x")
    assert dict(zip(scene.names, scene.weight.to_numpy()[0]))["dent_front"] == scene.p.damage_per_hit


def test_damage_accumulates_and_is_clamped_at_the_authored_target():
    scene = still(damage_per_hit=0.3, w_dent_front=0.1)
    k = scene.names.index("dent_front")
    seen, damage = [], []
    for _ in range(6):
        scene.slam(0)
        seen.append(scene.weight.to_numpy()[0, k])
        damage.append(scene.state()["damage"][0, k])
    assert np.allclose(seen[:3], [0.4, 0.7, 1.0], rtol=0, atol=1e-12)
    assert seen[3:] == [1.0] * 3 and scene.metrics()["weight.max"] == 1.0
    assert np.allclose(damage[:3], [0.3, 0.6, 0.9], rtol=0, atol=1e-12) and damage[3:] == [1.0] * 3
    rest, offsets, _, x = arrays(scene)
    assert np.array_equal(x[0], rest + offsets[k])  # the most damage there is: the target itself


def test_a_hit_on_a_dent_the_library_lacks_changes_nothing():
    scene = still(targets="dent_front,squash")
    scene.slam(2)  # the rear: no rear dent was authored
    assert scene.weight.to_numpy().max() == 0 and np.array_equal(scene.x_local.to_numpy()[0], scene.rest.to_numpy())


def test_same_dent_two_different_impacts_give_identical_shapes():
    scene = sandbox.load(LESSON, "same_dent")
    p = scene.p
    assert (p.speed, p.angle, p.heading) != (p.speed_b, p.angle_b, p.heading_b) and p.speed >= 4 * p.speed_b
    hit_frame = [None, None]
    for frame in range(1, 91):
        scene.step()
        for b in range(2):
            if hit_frame[b] is None and scene.damage.to_numpy()[b].max() > 0:
                hit_frame[b] = frame
    assert hit_frame[0] < hit_frame[1]                          # the fast car hits first ...
    contact = scene.contact.to_numpy()
    assert np.linalg.norm(contact[0, 0] - contact[1, 0]) > 0.5  # ... and with another point
    x = scene.x_local.to_numpy()
    assert np.array_equal(x[0], x[1])                           # yet the dents are identical
    assert scene.metrics()["shape.max_offset"] == pytest.approx(p.damage_per_hit * p.dent_depth)
    assert dict(zip(scene.names, scene.weight.to_numpy()[0]))["dent_front"] == p.damage_per_hit


def test_the_cost_per_frame_is_constant_in_the_number_of_impacts():
    scene = sandbox.load(LESSON)
    rec = scene.run(150)
    n, k = scene.p.vertices, len(scene.names)
    assert rec["impacts"][-1] >= 6 and rec["impacts"][0] == 0
    assert np.all(rec["cost.terms"] == n * k)


def test_the_scripted_path_hits_a_wall_whenever_it_turns_and_stays_inside():
    scene = sandbox.load(LESSON, speed=9.0, angle=0.7, heading=0.4)
    path = scene.path[0]
    t = np.arange(0, 6.0, 1e-4)
    centres = np.array([path.centre(ti) for ti in t])
    turns = np.diff(np.sign(np.diff(centres, axis=0)), axis=0) != 0  # velocity reverses on an axis
    high = centres[1:-1] > centres.mean(axis=0)
    brute = [np.count_nonzero(turns[:, 0] & high[:, 0]), np.count_nonzero(turns[:, 1] & high[:, 1]),
             np.count_nonzero(turns[:, 0] & ~high[:, 0]), np.count_nonzero(turns[:, 1] & ~high[:, 1])]
    assert list(path.hits(t[-1])) == brute and sum(brute) >= 8
    w = scene.p.arena_width / 2
    for _ in range(60):
        scene.step()
        outline = scene.world(scene.rest.to_numpy()[None])[0]
        assert np.all(np.abs(outline[:, 0]) <= w + 1e-9)
        assert np.all((outline[:, 1] >= -1e-9) & (outline[:, 1] <= scene.p.arena_height + 1e-9))


def test_the_wobble_is_a_keyframed_loop():
    scene = sandbox.load(LESSON, "jelly", wobble_period=1.2, wobble_frames=4)
    rest, offsets, _, _ = arrays(scene)
    first = scene.names.index("wobble_0")

    def shape_at(t):
        scene.blend(t, np.zeros((1, 4), dtype=np.int32))
        return scene.x_local.to_numpy()[0]

    for f in range(4):  # at the keyframes, the keyframe itself
        assert np.allclose(shape_at(0.3 * f), rest + offsets[first + f], rtol=0, atol=1e-12)
    # halfway between two keyframes, their average; one period later, the same shape
    assert np.allclose(shape_at(0.45), rest + 0.5 * (offsets[first + 1] + offsets[first + 2]), rtol=0, atol=1e-12)
    assert np.allclose(shape_at(0.37 + 1.2 * 5), shape_at(0.37), rtol=0, atol=1e-12)
    assert not np.allclose(shape_at(0.37), shape_at(0.7))


def test_the_loops_error_falls_as_the_keyframes_squared(tmp_path):
    run_study(LESSON, str(tmp_path), quick=True, progress=lambda *a: None)
    with open(tmp_path / f"{LESSON}-study.csv") as f:
        table = list(csv.DictReader(f))
    assert {r["status"] for r in table} == {"ok"}
    frames = np.array([float(r["value"]) for r in table])
    errors = np.array([float(r["error"]) for r in table])
    fine = frames >= 8  # past the first, coarse keyframe counts: linear interpolation, error ∝ F⁻²
    assert np.polyfit(np.log(frames[fine]), np.log(errors[fine]), 1)[0] == pytest.approx(-2.0, abs=0.05)
    assert np.all(np.diff(errors) < 0)


@pytest.mark.parametrize("case", stability.cases(quick=True), ids=lambda c: c.case)
def test_the_hard_cases_are_stable_without_any_guard(case):
    outcome = judge(LESSON, case)
    assert outcome.verdict == case.expect == "stable", outcome.detail


@pytest.mark.parametrize("overrides, words", [
    (dict(w_dent_front=1.5), ["w_dent_front", "1.5", "[0, 1]"]),
    (dict(w_squash=-0.1), ["w_squash", "[0, 1]"]),
    (dict(targets="dent_front,dent_top"), ["dent_top", "is not a target"]),
    (dict(targets="dent_front", w_bend=0.5), ["w_bend", "does not author"]),
    (dict(targets="squash", wobble=1.0), ["wobble", "does not author"]),
    (dict(arena_width=3.0), ["arena", "too small"]),
])
def test_bad_parameters_are_refused_before_anything_is_allocated(overrides, words):
    with pytest.raises(sandbox.ParamError) as e:
        sandbox.load(LESSON, **overrides)
    assert all(w in str(e.value) for w in words), str(e.value)


@pytest.mark.parametrize("preset", ["default", "jelly", "same_dent"])
def test_no_physics_is_allocated(preset):
    scene = sandbox.load(LESSON, preset)
    assert {f["name"] for f in scene.fields} == NO_PHYSICS
    assert "v" not in scene.state()


def test_sandbox_info_lists_only_the_library_and_the_shapes():
    out = run_cli("info", LESSON)
    assert out.returncode == 0, out.stderr
    listed = out.stdout.split("fields allocated by scene 'default':")[1].strip().splitlines()
    names = {line.split()[0] for line in listed} - {"total"}
    assert names == NO_PHYSICS


def test_the_state_is_the_same_on_one_and_two_threads():
    assert state_digest(LESSON, "default", frames=40, threads=1) == state_digest(LESSON, "default", frames=40, threads=2)


def test_a_render_draws_the_bodies(tmp_path):
    scene = sandbox.load(LESSON, "same_dent")
    sandbox.render(scene, str(tmp_path / "x.gif"), frames=3, size=64)
    assert (tmp_path / "x.gif").stat().st_size > 100


def test_the_grader_gives_the_lessons_functions_full_marks_and_the_stubs_zero(tmp_path):
    # an honest solution written out (the lesson's own functions, imported, would earn 0)
    reference = os.path.join(REPO, "tests", "submissions", LESSON, "reference.py")
    report = grade(LESSON, reference, stream=None)
    assert report["score"] == report["max_score"] > 0, report
    stubs = grade(LESSON, os.path.join(REPO, "lessons", LESSON, "exercise.py"), stream=None)
    assert stubs["score"] == 0
    assert all(t["output"].startswith("not implemented yet") for t in stubs["tests"])
    assert math.isclose(stubs["max_score"], report["max_score"])


def test_a_cone_mask_and_a_loop_that_never_wraps_lose_exactly_their_checks(tmp_path):
    broken = tmp_path / "broken.py"
    broken.write_text(open(os.path.join(REPO, "tests", "submissions", LESSON, "reference.py")).read() + '''


@ti.func
def mask_falloff(r: float, radius: float):
    return ti.max(1.0 - r / radius, 0.0) ** 2


@ti.func
def wobble_keyframes(t: float, period: float, frames: int):
    phase = frames * (t / period - ti.floor(t / period))
    a = ti.min(int(ti.floor(phase)), frames - 1)
    return a, ti.min(a + 1, frames - 1), phase - a
''')
    report = grade(LESSON, str(broken), stream=None)
    failed = {t["name"] for t in report["tests"] if t["score"] < t["max_score"]}
    assert failed == {"mask_falloff: m = (1 - (r/R)²)²", "wobble_keyframes: (a, b, f)",
                      "scene: a dent stays local", "scene: the wobble is a keyframed loop"}
    assert "(1 - (r/R)²)² says" in next(t["output"] for t in report["tests"] if t["name"] == "scene: a dent stays local")
