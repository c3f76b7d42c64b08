"""Lesson springs: analytic oscillators, exact per-step energy factors, stability limits on both
sides, conservation, gradients, the implicit solve, the hard presets, bad input and determinism."""
import math

import numpy as np
import pytest

import sandbox
from helpers import numerical_gradient, run_cli, state_digests
from lessons.springs import Network

K, M = 100.0, 0.01                       # the chain preset's spring and point mass
OMEGA_ONE = math.sqrt(K * (1 / M + 1 / M))  # one spring between two equal masses


def one_spring(integrator, z, substeps=1, **overrides):
    """Two free points joined by one spring, started stretched (its normal mode), dt = z/ω."""
    return sandbox.load("springs", "chain", nx=2, pin="none", integrator=integrator, dt=z / OMEGA_ONE,
                        substeps=substeps, **overrides)


def extension_and_rate(scene):
    """(|d| - r, d|d|/dt) of the single spring of ``one_spring``."""
    s = scene.state()
    x, v = s["x"].astype(np.float64), s["v"].astype(np.float64)
    d = x[1] - x[0]
    length = np.linalg.norm(d)
    return length - 0.1, (v[1] - v[0]) @ d / length


def upward_crossing_times(t, y):
    """Times where y crosses zero from below, by linear interpolation."""
    i = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    return t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])


def measured_period(scene, frames, signal):
    t, y = [scene.time], [signal(scene)]
    for _ in range(frames):
        scene.step()
        t.append(scene.time)
        y.append(signal(scene))
    crossings = upward_crossing_times(np.array(t), np.array(y))
    assert len(crossings) >= 3
    return np.diff(crossings).mean()


# -- analytic oscillators --------------------------------------------------------------------------
def test_one_spring_period_with_verlet():
    scene = one_spring("verlet", z=0.02, substeps=4)  # frequency error z²/24; ~78 samples a period
    period = measured_period(scene, 300, lambda s: extension_and_rate(s)[0])
    assert period == pytest.approx(2 * math.pi * math.sqrt((M / 2) / K), rel=1e-3)


def test_chain_oscillates_at_its_normal_mode_frequency():
    scene = sandbox.load("springs", "chain")
    omega = scene.mode_frequency()
    assert omega == pytest.approx(2 * math.sqrt(K / M) * math.sin(math.pi / 30))
    middle = scene.n_points // 2
    rest_x = scene.network.points[middle, 0]
    period = measured_period(scene, 120, lambda s: s.state()["x"][middle, 0] - rest_x)
    assert period == pytest.approx(2 * math.pi / omega, rel=1e-3)


# -- exact per-step energy factors on one undamped spring (z = ω dt = 0.3) ------------------------
Z = 0.3


def energies_per_step(scene, steps, energy):
    values = [energy(scene)]
    for _ in range(steps):
        scene.step()
        values.append(energy(scene))
    return np.array(values)


def total(scene):
    return scene.metrics()["energy.total"]


def test_explicit_euler_multiplies_energy_by_one_plus_z_squared():
    e = energies_per_step(one_spring("explicit_euler", Z), 3, total)  # (1.09)³ < the guard's 1.5
    np.testing.assert_allclose(e[1:] / e[:-1], 1 + Z * Z, rtol=1e-9)


def test_implicit_euler_divides_energy_by_one_plus_z_squared():
    e = energies_per_step(one_spring("implicit_euler", Z, cg_tolerance=1e-14), 6, total)
    np.testing.assert_allclose(e[1:] / e[:-1], 1 / (1 + Z * Z), rtol=1e-9)


