"""The ragdoll lesson: stick and angle projections, the two solvers, symmetry, collisions, contacts
between bodies, presets."""
import math

import numpy as np
import pytest
import taichi as ti

import sandbox
from lessons.ragdoll import model
from lessons.ragdoll import formulas
from helpers import digest_of, run_cli, state_digest

vec2 = sandbox.vec2


@ti.kernel
def project_stick(x: ti.types.ndarray(), w: ti.types.ndarray(), d_min: float, d_max: float):
    dx1, dx2 = formulas.stick_correction(x[0], x[1], w[0], w[1], d_min, d_max)
    x[0] += dx1
    x[1] += dx2


@ti.kernel
def project_angle(x: ti.types.ndarray(), w: ti.types.ndarray(), theta_min: float, theta_max: float,
                  cone: ti.types.ndarray()):
    dxi, dxj, dxk = formulas.angle_correction(x[0], x[1], x[2], w[0], w[1], w[2], theta_min, theta_max,
                                             formulas.vec3(cone[0], cone[1], cone[2]))
    x[0] += dxi
    x[1] += dxj
    x[2] += dxk


@ti.kernel
def project_contact(x: ti.types.ndarray(), w: ti.types.ndarray(), reach: float):
    dx0 = formulas.contact_correction(x[0], x[1], w[0], w[1], reach)     # each end computes its own half
    dx1 = formulas.contact_correction(x[1], x[0], w[1], w[0], reach)
    x[0] += dx0
    x[1] += dx1


@ti.kernel
def angle_of(x: ti.types.ndarray()) -> float:
    return formulas.chain_angle(x[0], x[1], x[2])


def vec_array(values):
    a = ti.ndarray(vec2, len(values))
    a.from_numpy(np.asarray(values, dtype=np.float64))
    return a


def float_array(values):
    a = ti.ndarray(float, len(values))
    a.from_numpy(np.asarray(values, dtype=np.float64))
    return a


# -- one projection -----------------------------------------------------------------------------------
@pytest.mark.parametrize("length", [0.3, 1.7])
def test_stick_projection_restores_rest_length_and_keeps_centroid(length):
    x0 = np.array([[0.1, -0.2], [0.1 + 0.6 * length, -0.2 + 0.8 * length]])
    m = np.array([1.0, 7.0])
    x, w = vec_array(x0), float_array(1.0 / m)
    project_stick(x, w, 1.0, 1.0)
    x1 = x.to_numpy()
    assert np.linalg.norm(x1[1] - x1[0]) == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_allclose(m @ x1, m @ x0, atol=1e-14)
    # The lighter point moves seven times as far as the heavier one.
    moved = np.linalg.norm(x1 - x0, axis=1)
    assert moved[0] == pytest.approx(7.0 * moved[1], rel=1e-12)


def test_min_max_stick_projects_only_outside_its_interval():
    x0 = np.array([[0.0, 0.0], [0.8, 0.0]])
    x, w = vec_array(x0), float_array([1.0, 1.0])
    project_stick(x, w, 0.0, 1.0)                       # a slack rope link: untouched
    np.testing.assert_array_equal(x.to_numpy(), x0)
    project_stick(x, w, 0.9, 1.0)                       # too short for a min distance of 0.9
    assert np.linalg.norm(np.diff(x.to_numpy(), axis=0)) == pytest.approx(0.9, abs=1e-14)


def test_angle_projection_conserves_momentum_and_reaches_the_range():
    rng = np.random.default_rng(3)
    x0 = np.array([[-1.0, 0.0], [0.0, 0.0], [0.3, 0.9]]) + rng.normal(0, 0.05, (3, 2))
    m = np.array([1.0, 2.5, 0.4])
    lo, hi = math.pi - 0.3, math.pi + 0.3
    x, w, cone = vec_array(x0), float_array(1.0 / m), float_array(model.angle_cone(lo, hi))
    assert not lo <= angle_of(x) <= hi
    for _ in range(20):
        project_angle(x, w, lo, hi, cone)
        np.testing.assert_allclose(m @ x.to_numpy(), m @ x0, rtol=0, atol=1e-12)
    assert lo - 1e-9 <= angle_of(x) <= hi + 1e-9
    inside = x.to_numpy()
    project_angle(x, w, lo, hi, cone)                   # inside now: nothing more to do
    np.testing.assert_array_equal(x.to_numpy(), inside)


