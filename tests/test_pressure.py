"""The pressure lesson: balloons as mass-spring shells filled with an ideal gas (f64)."""
import math
import re

import numpy as np
import pytest
import taichi as ti

import sandbox
from helpers import digest_of, numerical_gradient, run_cli, state_digest
from lessons.pressure import formulas
from lessons.pressure import scene as pressure

vec2 = sandbox.vec2

FREE = dict(gravity=0.0, ground=False)  # a balloon alone in space


def load(preset="default", **overrides):
    return sandbox.load("pressure", preset, **overrides)


def radius_of_area(area, n_points):
    """Circumradius of the regular N-gon of this area."""
    return math.sqrt(2 * area / (n_points * math.sin(2 * math.pi / n_points)))


def balanced_radius(nRT, rest_radius, n_points, k_s):
    """The free balloon's equilibrium found independently of the lesson's closed form: bisect on
    the radial force balance at one point of the regular N-gon, 2 T sin(π/N) = P L cos(π/N) (two
    springs of tension T = k_s (L - L0) pull inwards, two half edges of gas force P L / 2 push
    along their normals, each π/N off the radius), L = 2 R sin(π/N) and P = nRT / A(R)."""
    s, c = math.sin(math.pi / n_points), math.cos(math.pi / n_points)

    def excess_pressure(r):
        tension = k_s * 2 * s * (r - rest_radius)
        area = 0.5 * n_points * r * r * math.sin(2 * math.pi / n_points)
        return nRT / area * 2 * r * s * c - 2 * tension * s

    lo, hi = rest_radius, 100 * rest_radius
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if excess_pressure(mid) > 0 else (lo, mid)
    return 0.5 * (lo + hi)


# -- geometry: the shoelace area and the pressure forces --------------------------------------------
@ti.kernel
def _pressure_forces(x: ti.types.ndarray(), area: ti.types.ndarray(), f: ti.types.ndarray(),
                     energy: ti.types.ndarray(), nRT: float):
    """The lesson's formulas on one ring: its area, the gas force on each point, the gas energy."""
    n = x.shape[0]
    for _ in range(1):
        a = 0.0
        for j in range(n):
            a += formulas.shoelace_term(x[j], x[(j + 1) % n])
        area[0] = a
        energy[0] = formulas.pressure_energy(nRT, a, 1.0, 1e-300)
        for j in range(n):
            f[j] = formulas.pressure_force(formulas.gas_pressure(nRT, a, 1e-300), x[(j + n - 1) % n], x[(j + 1) % n])


def ring_forces(points, nRT=3.0):
    n = len(points)
    x = ti.ndarray(vec2, n)
    x.from_numpy(np.asarray(points, dtype=np.float64))
    area, energy = ti.ndarray(float, 1), ti.ndarray(float, 1)
    f = ti.ndarray(vec2, n)
    _pressure_forces(x, area, f, energy, nRT)
    return area.to_numpy()[0], f.to_numpy(), energy.to_numpy()[0]


def inside_polygon(points, ring):
    """Even-odd test of each point against the closed polygon ``ring`` (NumPy, brute force)."""
    a, b = ring, np.roll(ring, -1, axis=0)
    px, py = points[:, None, 0], points[:, None, 1]
    straddles = (a[:, 1] > py) != (b[:, 1] > py)
    cross_x = a[:, 0] + (py - a[:, 1]) * (b[:, 0] - a[:, 0]) / np.where(b[:, 1] == a[:, 1], 1.0, b[:, 1] - a[:, 1])
    return (straddles & (cross_x > px)).sum(axis=1) % 2 == 1


def random_star_polygon(rng, n):
    angle = np.sort(rng.uniform(0, 2 * np.pi, n))
    r = rng.uniform(0.3, 1.5, n)
    return np.stack([r * np.cos(angle), r * np.sin(angle)], axis=1) + rng.normal(size=2)