def test_symplectic_euler_conserves_its_modified_energy():
    scene = one_spring("symplectic_euler", Z)
    dt = scene.p.dt

    def modified(s):  # E_h = (v² + ω² x² - ω² dt v x)/2 in the spring's coordinates, times μ
        e, rate = extension_and_rate(s)
        return 0.5 * (M / 2) * rate ** 2 + 0.5 * K * e ** 2 - 0.5 * K * dt * rate * e

    e_h = energies_per_step(scene, 40, modified)
    np.testing.assert_allclose(e_h, e_h[0], rtol=1e-10)
    assert np.ptp(energies_per_step(one_spring("symplectic_euler", Z), 40, total)) > 1e-3 * e_h[0]  # E itself is not


def test_verlet_conserves_its_modified_energy():
    scene = one_spring("verlet", Z)

    def modified(s):  # ω² x²/2 + v²/(2 (1 - z²/4)), times μ
        e, rate = extension_and_rate(s)
        return 0.5 * K * e ** 2 + 0.5 * (M / 2) * rate ** 2 / (1 - Z * Z / 4)

    e_mod = energies_per_step(scene, 40, modified)
    np.testing.assert_allclose(e_mod, e_mod[0], rtol=1e-10)


# -- stability limits, on both sides --------------------------------------------------------------
@pytest.mark.parametrize("integrator, stable_z, unstable_z, limit", [
    ("symplectic_euler", 1.9, 2.1, "2"), ("verlet", 1.9, 2.1, "2"), ("rk4", 2.7, 2.9, "2.83")])
def test_stability_limit_on_both_sides(integrator, stable_z, unstable_z, limit):
    scene = one_spring(integrator, stable_z, substeps=100)
    e0 = total(scene)
    energy = scene.run(100)["energy.total"]  # 10,000 steps
    if integrator == "symplectic_euler":
        bound = e0 / (1 - stable_z / 2)  # E <= E_h / (1 - z/2) and E_h = E0 from rest
    else:
        bound = e0  # Verlet: E <= its modified energy = E0 from rest; RK4 loses energy
    assert energy.max() <= bound * (1 + 1e-9)
    if integrator != "rk4":  # symplectic methods keep oscillating; RK4 damps at this z (|R(i z)| < 1)
        assert energy.min() >= e0 * (1 - stable_z / 2) / (1 + stable_z / 2) * (1 - 1e-9)
    with pytest.raises(sandbox.InstabilityError) as caught:
        one_spring(integrator, unstable_z, substeps=100).run(100)
    assert f"dt·ω_max = {unstable_z:.3g} > {limit} (Lanczos estimate)" in str(caught.value)


def test_implicit_euler_is_stable_at_z_100():
    scene = one_spring("implicit_euler", 100.0, substeps=10, cg_tolerance=1e-12)
    energy = scene.run(100)["energy.total"]
    assert np.all(np.diff(energy) <= 1e-12 * energy[0])
    assert np.isfinite(scene.state()["x"]).all() and scene.stability_limit() is None


def test_stiff_cloth_stops_explicit_methods_and_not_implicit_euler():
    for integrator in ("explicit_euler", "symplectic_euler"):
        with pytest.raises(sandbox.InstabilityError) as caught:
            sandbox.load("springs", "stiff", integrator=integrator).run(10)
        message = str(caught.value)
        assert "dt·ω < 2" in message
        assert f"dt·ω_max = {sandbox.load('springs', 'stiff').dt_omega():.3g}" in message
    scene = sandbox.load("springs", "stiff", integrator="implicit_euler", nx=16, ny=16, spacing=1 / 15,
                         mass=0.008)
    assert scene.dt_omega() > 3  # past every explicit limit (the Lanczos estimate; Gershgorin says > 5)
    rec = scene.run(10)
    assert rec["constraint.max_rel_error"].max() < 0.2


# -- conservation and gradients ---------------------------------------------------------------
def free_cloth(integrator, n=8, seed=3):
    scene = sandbox.load("springs", "cloth", nx=n, ny=n, spacing=0.1, pin="none", gravity=0.0, drag=0.0,
                         ground=False, k_d=0.05, integrator=integrator, substeps=10)
    rng = np.random.default_rng(seed)
    x = scene.network.points + rng.normal(scale=0.01, size=scene.network.points.shape)
    scene.set_state(x, rng.normal(scale=0.5, size=x.shape))
    return scene