def test_contact_projection_pushes_apart_to_the_reach_and_keeps_the_centroid():
    x0 = np.array([[0.2, 0.1], [0.26, 0.18]])                        # 0.1 apart
    m = np.array([1.0, 4.0])
    x, w = vec_array(x0), float_array(1.0 / m)
    project_contact(x, w, 0.25)
    x1 = x.to_numpy()
    assert np.linalg.norm(x1[1] - x1[0]) == pytest.approx(0.25, abs=1e-14)
    np.testing.assert_allclose(m @ x1, m @ x0, rtol=0, atol=1e-15)
    (ax, ay), (bx, by) = x1[1] - x1[0], x0[1] - x0[0]
    assert ax * by - ay * bx == pytest.approx(0.0, abs=1e-15)          # pushed along the line of centres
    project_contact(x, w, 0.2)                                        # apart already: a contact only pushes
    np.testing.assert_array_equal(x.to_numpy(), x1)


# -- the scene -----------------------------------------------------------------------------------------
def test_free_fall_of_an_unconstrained_particle_is_exact():
    scene = sandbox.load("ragdoll", "rope", links=1, pin=False, min_stretch=0.0, max_stretch=100.0,
                         speed=3.0, launch_angle=0.7, start_y=50.0, obstacles="", ground=False)
    x0 = scene.state()["x"].copy()
    v0 = 3.0 * np.array([math.cos(0.7), math.sin(0.7)])
    scene.run(12)
    t = scene.time
    exact = x0 + v0 * t + 0.5 * np.array([0.0, -9.81]) * t * t
    # Exact but for round-off (240 substeps); a first-order start would be off by g·dt·t/2 ≈ 3e-3 m.
    np.testing.assert_allclose(scene.state()["x"], exact, rtol=0, atol=1e-9)


def test_velocity_damping_decays_the_verlet_velocity_geometrically():
    # x' - x = (1 - c)(x - x*) without forces: v_n = (1 - c)^n v_0, c = damping·dt.
    scene = sandbox.load("ragdoll", "rope", links=1, pin=False, max_stretch=100.0, speed=2.0, gravity=0.0,
                         damping=3.0, obstacles="", ground=False, walls=False)
    scene.run(5)
    n, c = 5 * scene.p.substeps, 3.0 * scene.p.dt
    np.testing.assert_allclose(scene.state()["v"][:, 0], 2.0 * (1 - c) ** n, rtol=1e-10)


@pytest.mark.parametrize("overrides, words", [
    (dict(iterations=0), "iterations"),
    (dict(iterations=-3), "iterations"),
    (dict(mass=-1.0), "mass"),
    (dict(head_mass=-2.0), "head_mass"),
    (dict(extra_joints="b-b"), "itself"),
    (dict(extra_joints="b-z"), "extra_joints"),
    (dict(min_stretch=1.2, max_stretch=1.1), "min_stretch"),
    (dict(obstacles="1,2"), "obstacles"),
    (dict(stairs=20, step_depth=1.0), "stairs"),
])
def test_bad_parameters_are_refused(overrides, words):
    with pytest.raises(sandbox.ParamError, match=words):
        sandbox.load("ragdoll", "default", **overrides)


def test_default_drop_keeps_constraints_and_stays_out_of_the_surfaces():
    scene = sandbox.load("ragdoll")
    rec = scene.run(40)
    # Impacts stretch a joint by about a percent for a frame; at rest the joints are exact again.
    assert rec["constraint.max_rel_error"].max() < 0.05
    assert rec["constraint.max_rel_error"][-1] < 1e-3
    assert rec["penetration.max"].max() < 1e-9
    assert rec["angle.max_violation"].max() < 1e-2
    # It went down the stairs: the hip ends well below and to the right of where it started.
    start, end = scene.bodies.x[6], scene.state()["x"][6]
    assert end[0] > start[0] + 1.0 and end[1] < start[1] - 1.0


def perturbed(scene, sigma, seed=1):
    """The scene's initial positions with Gaussian noise of ``sigma`` metres, at rest."""
    return scene.bodies.x + np.random.default_rng(seed).normal(0.0, sigma, scene.bodies.x.shape)


def error_after_one_substep(solver, iterations, x):
    """constraint.max_rel_error after one weightless, collision-free substep from positions x at rest:
    the projection alone."""
    scene = sandbox.load("ragdoll", "standing", solver=solver, iterations=iterations, substeps=1, gravity=0.0,
                         ground=False, walls=False)
    scene.load_state(x)
    scene.advance()
    scene._metrics = None
    return scene.metrics()["constraint.max_rel_error"]