@pytest.mark.parametrize("n", [3, 4, 7, 64])
def test_shoelace_area_of_regular_polygons_and_sign_under_reflection(n):
    r = 0.7
    angle = 2 * np.pi * np.arange(n) / n + 0.3
    ring = r * np.stack([np.cos(angle), np.sin(angle)], axis=1) + [2.0, -1.0]
    area, _, _ = ring_forces(ring)
    assert area == pytest.approx(0.5 * n * r * r * math.sin(2 * math.pi / n), rel=1e-13)
    mirrored, _, _ = ring_forces(ring * [-1.0, 1.0])
    assert mirrored == pytest.approx(-area, rel=1e-13)


def test_pressure_forces_of_random_polygons_sum_to_zero():
    """Σ_edges P L n = P Σ perp_clockwise(e) = 0 on any closed polygon: the gas adds no momentum."""
    rng = np.random.default_rng(1)
    for n in (3, 5, 17, 100):
        points = random_star_polygon(rng, n)
        _, f, _ = ring_forces(points)
        scale = np.abs(f).sum()
        assert scale > 0
        assert np.abs(f.sum(axis=0)).max() < 1e-13 * scale


def test_pressure_force_is_minus_gradient_of_gas_energy():
    """f_i = -∇_i E with E = -nRT ln A, by central differences on a random polygon."""
    rng = np.random.default_rng(2)
    points = random_star_polygon(rng, 9)
    _, f, _ = ring_forces(points, nRT=2.5)
    grad = numerical_gradient(lambda x: ring_forces(x, nRT=2.5)[2], points)
    assert np.abs(f + grad).max() < 1e-7 * np.abs(f).max()


def test_all_shell_forces_are_minus_gradient_of_total_energy():
    """The assembled force of a whole scene (springs, bend springs, gas, gravity, the ground)
    with v = 0 and no damping is -∇(E_p + E_elastic + E_gas): read off one step as f = m v'/dt."""
    s = load(n_points=12, k_bend=50.0, k_d=0.0, contact_damping=0.0, drop_height=0.2, substeps=1)
    rng = np.random.default_rng(3)
    x0 = s.initial_conditions()[0] + rng.normal(scale=0.02, size=(12, 2))
    assert (x0[:, 1] < 0).any(), "some points should touch the ground"
    zero = np.zeros_like(x0)

    def energy(x):
        s.x.from_numpy(x)
        s.v.from_numpy(zero)
        s.state_changed(rebase_energy=False)
        m = s.metrics()
        return m["energy.potential"] + m["energy.elastic"] + m["energy.pressure"]

    grad = numerical_gradient(energy, x0)
    s.x.from_numpy(x0)
    s.v.from_numpy(zero)
    s.advance()  # one substep
    force = s.p.mass * s.v.to_numpy() / s.p.dt
    assert np.abs(force + grad).max() < 1e-6 * np.abs(force).max()


# -- the free balloon -------------------------------------------------------------------------------
_settled = {}


def settled_radius(nRT):
    """Mean radius (from the area) of a damped free balloon started at its rest radius, after 2 s."""
    if nRT not in _settled:
        s = load(nRT=nRT, start_inflated=False, k_d=2.0, **FREE)
        s.run(120)
        _settled[nRT] = (radius_of_area(s.area.to_numpy()[0], s.p.n_points), s)
    return _settled[nRT]


@pytest.mark.parametrize("nRT", [5.0, 10.0])
def test_free_balloon_settles_to_equilibrium_radius(nRT):
    radius, s = settled_radius(nRT)
    p = s.p
    expected = balanced_radius(nRT, p.radius, p.n_points, p.k_s)
    assert expected > 1.05 * p.radius  # the gas stretches the shell noticeably
    assert radius == pytest.approx(expected, rel=0.01)
    assert pressure.equilibrium_radius(nRT, p.radius, p.n_points, p.k_s) == pytest.approx(expected, rel=1e-12)
    assert s.metrics()["area.rel_error"] < 0.01