@pytest.mark.parametrize("integrator", ["symplectic_euler", "verlet", "rk4"])
def test_internal_forces_conserve_momentum(integrator):
    scene = free_cloth(integrator)
    v0 = scene.state()["v"]
    p0 = scene.p.mass * v0.sum(axis=0)
    scale = scene.p.mass * np.linalg.norm(v0, axis=1).sum()
    scene.run(20)
    p1 = np.array([scene.metrics()["momentum.x"], scene.metrics()["momentum.y"]])
    assert np.abs(p1 - p0).max() <= 1e-12 * scale


def test_force_is_minus_the_gradient_of_the_elastic_energy():
    scene = sandbox.load("springs", "cloth", nx=5, ny=5, spacing=0.1, pin="none", k_d=0.0)
    rng = np.random.default_rng(7)
    x0 = scene.network.points + rng.normal(scale=0.02, size=scene.network.points.shape)
    zero = np.zeros_like(x0)

    def elastic(x):
        scene.set_state(x, zero)
        return scene.metrics()["energy.elastic"]

    grad = numerical_gradient(elastic, x0)
    scene.set_state(x0, zero)
    force = scene.forces()
    assert np.abs(force).max() > 1.0  # the perturbation really loads the springs
    np.testing.assert_allclose(force, -grad, atol=1e-6 * np.abs(force).max())


# -- the implicit solve ---------------------------------------------------------------------------
def test_implicit_cg_meets_its_tolerance_and_warm_start_saves_iterations():
    common = dict(nx=16, ny=16, spacing=1 / 15, mass=0.008, integrator="implicit_euler", dt=1 / 240,
                  substeps=4, cg_tolerance=1e-6)
    iterations = {}
    for warm in (True, False):
        scene = sandbox.load("springs", "cloth", cg_warm_start=warm, **common)
        rec = scene.run(6)
        assert rec["cg.residual"][1:].max() <= 1e-6
        iterations[warm] = rec["cg.iterations"][1:].mean()
    assert 0 < iterations[True] < iterations[False]
    assert "matrix.blocks" in [f["name"] for f in scene.fields]
    assert "matrix.blocks" not in [f["name"] for f in sandbox.load("springs", "cloth").fields]


def test_implicit_matrix_is_mass_minus_dt_damping_minus_dt_squared_stiffness_by_central_differences():
    """A = M (1 + dt c) - dt ∂f/∂v - dt² ∂f/∂x on the free points (all springs stretched, where the
    clamped Jacobian is exact; at rest, where the damping force's ∂/∂x that Baraff & Witkin leave
    out vanishes), identity rows for the pinned ones, their columns dropped."""
    scene = sandbox.load("springs", "cloth", nx=4, ny=4, spacing=0.1, integrator="implicit_euler", dt=0.01,
                         k_d=0.3, drag=0.2)
    rng = np.random.default_rng(3)
    x0 = 1.1 * scene.network.points + rng.normal(scale=0.001, size=scene.network.points.shape)
    v0 = np.zeros_like(x0)

    def force_of(x, v):
        scene.set_state(x, v)
        return scene.forces().reshape(-1)

    n, p = len(x0), scene.p
    ddx, ddv = np.zeros((2 * n, 2 * n)), np.zeros((2 * n, 2 * n))
    for k in range(2 * n):
        step = np.zeros(2 * n)
        step[k] = 1e-6
        step = step.reshape(n, 2)
        ddx[:, k] = (force_of(x0 + step, v0) - force_of(x0 - step, v0)) / 2e-6
        ddv[:, k] = (force_of(x0, v0 + step) - force_of(x0, v0 - step)) / 2e-6
    expected = p.mass * (1 + p.dt * p.drag) * np.eye(2 * n) - p.dt * ddv - p.dt ** 2 * ddx
    held = np.repeat(np.isin(np.arange(n), scene.network.pinned), 2)
    expected[held, :], expected[:, held] = 0.0, 0.0
    expected[held, held] = 1.0
    scene.set_state(x0, v0)
    scene.assemble_system(scene.coefficients(scene.time))
    assert held.sum() == 4
    np.testing.assert_allclose(scene.matrix.to_numpy(), expected, atol=1e-7 * np.abs(expected).max())