def test_constraint_error_falls_with_iterations_and_faster_for_gauss_seidel():
    x = perturbed(sandbox.load("ragdoll", "standing"), 0.03)
    counts = [1, 2, 4, 8, 16, 32]
    jacobi = [error_after_one_substep("jacobi", n, x) for n in counts]
    seidel = [error_after_one_substep("gauss_seidel", n, x) for n in counts]
    assert all(np.diff(jacobi) < 0) and all(np.diff(seidel) < 0)
    assert all(s < j for s, j in zip(seidel, jacobi))
    assert seidel[-1] < 1e-3 * jacobi[-1]   # Gauss–Seidel converges at a far better rate per iteration


def asymmetry(x, partner):
    """How far positions are from their mirror image across x = 0."""
    return max(np.abs(x[:, 0] + x[partner, 0]).max(), np.abs(x[:, 1] - x[partner, 1]).max())


def test_jacobi_keeps_the_mirror_symmetric_ragdoll_symmetric_and_gauss_seidel_does_not():
    partner = model.mirror_partner()
    assert asymmetry(sandbox.load("ragdoll", "limp", tilt=0.0).bodies.x, partner) == 0.0
    worst = {}
    for solver in ("jacobi", "gauss_seidel"):
        scene = sandbox.load("ragdoll", "limp", solver=solver, tilt=0.0, walls=False, start_y=1.0)
        worst[solver] = 0.0
        for _ in range(100):
            scene.step()
            worst[solver] = max(worst[solver], asymmetry(scene.state()["x"], partner))
    assert worst["jacobi"] <= 1e-9
    assert worst["gauss_seidel"] > 1e-3      # the sequential order tips it over to one side


@pytest.mark.parametrize("solver", ["jacobi", "gauss_seidel"])
def test_angle_constraints_bring_a_bent_ragdoll_into_range(solver):
    scene = sandbox.load("ragdoll", "standing", solver=solver, iterations=2000, substeps=1, gravity=0.0,
                         ground=False, walls=False, tilt=0.0, angle_limit=0.5)
    x = scene.bodies.x.copy()
    x[[1, 2]] = x[3] + (x[[1, 2]] - x[3]) @ np.array([[0.0, -1.0], [1.0, 0.0]])   # left arm up 90°
    x[9] = x[7] + (x[9] - x[7]) @ np.array([[0.0, 1.0], [-1.0, 0.0]])             # left shin bent 90°
    scene.load_state(x)
    assert scene.metrics()["angle.max_violation"] > 0.5
    scene.advance()
    scene._metrics = None
    m = scene.metrics()
    assert m["angle.max_violation"] < 1e-8 and m["constraint.max_rel_error"] < 1e-8
    moved = scene.bodies.mass @ scene.state()["x"] - scene.bodies.mass @ x
    np.testing.assert_allclose(moved, 0.0, atol=1e-12)      # every projection, and the split-mass mean


@pytest.mark.parametrize("solver", ["jacobi", "gauss_seidel"])
def test_a_tumbling_ragdoll_in_free_flight_keeps_its_momentum(solver):
    # Random velocities stretch the joints and bend the chains every substep; every projection,
    # and Jacobi's mean with split masses, keeps Σ m x, so Σ m v stays what it was.
    scene = sandbox.load("ragdoll", "standing", solver=solver, gravity=0.0, ground=False, walls=False)
    x = scene.bodies.x
    scene.load_state(x, x - np.random.default_rng(2).normal(0.0, 0.01, x.shape))
    before = scene.metrics()
    rec = scene.run(30)
    assert rec["constraint.max_rel_error"].max() > 1e-6 and rec["angle.max_violation"].max() > 0
    for axis in ("x", "y"):
        assert abs(before[f"momentum.{axis}"]) > 1.0
        np.testing.assert_allclose(rec[f"momentum.{axis}"], before[f"momentum.{axis}"], rtol=0, atol=1e-10)


def test_with_angle_constraints_the_standing_ragdoll_stays_up():
    heads = {}
    for preset in ("standing", "limp"):
        scene = sandbox.load("ragdoll", preset)
        scene.run(90)                                  # 3 s
        heads[preset] = scene.state()["x"][model.HEAD, 1]
    top = sandbox.load("ragdoll", "standing").bodies.x[model.HEAD, 1]
    assert heads["standing"] > 0.9 * top                # "it can almost stand by itself"
    assert heads["limp"] < 0.2 * top                    # the pile of spaghetti