def test_doubling_gas_grows_area_as_predicted():
    (r1, s), (r2, _) = settled_radius(5.0), settled_radius(10.0)
    p = s.p
    predicted = (balanced_radius(10.0, p.radius, p.n_points, p.k_s)
                 / balanced_radius(5.0, p.radius, p.n_points, p.k_s)) ** 2
    assert 1.1 < predicted < 2.0  # the springs resist: less than Boyle's doubling of the area
    assert (r2 / r1) ** 2 == pytest.approx(predicted, rel=0.01)


def test_changing_the_gas_while_running_moves_the_equilibrium():
    """nRT is interactive: the scene reads it every frame, and area.rel_error measures against the
    equilibrium of the gas as it is now."""
    s = load(k_d=2.0, **FREE)  # starts at the equilibrium of 5 J
    assert s.metrics()["area.rel_error"] < 1e-12
    s.set_param("nRT", 10.0)
    assert s.metrics()["area.rel_error"] > 0.1
    s.run(120)
    assert s.metrics()["area.rel_error"] < 0.01


def test_energy_conserved_without_damping():
    """A breathing balloon (started at its rest radius) falling freely for 10 s, no damping:
    kinetic + elastic + gas + potential stays within 1% of its start."""
    s = load(start_inflated=False, k_d=0.0, ground=False, substeps=60)
    rec = s.run(200)
    assert rec["time"][-1] == pytest.approx(10.0)
    e = rec["energy.total"]
    assert rec["energy.elastic"].max() > 0.3 * abs(e[0])  # it does breathe
    assert np.abs(e - e[0]).max() < 0.01 * abs(e[0])


def test_momentum_conserved_in_balloon_collisions_without_gravity():
    """Two balloons thrown at each other collide (contacts with friction and damping): every
    contact force has its reaction on the edge it presses, so Σ m v stays put."""
    s = load(n_balloons=2, friction=0.5, contact_damping=0.5, **FREE)
    v = np.zeros((2 * s.p.n_points, 2))
    v[: s.p.n_points] = [2.0, 0.3]
    v[s.p.n_points:] = [-1.0, -0.5]
    s.v.from_numpy(v)
    s.state_changed(rebase_energy=False)
    start = s.metrics()
    rec = s.run(30)
    assert rec["contact.max_depth"].max() > 0  # they did touch
    scale = s.p.mass * np.abs(v).sum()
    for axis in ("x", "y"):
        assert np.abs(rec[f"momentum.{axis}"] - start[f"momentum.{axis}"]).max() < 1e-12 * scale


@pytest.mark.parametrize("friction", [0.0, 0.4])
def test_a_sliding_balloon_keeps_its_momentum_without_friction_and_rolls_at_half_speed_with(friction):
    """A balloon resting on the ground is pushed sideways at v0 = 1 m/s. Without friction the ground
    pushes only vertically: Σ m v_x stays put. With friction the slip turns into rolling; all the
    mass is on the shell, a hoop (I = M R²), so angular momentum about the contact point gives
    M v0 R = M v R + I v / R: it rolls on at v0 / 2."""
    s = load(friction=friction, drop_height=0.279)
    s.run(60)  # settle on the ground
    s.v.from_numpy(s.v.to_numpy() + [1.0, 0.0])
    s.state_changed(rebase_energy=False)
    rec = s.run(60)
    ratio = rec["momentum.x"] / rec["momentum.x"][0]
    if friction == 0.0:
        assert np.abs(ratio - 1).max() < 1e-12
    else:
        assert ratio[-30:].mean() == pytest.approx(0.5, abs=0.05)
        x, v = s.state()["x"], s.state()["v"]
        r, u = x - x.mean(axis=0), v - v.mean(axis=0)
        spin = np.mean((r[:, 0] * u[:, 1] - r[:, 1] * u[:, 0]) / (r * r).sum(axis=1))
        assert -spin * np.linalg.norm(r, axis=1).mean() / v[:, 0].mean() == pytest.approx(1.0, abs=0.2)