# -- topology ----------------------------------------------------------------------------------
def test_families_that_are_off_are_not_allocated():
    n = 64
    counts = {}
    for shear, bend in ((True, True), (False, True), (False, False)):
        scene = sandbox.load("springs", "cloth", nx=n, ny=n, shear=shear, bend=bend)
        counts[shear, bend] = scene.n_springs
        rest = {f["name"]: f for f in scene.fields}["rest"]
        assert rest["shape"] == (scene.n_springs,)
    structural, diagonal, bend_count = 2 * n * (n - 1), 2 * (n - 1) ** 2, 2 * n * (n - 2)
    assert counts[False, False] == structural
    assert counts[False, True] == structural + bend_count
    assert counts[True, True] == structural + diagonal + bend_count == 23_938


# -- the hard presets -----------------------------------------------------------------------------
def test_inversion_turns_cells_inside_out_and_the_metric_counts_them():
    scene = sandbox.load("springs", "inversion")
    assert scene.metrics()["elements.inverted"] == 0
    rec = scene.run(50)
    assert rec["elements.inverted"].max() > 0
    x = scene.state()["x"].astype(np.float64)
    a, b, c, d = (x[scene.network.cells[:, k]] for k in range(4))

    def cross(p, q):
        return p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]

    area = 0.5 * (cross(a, b) + cross(b, c) + cross(c, d) + cross(d, a))
    assert scene.metrics()["elements.inverted"] == np.count_nonzero(area < 0)


def area_ratio(scene):
    return scene.cell_area_values().sum() / (scene.p.spacing ** 2 * len(scene.network.cells))


def test_structural_springs_alone_shear_flat_while_the_jelly_keeps_its_shape():
    ratios = {}
    for preset in ("jelly", "structural_only"):
        scene = sandbox.load("springs", preset)
        scene.run(50)
        ratios[preset] = area_ratio(scene)
    assert ratios["jelly"] > 0.85
    assert ratios["structural_only"] < 0.5


# -- bad input ----------------------------------------------------------------------------------
@pytest.mark.parametrize("overrides", [dict(mass=-1.0), dict(mass=0.0), dict(k_s=-5.0), dict(k_d=-0.1),
                                       dict(dt=0.0), dict(dt=-1e-3), dict(nx=1, ny=1), dict(mode=3)])
def test_bad_parameters_are_refused(overrides):
    with pytest.raises(sandbox.ParamError):
        sandbox.load("springs", "cloth", **overrides)


def test_degenerate_springs_are_refused():
    with pytest.raises(sandbox.ParamError, match="rest length"):
        sandbox.load("springs", "chain", network=Network([[0, 0], [0, 0], [1, 0]], [[0, 1], [1, 2]]))
    with pytest.raises(sandbox.ParamError, match="itself"):
        sandbox.load("springs", "chain", network=Network([[0, 0], [1, 0]], [[0, 1], [1, 1]]))
    scene = sandbox.load("springs", "chain", mode=0, network=Network([[0, 0], [0.3, 0], [0.6, 0.1]], [[0, 1], [1, 2]]))
    assert scene.n_springs == 2


@pytest.mark.parametrize("integrator", ["symplectic_euler", "implicit_euler"])
def test_coincident_points_at_run_time_give_no_nan(integrator):
    scene = sandbox.load("springs", "cloth", nx=4, ny=4, spacing=0.1, integrator=integrator)
    x = scene.network.points.copy()
    x[5] = x[6] = x[9]
    scene.set_state(x, np.zeros_like(x))
    scene.run(5)
    assert np.isfinite(scene.state()["x"]).all()