def test_friction_stops_a_sliding_pair_after_the_coulomb_distance():
    for mu in (0.2, 0.5):
        scene = sandbox.load("ragdoll", "rope", links=1, pin=False, speed=3.0, launch_angle=0.0, start_x=-2.0,
                             start_y=0.02, obstacles="", friction=mu, walls=False)
        x0 = scene.state()["x"][:, 0].copy()
        scene.run(90)
        slid = scene.state()["x"][:, 0] - x0
        np.testing.assert_allclose(slid, 3.0 ** 2 / (2 * mu * 9.81), rtol=1e-4)   # v²/(2 μ g)
        assert scene.metrics()["energy.kinetic"] == 0.0


@pytest.mark.parametrize("preset", ["thrown", "heavy_head"])
def test_extreme_presets_stay_finite_and_out_of_the_surfaces(preset):
    scene = sandbox.load("ragdoll", preset)
    rec = scene.run(60)                                # the guard would raise on NaN or energy growth
    assert np.isfinite(scene.state()["x"]).all()
    assert rec["penetration.max"].max() <= scene.bodies.radius.min()
    assert rec["constraint.max_rel_error"][-1] < 0.01
    assert rec["energy.total"].max() <= rec["energy.total"][0] * (1 + 1e-9)
    w = scene.p.box_width / 2
    assert (np.abs(scene.state()["x"][:, 0]) <= w).all()   # nothing went through a wall


def test_the_rope_is_max_distance_only():
    rope = dict(gravity=0.0, substeps=1, obstacles="", pin=False, links=10)
    for min_stretch, expected in ((0.0, 0.5), (1.0, 1.0)):     # a rope keeps its slack; sticks push back
        scene = sandbox.load("ragdoll", "rope", min_stretch=min_stretch, iterations=2000, **rope)
        x = scene.bodies.x.copy()
        x[:, 0] = x[0, 0] + 0.5 * (x[:, 0] - x[0, 0])            # every link at half its length
        scene.load_state(x)
        scene.advance()
        length = np.linalg.norm(np.diff(scene.state()["x"], axis=0), axis=1)
        np.testing.assert_allclose(length, expected * scene.p.link_length, rtol=1e-6)
    scene = sandbox.load("ragdoll", "rope")
    rec = scene.run(30)
    assert rec["constraint.max_rel_error"].max() < 0.1            # a swinging rope stretches a little
    np.testing.assert_array_equal(scene.state()["x"][0], scene.bodies.x[0])    # the pinned end stays put


def test_dragging_moves_the_grabbed_hand():
    scene = sandbox.load("ragdoll", "standing")
    hand = scene.state()["x"][model.HANDS[0]]
    assert scene.grab(hand + 0.01) == model.HANDS[0]
    target = hand + np.array([-0.3, 0.5])
    scene.drag(target)
    scene.run(15)
    np.testing.assert_allclose(scene.state()["x"][model.HANDS[0]], target, atol=1e-12)
    assert scene.metrics()["constraint.max_rel_error"] < 0.01
    scene.release()
    scene.run(1)
    assert np.linalg.norm(scene.state()["x"][model.HANDS[0]] - target) > 1e-3   # let go, it moves again


def test_a_feature_that_is_off_allocates_nothing():
    on = {f["name"] for f in sandbox.load("ragdoll", "default").fields}
    off = {f["name"] for f in sandbox.load("ragdoll", "limp", solver="gauss_seidel").fields}
    assert {"chains", "chain_delta", "stick_delta", "circles"} <= on
    assert not any(name.startswith("chain") or name.startswith("stick_inc") or name == "circles" for name in off)


def test_determinism_across_runs_and_threads():
    # Twelve ragdolls thrown at each other (±6 m/s): their contacts, through the grid and the
    # substeps split by the approach speed, and their bodies come out bit-identical for one thread and two.
    overrides = dict(ragdolls=12, box_width=30.0, stairs=10, step_depth=2.0, start_x=-10.0, start_y=4.0,
                     jitter=6.0)
    here = sandbox.load("ragdoll", "crowd", **overrides)
    assert here.contact_parts() == 2                                  # approaching at ~17 m/s: substeps split
    assert here.run(15)["contact.count"].sum() >= 3
    one = state_digest("ragdoll", "crowd", overrides, frames=15, threads=1)
    assert one == state_digest("ragdoll", "crowd", overrides, frames=15, threads=2)
    assert one == digest_of(here.state())  # a third run: this process, on its own thread count


