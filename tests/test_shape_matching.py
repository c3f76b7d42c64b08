"""Shape matching (Müller et al. 2005): exact goals, proper rotations, momentum, no overshoot,
unconditional stability, recovery, exact affine and quadratic fits, refused parameters, determinism."""
import numpy as np
import pytest

import sandbox
from helpers import digest_of, numerical_gradient, run_cli, state_digest

LESSON = "shape_matching"
#: No gravity, boundaries, contacts or damping: the shape-matching update alone.
FREE = dict(gravity=0.0, ground=False, walls=False, collisions=False, damping=0.0, body_size=0.3)


def load(scene="default", **overrides):
    return sandbox.load(LESSON, scene, **overrides)


def rotation(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def per_body(scene, fn):
    """New positions: fn(b, rest points of body b) for every body, concatenated."""
    rest = scene.x0.to_numpy()
    ends = np.append(scene.body_first[1:], len(rest))
    return np.concatenate([fn(b, rest[a:e]) for b, (a, e) in enumerate(zip(scene.body_first, ends))])


def random_deformation(scene, rng, amount=0.3):
    """Each body rotated, moved and deformed by a random linear map plus noise."""
    def deform(b, q):
        m = np.eye(2) + amount * rng.normal(size=(2, 2))
        return q @ m.T @ rotation(rng.uniform(0, 2 * np.pi)).T + rng.uniform(-2, 2, 2) \
            + amount * 0.1 * rng.normal(size=q.shape)
    return per_body(scene, deform)


# -- goals ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("mode,clusters", [("rigid", 1), ("linear", 1), ("quadratic", 1), ("all", 2)])
def test_rigidly_moved_rest_shape_is_its_own_goal(mode, clusters):
    scene = load(mode=mode, clusters=clusters, **FREE)
    rng = np.random.default_rng(1)
    x = per_body(scene, lambda b, q: q @ rotation(rng.uniform(0, 2 * np.pi)).T + rng.uniform(-3, 3, 2))
    scene.set_state(x)
    assert np.abs(scene.goals() - x).max() < 1e-12


def test_rotation_is_proper_for_any_apq_including_singular_and_reflected():
    scene = load(bodies=40, mode="rigid", **FREE)
    rng = np.random.default_rng(2)
    maps = []
    for b in range(40):
        m = rng.normal(size=(2, 2))
        if b % 4 == 1:
            m = np.outer(rng.normal(size=2), rng.normal(size=2))     # rank 1: points on a line
        elif b % 4 == 2:
            m = rotation(rng.uniform(0, 2 * np.pi)) @ np.diag(rng.uniform(0.5, 2.0, 2) * [1, -1])  # mirrored
        elif b % 4 == 3 and b < 20:
            m = np.zeros((2, 2))                                      # every point on one spot
        maps.append(m)
    x = per_body(scene, lambda b, q: q @ maps[b].T + rng.uniform(-2, 2, 2))
    scene.set_state(x)
    r = scene.rotations()
    assert np.abs(np.einsum("cki,ckj->cij", r, r) - np.eye(2)).max() < 1e-12
    assert np.abs(np.linalg.det(r) - 1.0).max() < 1e-12
    # Against Kabsch by SVD: the rotation maximising tr(Rᵀ A_pq) is U diag(1, det(U Vᵀ)) Vᵀ.
    rest, xx = scene.x0.to_numpy(), x
    ends = np.append(scene.body_first[1:], len(rest))
    for b, (a, e) in enumerate(zip(scene.body_first, ends)):
        a_pq = (xx[a:e] - xx[a:e].mean(0)).T @ (rest[a:e] - rest[a:e].mean(0))
        if np.abs(a_pq).max() < 1e-12:
            continue  # all points on one spot: A_pq is round-off, any rotation will do
        u, _, vt = np.linalg.svd(a_pq)
        best = u @ np.diag([1.0, np.linalg.det(u @ vt)]) @ vt
        assert np.abs(r[b] - best).max() < 1e-9


def test_linear_mode_with_beta_one_reproduces_affine_deformations():
    rng = np.random.default_rng(3)
    free = load(mode="linear", beta=1.0, preserve_area=False, clusters=2, **FREE)
    x = per_body(free, lambda b, q: q @ (np.eye(2) + 0.5 * rng.normal(size=(2, 2))).T + rng.uniform(-1, 1, 2))
    free.set_state(x)
    assert np.abs(free.goals() - x).max() < 1e-12
    # With the area kept, the affine maps of det 1 (stretch and shear, no change of area).
    kept = load(mode="linear", beta=1.0, **FREE)
    shear = np.array([[1.0, 0.7], [0.0, 1.0]]) @ np.diag([1.6, 1 / 1.6])
    x = per_body(kept, lambda b, q: q @ (rotation(b) @ shear).T + [b, 0.0])
    kept.set_state(x)
    assert np.abs(kept.goals() - x).max() < 1e-12


@pytest.mark.parametrize("clusters", [1, 2])
def test_quadratic_mode_with_beta_one_reproduces_quadratic_deformations(clusters):
    scene = load(mode="quadratic", beta=1.0, clusters=clusters, **FREE)
    rng = np.random.default_rng(4)

    def bend(b, q):
        quad = np.stack([q[:, 0] ** 2, q[:, 1] ** 2, q[:, 0] * q[:, 1]], axis=1)
        return q @ (np.eye(2) + 0.3 * rng.normal(size=(2, 2))).T + quad @ rng.normal(size=(3, 2)) + [b, 0.0]
    x = per_body(scene, bend)
    scene.set_state(x)
    assert np.abs(scene.goals() - x).max() < 1e-12


def test_more_clusters_let_a_rigid_body_follow_a_bend():
    """Rigid clusters: one cluster can only rotate the whole body, overlapping clusters rotate
    each region on its own, so the averaged goals follow a bend ever more closely."""
    errors = []
    for k in (1, 2, 3):
        scene = load(mode="rigid", clusters=k, bodies=1, **dict(FREE, body_size=0.6))
        x = per_body(scene, lambda b, q: np.stack([q[:, 0], q[:, 1] + 1.5 * q[:, 0] ** 2], axis=1))
        scene.set_state(x)
        errors.append(scene.metrics()["shape.rms_error"])
    assert errors[0] > errors[1] > errors[2] and errors[2] < 0.6 * errors[0]


# -- the update ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("mode,clusters", [("rigid", 1), ("linear", 2), ("quadratic", 1)])
def test_goal_pull_conserves_linear_and_angular_momentum(mode, clusters):
    scene = load(mode=mode, clusters=clusters, substeps=10, **dict(FREE, damping=5.0))
    rng = np.random.default_rng(5)
    scene.set_state(random_deformation(scene, rng), rng.normal(size=(scene.n_points, 2)))
    before = scene.metrics()
    rec = scene.run(5)  # 50 steps: round-off alone moves the sums by ~5e-15 a step
    for name in ("momentum.x", "momentum.y", "angular_momentum"):
        assert np.abs(rec[name] - before[name]).max() < 1e-12 * max(1.0, abs(before[name])), name


@pytest.mark.parametrize("alpha", [1.0, 0.35])
def test_one_step_from_rest_goes_the_fraction_alpha_of_the_way(alpha):
    scene = load(mode="all", alpha=alpha, substeps=1, **FREE)
    x = random_deformation(scene, np.random.default_rng(6))
    scene.set_state(x)
    g = scene.goals()
    scene.step()
    x_new = scene.state()["x"]
    # x' = x + α (g - x): the point is left (1 - α) of its way short of its goal, never beyond it.
    assert np.abs(x_new - (x + alpha * (g - x))).max() < 1e-12
    assert np.abs((x_new - g) - (1 - alpha) * (x - g)).max() < 1e-12


@pytest.mark.parametrize("alpha,dt", [(1.0, 1e-4), (1.0, 1.0), (0.4, 1e-2)])
def test_unconditionally_stable_over_ten_thousand_steps(alpha, dt):
    """Without contacts the error e = x - g and u = dt v follow e' = (1 - α) e + u, u' = u - α e
    for fixed goals: |eigenvalues| = 1, and from rest |e| stays within 2/sqrt(4 - α) <= 1.155 of
    its start, whatever dt. Rigid, linear (β blend) and quadratic goals, one body each at least."""
    scene = load(mode="all", alpha=alpha, dt=dt, substeps=100, preserve_area=False, **FREE)
    scene.set_state(random_deformation(scene, np.random.default_rng(7)))
    start = scene.metrics()["shape.rms_error"]
    rec = scene.run(100)
    errors = rec["shape.rms_error"]
    assert np.all(np.isfinite(errors)) and np.all(np.isfinite(scene.state()["x"]))
    assert errors.max() <= 1.2 * start


def test_area_preserving_goals_are_not_covered_by_the_guarantee():
    """Â = A / sqrt(det A) is no least-squares fit: the goal swells as the body shrinks, and the
    pull pumps energy into the deformation (the same case without the normalisation is stable)."""
    growth = {}
    for keep in (True, False):
        scene = load(mode="linear", alpha=1.0, beta=0.9, substeps=30, preserve_area=keep, **FREE)
        scene.set_state(random_deformation(scene, np.random.default_rng(0)))
        start = scene.metrics()["shape.rms_error"]
        errors = []
        for _ in range(10):  # stepped without the guard, which would stop the growth being measured
            scene.advance()
            errors.append(scene.measure()["shape.rms_error"])
        growth[keep] = max(errors) / start
    assert growth[True] > 2.0 and growth[False] <= 1.2


def test_squash_recovers_its_rest_shape_and_plastic_clusters_keep_the_dent():
    """Pressed to 40 % of its height for 0.5 s, then released: within 1 % RMS of its rest shape a
    second after the plate has gone (what remains is the sag under gravity, ~ g dt²/α). With
    plasticity the dent stays."""
    for preset, recovered in (("squash", True), ("plastic", False)):
        scene = load(preset)
        rec = scene.run(150)  # the plate presses, holds, rises by t = 1.5 s; 5 s in all
        error = rec["shape.rest_rms_error"]
        assert error[(rec["time"] > 0.6) & (rec["time"] < 1.0)].min() > 0.3  # squashed flat
        settled = error[rec["time"] > 4.0]
        assert (settled.max() < 0.01) if recovered else (settled.min() > 0.2), preset
    # The plastic state keeps the area (det S_p = 1) and stays within c_max of I.
    s_p = scene.state()["plastic_state"]
    assert np.abs(np.linalg.det(s_p) - 1).max() < 1e-9
    assert np.linalg.norm(s_p - np.eye(2), axis=(1, 2)).max() <= scene.p.c_max + 1e-9
    assert np.linalg.norm(s_p - np.eye(2), axis=(1, 2)).max() > 0.5 * scene.p.c_max  # it did flow


@pytest.mark.parametrize("overrides", [dict(body_size=0.4), dict(body_size=0.6, alpha=0.2, dt=1 / 600)])
def test_settled_bottom_row_sits_above_its_goal_by_the_weight_of_the_rest(overrides):
    """At rest a point off the ground stays put only if the pull cancels gravity:
    α (g - x)/dt = g_grav dt, so it hangs g_grav dt²/α below its goal. The goals' mass-weighted mean
    is the centre of mass, Σ m (g - x) = 0, so the N_b points on the ground carry the other N - N_b:
    their mean sits (N - N_b)/N_b · g_grav dt²/α *above* their goals. Two bodies (N/N_b = 8 and 12)
    and two dt; the damping is raised only to settle sooner (the rest state does not depend on it)."""
    scene = load("squash", damping=100.0, **overrides)
    scene.run(int(round(3.5 / (scene.p.dt * scene.p.substeps))))  # pressed, released at 1.5 s, settled
    p, x, g = scene.p, scene.x.to_numpy(), scene.goals()
    on_ground = x[:, 1] < p.radius + 1e-12
    n, n_b = len(x), int(on_ground.sum())
    assert n_b == round(np.sqrt(n))  # the bottom row of a square lattice, the rest in the air
    sag = p.gravity * p.dt ** 2 / p.alpha
    assert np.abs((g - x)[~on_ground, 1] / sag - 1).max() < 1e-3
    assert abs((x - g)[on_ground, 1].mean() / ((n - n_b) / n_b * sag) - 1) < 1e-3


# -- parameters -------------------------------------------------------------------------------------
@pytest.mark.parametrize("overrides,name", [
    (dict(alpha=1.5), "alpha"), (dict(alpha=-0.1), "alpha"), (dict(beta=1.01), "beta"),
    (dict(beta=-1.0), "beta"), (dict(dt=0.0), "dt"), (dict(dt=-0.01), "dt"),
    (dict(body_size=0.06), "body_size"), (dict(mode="quadratic", plasticity=True), "plasticity")])
def test_bad_parameters_are_refused(overrides, name):
    with pytest.raises(sandbox.ParamError, match=name):
        load(**overrides)


# -- determinism ------------------------------------------------------------------------------------
def test_deterministic_across_runs_and_thread_counts():
    """With body-body contacts: one thread and two threads in fresh processes, and this process."""
    overrides = dict(bodies=8, box_width=2.0)
    one_thread = state_digest(LESSON, "default", overrides, frames=15, threads=1)
    assert one_thread == state_digest(LESSON, "default", overrides, frames=15, threads=2)
    here = load(**overrides)
    here.run(15)
    assert one_thread == digest_of(here.state())


# -- energy, contacts, friction, the mouse -------------------------------------------------------------
@pytest.mark.parametrize("overrides", [dict(mode="rigid"), dict(mode="linear", beta=1.0, preserve_area=False),
                                       dict(mode="quadratic", beta=1.0)])
def test_pull_is_minus_the_gradient_of_the_elastic_energy(overrides):
    """E = Σ m α |g - x|² / (2 dt²): g is the least-squares fit of the rest shape in its family
    (rotations, affine or quadratic maps), so by the envelope theorem ∂E/∂x_i = -m α (g_i - x_i)/dt²,
    the pull of the update."""
    scene = load(bodies=1, **dict(FREE, body_size=0.15, **overrides))
    x = random_deformation(scene, np.random.default_rng(8), amount=0.2)

    def energy(positions):
        scene.set_state(positions)
        return scene.metrics()["energy.elastic"]

    scene.set_state(x)
    p = scene.p
    pull = p.mass * p.alpha / p.dt ** 2 * (scene.goals() - x)
    assert np.abs(-numerical_gradient(energy, x) - pull).max() < 1e-6 * np.abs(pull).max()


def test_penetration_metric_matches_brute_force_over_all_pairs():
    scene = load(bodies=6, box_width=2.0)
    rng = np.random.default_rng(9)
    x = rng.uniform([-1.1, -0.1], [1.1, 2.0], size=(scene.n_points, 2))  # some outside the box
    scene.set_state(x)
    r, w = scene.p.radius, scene.p.box_width / 2
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    other = scene.body_index[:, None] != scene.body_index[None]
    expected = max((2 * r - d[other]).max(), (r - x[:, 1]).max(), (np.abs(x[:, 0]) + r - w).max())
    assert scene.metrics()["penetration.max"] == pytest.approx(expected, abs=1e-12)


def test_bodies_come_to_rest_in_a_heap_without_sinking_into_each_other():
    """Eight shapes dropped into a 3 m box settle within 5 s; in the last second no point comes
    nearer than one radius to a point of another body (overlap < r) or leaves the box."""
    scene = load()
    rec = scene.run(150)
    x = scene.state()["x"]
    r, w = scene.p.radius, scene.p.box_width / 2
    assert np.all(np.abs(x[:, 0]) <= w - r + 1e-9) and np.all(x[:, 1] >= r - 1e-9)
    assert rec["penetration.max"][-30:].max() < r
    assert rec["energy.kinetic"][-1] < 0.01 * rec["energy.potential"][0]


def test_friction_stops_a_sliding_body_after_v_squared_over_two_mu_g():
    scene = load(bodies=1, layout="plate", squash=0.0, mode="rigid", alpha=0.5, walls=False, friction=0.5,
                 collisions=False)
    x = scene.state()["x"]
    scene.set_state(x, np.tile([2.0, 0.0], (len(x), 1)))
    scene.run(40)
    slid = scene.state()["x"][:, 0].mean() - x[:, 0].mean()
    assert slid == pytest.approx(2.0 ** 2 / (2 * 0.5 * scene.p.gravity), rel=0.1)
    assert np.abs(scene.state()["v"][:, 0]).max() < 0.05  # stopped


def test_a_dragged_point_lands_on_the_mouse():
    scene = load(**FREE)
    x = scene.state()["x"]
    index = scene.grab(x[7] + [0.01, 0.0])
    assert index == 7
    scene.drag(x[7] + [0.2, 0.1])
    scene.step()
    assert np.abs(scene.state()["x"][7] - (x[7] + [0.2, 0.1])).max() < 1e-12


# -- extreme cases ----------------------------------------------------------------------------------
def test_extreme_starts_stay_finite_in_the_box_and_rotations_proper():
    """Scrambled points, points collapsed onto a line or one spot, mirrored bodies; α = 1 and
    dt = 0.05 s: the guard passes every frame (finite, energy bounded), R stays a rotation."""
    scene = load("extreme")
    rec = scene.run(40)
    assert rec["rotation.max_error"].max() < 1e-12
    x = scene.state()["x"]
    r, w = scene.p.radius, scene.p.box_width / 2
    assert np.all(np.abs(x[:, 0]) <= w - r + 1e-9) and np.all(x[:, 1] >= r - 1e-9)
    assert rec["energy.total"][-1] < rec["energy.total"][0]


def test_cli_renders_a_few_frames(tmp_path):
    out = run_cli("render", LESSON, "--scene", "modes", "--frames", "3", "--out", tmp_path / "modes.gif")
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "modes.gif").stat().st_size > 0