@pytest.mark.parametrize("integrator", ["symplectic_euler", "verlet", "rk4", "implicit_euler"])
def test_a_dragged_point_reaches_the_mouse_in_one_frame(integrator):
    scene = sandbox.load("springs", "cloth", nx=8, ny=8, spacing=0.1, integrator=integrator, substeps=8,
                         cg_tolerance=1e-12)
    start = scene.state()["x"][27]
    assert scene.grab(start + [0.01, 0.0]) == 27
    target = start + [0.05, -0.03]
    scene.drag(target)
    scene.step()
    np.testing.assert_allclose(scene.state()["x"][27], target, atol=1e-9)
    scene.release()
    scene.step()
    assert np.isfinite(scene.state()["x"]).all()


def test_a_pin_dragged_and_released_stays_where_the_mouse_left_it():
    scene = sandbox.load("springs", "cloth", nx=8, ny=8, spacing=0.1)
    corner = int(scene.network.pinned[0])
    target = scene.state()["x"][corner] + [-0.1, 0.05]
    assert scene.grab(scene.state()["x"][corner]) == corner
    scene.drag(target)
    scene.step()
    scene.release()
    scene.run(3)
    np.testing.assert_allclose(scene.state()["x"][corner], target, atol=1e-9)


# -- determinism and the command line --------------------------------------------------------------
def test_deterministic_across_runs_and_thread_counts():
    # The jelly's parallel spring loop and the implicit cloth, both in one fresh process a thread
    # count (two start-ups instead of four).
    runs = [("springs", "jelly", dict(serial_points=0), 5),
            ("springs", "cloth", dict(integrator="implicit_euler", nx=12, ny=12), 5)]
    one, two = state_digests(runs, threads=1), state_digests(runs, threads=2)
    for run, a, b in zip(runs, one, two):
        assert a == b, run


@pytest.mark.parametrize("integrator", ["symplectic_euler", "verlet", "rk4"])
def test_whole_frames_in_one_serial_launch_are_bit_identical_to_parallel_substeps(integrator):
    states = []
    for serial_points in (10**6, 0):
        # 7 substeps a frame: launches of 4 + 3 (Euler), 2 + 2 + 2 + 1 (Verlet) in the parallel path
        scene = sandbox.load("springs", "jelly", integrator=integrator, serial_points=serial_points, substeps=7,
                             dt=1 / 2400)
        assert scene.serial == (serial_points > 0)
        scene.run(40)
        states.append(scene.state())
    for key in ("x", "v"):
        assert np.array_equal(states[0][key], states[1][key])


def test_cli_stops_the_stiff_cloth_with_exit_3(tmp_path):
    out = run_cli("render", "springs", "--scene", "stiff", "--frames", "5", "--out", str(tmp_path / "s.gif"))
    assert out.returncode == 3, out.stderr
    assert "dt·ω" in out.stderr + out.stdout
    assert not (tmp_path / "s.gif").exists()


def test_study_measures_the_stability_limits_that_theory_predicts():
    from lessons.springs.study import largest_stable_z
    assert 1.96 < largest_stable_z("symplectic_euler", iterations=8) <= 2.0
    assert 2.79 < largest_stable_z("rk4", low=2.0, high=3.5, iterations=7) <= 2.0 * math.sqrt(2.0)
    assert largest_stable_z("explicit_euler") == 0.0


def test_the_report_hard_cases_end_as_theory_predicts():
    from sandbox.report import judge
    from lessons.springs.stability import cases
    outcomes = [judge("springs", hard) for hard in cases(quick=True)]
    assert [(o.method, o.case, o.verdict) for o in outcomes] == [(o.method, o.case, o.expect) for o in outcomes]