def test_cli_render_and_a_refused_parameter(tmp_path):
    out = tmp_path / "ragdoll.gif"
    done = run_cli("render", "ragdoll", "--scene", "default", "--frames", "3", "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert out.stat().st_size > 0
    bad = run_cli("render", "ragdoll", "--set", "iterations=0", "--frames", "3", "--out", str(tmp_path / "x.gif"))
    assert bad.returncode == 2 and "iterations" in bad.stderr + bad.stdout
    assert not (tmp_path / "x.gif").exists()


# -- contacts between bodies ----------------------------------------------------------------------------
def brute_force_pairs(x, reach_of, body):
    """Every pair i < j of particles of different bodies with |x_i - x_j|² < reach², O(N²)."""
    d = x[:, None] - x[None]
    reach = reach_of[:, None] + reach_of[None]
    touching = (d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] < reach * reach) & (body[:, None] != body[None])
    return np.argwhere(np.triu(touching, 1))


def bodies_of(scene):
    return np.repeat(np.arange(scene.bodies.n_bodies), np.diff(scene.bodies.body_start))


def overlap(scene):
    """Per pair of particles of different bodies, how far inside their contact distance they are,
    over that distance: max (reach - |x_i - x_j|) / reach, brute force."""
    x, r, body = scene.state()["x"], scene.p.contact_scale * scene.bodies.radius, bodies_of(scene)
    reach = r[:, None] + r[None]
    gap = (reach - np.linalg.norm(x[:, None] - x[None], axis=2)) / reach
    return float(np.where(body[:, None] != body[None], gap, -np.inf).max())


@pytest.mark.parametrize("seed, side, offset, scale", [
    (0, 1.0, (0.0, 0.0), 1.0), (1, 3.0, (-0.3, 0.1), 1.0), (2, 1.5, (1e3, -2e3), 1.0), (3, 2.0, (0.0, 5.0), 2.5),
])
def test_the_contact_search_equals_brute_force(seed, side, offset, scale):
    # 12 ragdolls' 132 particles (radii 0.025 to 0.125 m) at random in a square around negative and
    # positive cells, far ones too: the hashed grid finds exactly the pairs of different bodies that touch.
    scene = sandbox.load("ragdoll", "crowd", ragdolls=12, contact_scale=scale)
    rng = np.random.default_rng(seed)
    x = rng.uniform(-side / 2, side / 2, scene.bodies.x.shape) + offset
    x[5] = x[40] + [1e-3, 0.0]                                        # one pair on top of each other
    scene.load_state(x)
    want = brute_force_pairs(x, scale * scene.bodies.radius, bodies_of(scene))
    got = scene.contact_pairs()
    assert len(want) > 10
    np.testing.assert_array_equal(got, want)
    assert scene.metrics()["contact.count"] == len(want)


def drop_on_top(**overrides):
    """Two ragdolls, the second released 1.9 m above the first, which stands on the ground."""
    scene = sandbox.load("ragdoll", "standing", ragdolls=2, **overrides)
    x = scene.bodies.x.copy()
    x[11:] = x[:11] + [0.05, 1.9]
    scene.load_state(x)
    return scene


def test_two_ragdolls_dropped_on_each_other_stay_apart():
    scene = drop_on_top()
    assert scene.contact_parts() == 1                                  # slow: substeps not split
    worst, count = [], []
    for _ in range(90):                                                # 3 s: it lands, both fall over, rest
        scene.step()
        worst.append(overlap(scene))
        count.append(scene.metrics()["contact.count"])
    assert max(count) >= 2                                             # they did land on each other
    # After each frame's projections no particle is inside another body's contact distance by more
    # than 2% of it (the Jacobi passes, and the ground pushing back, leave a little: 0.6% here) ...
    assert max(worst) < 0.02
    # ... and at rest less than 0.1% (gravity presses them together by g dt² each substep).
    assert worst[-1] < 1e-3
    assert scene.metrics()["penetration.max"] < 1e-9 and scene.metrics()["constraint.max_rel_error"] < 1e-3
    through = drop_on_top(body_contacts=False)                         # without contacts: straight through
    assert max(overlap(through) for _ in range(60) if through.step() is None) > 0.3


def lying_pair(dx, dy, v, **overrides):
    """Two ragdolls lying on their backs: the first on the ground, the second (dx, dy) from it
    moving at velocity v."""
    scene = sandbox.load("ragdoll", "standing", ragdolls=2, **overrides)
    x = scene.bodies.x[:11]
    q = (x - x.mean(0)) @ np.array([[0.0, -1.0], [1.0, 0.0]])                 # a quarter turn
    q[:, 1] += scene.bodies.radius[:11].max() + 1e-3 - q[:, 1].min()
    x = np.concatenate([q, q + [dx, dy]])
    x_prev = x.copy()
    x_prev[11:] -= np.asarray(v) * scene.p.dt
    scene.load_state(x, x_prev)
    return scene


