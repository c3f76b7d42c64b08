"""The pressure lesson: balloons as mass-spring shells filled with an ideal gas (f64)."""
import math

import numpy as np
import pytest
import taichi as ti

import sandbox
from helpers import numerical_gradient, run_cli, state_digest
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
            a += pressure.shoelace_term(x[j], x[(j + 1) % n])
        area[0] = a
        energy[0] = pressure.pressure_energy(nRT, a, 1.0, 1e-300)
        for j in range(n):
            f[j] = pressure.pressure_force(pressure.gas_pressure(nRT, a, 1e-300), x[(j + n - 1) % n], x[(j + 1) % n])


def ring_forces(points, nRT=3.0):
    n = len(points)
    x = ti.ndarray(vec2, n)
    x.from_numpy(np.asarray(points, dtype=np.float64))
    area, energy = ti.ndarray(float, 1), ti.ndarray(float, 1)
    f = ti.ndarray(vec2, n)
    _pressure_forces(x, area, f, energy, nRT)
    return area.to_numpy()[0], f.to_numpy(), energy.to_numpy()[0]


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
    """Σ_edges P L n = P Σ perp(e) = 0 on any closed polygon: the gas adds no momentum."""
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
        s._metrics = None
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
    s._metrics = None
    start = s.metrics()
    rec = s.run(30)
    assert rec["contact.max_depth"].max() > 0  # they did touch
    scale = s.p.mass * np.abs(v).sum()
    for axis in ("x", "y"):
        assert np.abs(rec[f"momentum.{axis}"] - start[f"momentum.{axis}"]).max() < 1e-12 * scale