# -- the hard cases ---------------------------------------------------------------------------------
def test_crush_keeps_area_positive_and_forces_finite():
    """The plates close to a zero gap and stay: the gas pressure P = nRT/A rises as the area falls
    and holds them off; the area stays well above the floor of the pressure formula."""
    s = load("crush")
    rec = s.run(100)  # closing takes 0.95 s, then 0.7 s closed
    gap, _ = s.plate_schedule(s.time)
    assert gap == 0.0
    for name in rec.names:
        assert np.isfinite(rec[name]).all(), name
    assert rec["area.min"].min() > 100 * pressure.AREA_FLOOR * s.rest_area
    assert rec["area.min"][-1] < 0.1 * rec["area.min"][0]  # it is crushed
    assert rec["shell.self_intersections"].max() == 0
    assert np.isfinite(s.state()["x"]).all()


def test_pile_settles_without_a_balloon_inside_another():
    """Judged once the pile has settled: stepped until its kinetic energy is below 0.1% of its
    weight times the box's width (the top row lands after 0.9 s; still moving at 2 s)."""
    s = load("pile")
    settled = 1e-3 * s.p.n_balloons * s.p.n_points * s.p.mass * s.p.gravity * s.p.box_width
    rec = s.run(120)
    overflow = rec["contact.overflow"].max()
    while s.metrics()["energy.kinetic"] > settled and s.frame < 300:
        s.step()
        overflow = max(overflow, s.metrics()["contact.overflow"])
    assert s.metrics()["energy.kinetic"] <= settled, f"not settled after {s.time:.2f} s"
    assert overflow == 0
    final = s.metrics()
    x = s.state()["x"].astype(np.float64).reshape(s.p.n_balloons, s.p.n_points, 2)
    centres = x.mean(axis=1)
    for b in range(s.p.n_balloons):
        others = np.delete(np.arange(s.p.n_balloons), b)
        assert not inside_polygon(centres[others], x[b]).any()
    radius = s.start_radius(s.p)
    assert final["contact.max_depth"] < 0.05 * radius
    assert final["shell.self_intersections"] == 0
    half = s.p.box_width / 2
    assert (np.abs(x[..., 0]) < half + 0.05 * radius).all() and (x[..., 1] > -0.05 * radius).all()


def test_hard_is_stopped_by_the_guard_beyond_the_limit_and_stable_below():
    """dt·ω against symplectic Euler's bound √(4 - 2γdt): 2.5 beyond it, the guard stops the run
    quoting the limit; at 1.67 (dt = 1/6000 s) the same stiff balloon bounces stably."""
    with pytest.raises(sandbox.InstabilityError) as caught:
        load("hard").run(20)
    assert "dt·ω_max = 2.23 > 1.95 (Lanczos estimate" in str(caught.value)
    s = load("hard", dt=1 / 6000, substeps=100)
    assert s.stability_limit().holds
    rec = s.run(45)  # past the landing at 0.5 s
    assert rec["energy.potential"].min() < rec["energy.potential"][0] - 1.0  # it fell onto the ground
    assert rec["energy.total"].max() <= rec["energy.total"][0] + 1e-3 * s.energy_scale()


def test_a_shell_slammed_inside_out_is_stopped_and_the_message_names_the_pressure_it_was_under():
    """At 12 m/s the plates turn the crushed balloon inside out; A falls to the floor, P = nRT/A
    soars. The limit quoted must use that P (the smallest area of the run), not the starting one."""
    s = load("crush", plate_speed=12.0)
    assert s.stability_limit().holds  # at the start the step is well inside the limit
    with pytest.raises(sandbox.InstabilityError) as caught:
        s.run(30)
    z, bound = (float(v) for v in re.search(r"dt·ω = ([\d.e+]+) > ([\d.]+)", str(caught.value)).groups())
    assert z > 10 * bound
    assert s.smallest_area < 0.01 * s.rest_area