@pytest.mark.parametrize("dx", [0.1, 0.0])
def test_a_fast_drop_stays_within_two_percent_of_the_reach(dx):
    # Dropped from 3 m onto the other (released 0.3 m above it at the speed of the remaining
    # 2.7 m: 7.3 m/s, 1.2 cm a substep), 0.1 m aside and straight on top: brute force over every
    # frame, no pair ends one more than 2% inside its reach.
    worst = {}
    for contacts in (True, False):
        scene = lying_pair(dx, 0.3, [0.0, -np.sqrt(2 * 9.81 * 2.7)], body_contacts=contacts)
        worst[contacts] = max(overlap(scene) for _ in range(15) if scene.step() is None)
    assert worst[True] < 0.02 and worst[False] > 0.3, worst          # without contacts: through


def test_a_fast_side_impact_is_split_into_parts_the_contacts_can_hold():
    # Flung sideways at 50 m/s (the `thrown` preset's speed: 8.3 cm a substep against a hand's
    # reach of 5 cm) into the other, one substep a frame so that every substep is checked by
    # brute force: unsplit, pairs end substeps past the 2% bound; split by the approach speed
    # into four parts, within half of it.
    worst = {}
    for split in (1, 64):
        scene = lying_pair(-1.5, 0.0, [50.0, 0.0], substeps=1, box_width=20.0, contact_split=split)
        assert scene.contact_parts() == min(split, 4)                  # ⌈2 · 50.3 m/s · dt / 5 cm⌉ = 4
        worst[split] = max(overlap(scene) for _ in range(25) if scene.step() is None)
    assert worst[1] > 0.03 and worst[64] < 0.01, worst


def test_contact_projections_keep_the_momentum_of_two_free_colliding_bodies():
    # Weightless, no ground or walls: the two ragdolls, one with a heavy head, fly into each other.
    scene = sandbox.load("ragdoll", "standing", ragdolls=2, gravity=0.0, ground=False, walls=False, head_mass=3.0,
                         angle_limit=0.5)
    x = scene.bodies.x
    v = np.repeat([[4.0, 0.3], [-2.0, 0.0]], 11, axis=0)
    scene.load_state(x, x - v * scene.p.dt)
    before = scene.metrics()
    rec = scene.run(20)
    assert rec["contact.count"].max() >= 1
    v_after = scene.state()["v"]
    assert abs(scene.bodies.mass[:11] @ (v_after[:11, 0] - v[:11, 0])) > 5.0    # the collision exchanged momentum
    for axis in ("x", "y"):
        assert abs(before[f"momentum.{axis}"]) > 1.0
        np.testing.assert_allclose(rec[f"momentum.{axis}"], before[f"momentum.{axis}"], rtol=0, atol=1e-10)


def test_contacts_are_off_for_one_body_and_when_switched_off():
    names = lambda scene: {f["name"] for f in scene.fields}                         # noqa: E731
    assert {"cell_start", "partners", "contact_delta"} <= names(sandbox.load("ragdoll", "crowd", ragdolls=4))
    for scene in (sandbox.load("ragdoll", "default"),
                  sandbox.load("ragdoll", "crowd", ragdolls=4, body_contacts=False)):
        assert not names(scene) & {"body_of", "cell_start", "partners", "contact_delta"}
        assert "contact.count" not in scene.metrics()


def test_dragging_with_contacts_moves_the_hand_in_equal_steps_to_the_mouse():
    # With several bodies each substep is a launch of its own: the held hand still moves along the
    # straight line, 1/n of what is left each substep, and is at the mouse at the end of the frame.
    scene = sandbox.load("ragdoll", "standing", ragdolls=2, box_width=8.0)
    hand = scene.state()["x"][model.HANDS[0]]
    assert scene.grab(hand + 0.01) == model.HANDS[0]
    target = hand + np.array([-0.3, 0.5])
    scene.drag(target)
    scene.run(1)
    np.testing.assert_allclose(scene.state()["x"][model.HANDS[0]], target, atol=1e-12)
    np.testing.assert_allclose(scene.state()["v"][model.HANDS[0]], (target - hand) / 20 / scene.p.dt, rtol=1e-9)