@pytest.mark.parametrize("bad", [dict(n_points=2), dict(nRT=-1.0), dict(k_s=-5.0), dict(k_s=0.0),
                                 dict(k_d=-1.0), dict(k_bend=-1.0), dict(k_contact=-1.0),
                                 dict(dt=0.0), dict(dt=-1e-3), dict(mass=0.0),
                                 dict(k_bend=10.0, n_points=4), dict(plates=True, plate_gap=1.0),
                                 dict(walls=True, box_width=0.3)])
def test_bad_parameters_are_refused(bad):
    with pytest.raises(sandbox.ParamError) as caught:
        load(**bad)
    assert list(bad)[-1] in str(caught.value)


def test_deterministic_across_runs_and_threads():
    overrides = dict(n_balloons=6, drop_height=0.4)
    here = load("pile", **overrides)
    assert here.run(30)["contact.max_depth"].max() > 0  # contacts are exercised
    args = ("pressure", "pile", overrides, 30)
    one = state_digest(*args, threads=1)
    assert state_digest(*args, threads=2) == one
    assert digest_of(here.state()) == one  # a third run: this process, on its own thread count


# -- the other presets, the mouse, allocation and the command line --------------------------------
def test_cell_is_squeezed_and_recovers_its_round_shape():
    s = load("cell")
    rec = s.run(240)
    closed = np.array([s.plate_schedule(t)[0] == s.p.plate_gap for t in rec["time"]])
    assert closed.sum() > 20
    assert rec["area.rel_error"][closed].min() > 0.2
    assert rec["area.rel_error"][-1] < 0.01
    assert rec["shell.self_intersections"].max() == 0
    x = s.state()["x"]
    r = np.linalg.norm(x - x.mean(axis=0), axis=1)
    assert r.max() < 1.05 * r.min()


@pytest.mark.parametrize("ramp", [dict(), dict(inflate_from=3.0, nRT=4.0)], ids=["inflate", "deflate"])
def test_gas_ramp_keeps_the_balloon_at_the_equilibrium_of_the_current_gas(ramp):
    """nRT ramps over 3 s (up from 2% to 12 J, or down from 12 to 4 J), slowly against the
    breathing period: the free balloon follows A_eq(nRT(t)) the whole way and ends
    (R_eq(nRT) / R_eq(nRT(0)))² times its starting area."""
    s = load("inflate", **FREE, **ramp)
    rec = s.run(200)
    p = s.p
    assert s.gas_amount(0.0) == pytest.approx(p.inflate_from * p.nRT)
    assert rec["area.rel_error"].max() < 0.005
    grown = (balanced_radius(p.nRT, p.radius, p.n_points, p.k_s) / s.start_radius(p)) ** 2
    assert abs(grown - 1) > 0.2
    assert rec["area.min"][-1] / rec["area.min"][0] == pytest.approx(grown, rel=0.005)


def test_mouse_drags_a_point_to_the_cursor():
    s = load(**FREE)
    grabbed = s.grab(s.positions()[0] + [0.01, 0.0])
    assert grabbed == 0
    target = s.positions()[0] + [0.4, 0.2]
    s.drag(target)
    s.run(60)
    assert np.linalg.norm(s.positions()[0] - target) < 0.02
    s.release()
    assert s.drag_index == -1
    s.run(30)  # the guard measures from the release: the mouse's work is no instability


def test_a_lone_balloon_allocates_no_contact_arrays():
    lone = {f["name"] for f in load().fields}
    assert "contact_edge" not in lone and "neighbours" not in lone
    assert {"contact_edge", "neighbours"} <= {f["name"] for f in load(n_balloons=2).fields}


def test_cli_renders_and_refuses_bad_parameters(tmp_path):
    out = tmp_path / "balloon.gif"
    done = run_cli("render", "pressure", "--frames", "3", "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert out.stat().st_size > 0
    refused = run_cli("render", "pressure", "--set", "n_points=2", "--out", str(tmp_path / "no.gif"))
    assert refused.returncode == 2
    assert "n_points" in refused.stderr + refused.stdout
    assert not (tmp_path / "no.gif").exists()
