"""Lesson particles: the integrators against the analytic projectile, contacts, determinism."""
import csv

import numpy as np
import pytest

import sandbox
from helpers import digest_of, state_digest
from sandbox.study import run_study

G = np.array([0.0, -9.81])


def projectile(integrator, frames=30, **overrides):
    scene = sandbox.load("particles", "projectile", integrator=integrator, **overrides)
    x0, v0, _, _ = scene.initial_conditions()
    scene.run(frames)
    return scene, x0, v0


def test_position_verlet_is_exact_on_the_projectile():
    scene, x0, v0 = projectile("verlet", frames=30)
    t = scene.time
    exact = x0 + v0 * t + 0.5 * G * t * t
    x = scene.state()["x"]
    assert np.abs(x - exact).max() <= 1e-12 * np.abs(exact).max()
    # and its velocity estimate is exact too
    assert np.abs(scene.state()["v"] - (v0 + G * t)).max() <= 1e-11


@pytest.mark.parametrize("integrator, sign", [("explicit_euler", -1.0), ("symplectic_euler", 1.0)])
def test_euler_errors_are_exactly_g_t_dt_over_two(integrator, sign):
    # Summing the steps: explicit Euler lags by g t dt/2, symplectic Euler leads by as much.
    scene, x0, v0 = projectile(integrator, frames=30)
    t, dt = scene.time, scene.p.dt
    error = scene.state()["x"] - (x0 + v0 * t + 0.5 * G * t * t)
    assert np.allclose(error[:, 0], 0.0, atol=1e-12)
    assert np.allclose(error[:, 1], sign * 0.5 * G[1] * t * dt, rtol=1e-9, atol=1e-12)


def test_study_slopes_are_one_for_euler_and_two_for_verlet(tmp_path):
    run_study("particles", str(tmp_path), quick=True, progress=lambda *a: None)
    with open(tmp_path / "particles-study.csv") as f:
        rows = list(csv.DictReader(f))
    assert {r["status"] for r in rows} == {"ok"}
    for method, order in (("explicit_euler", 1.0), ("symplectic_euler", 1.0), ("verlet", 2.0)):
        pts = np.array([(float(r["value"]), float(r["error"])) for r in rows if r["method"] == method])
        slope = np.polyfit(np.log(pts[:, 0]), np.log(pts[:, 1]), 1)[0]
        assert abs(slope - order) < 0.2, (method, slope)
        # the error falls monotonically as dt falls
        order_by_dt = pts[np.argsort(pts[:, 0])]
        assert np.all(np.diff(order_by_dt[:, 1]) > 0)
    assert (tmp_path / "particles-study.md").read_text().count("| verlet |") == len(pts)
    assert (tmp_path / "particles-study.png").stat().st_size > 1000


def drop(integrator, restitution, height=1.0, frames=90, **overrides):
    scene = sandbox.load("particles", "projectile", n_particles=1, speed=0.0, integrator=integrator,
                         ground=True, restitution=restitution, friction=0.0, radius=0.01,
                         dt=1e-4, substeps=100, height=height, **overrides)
    heights = [scene.state()["x"][0, 1]]
    for _ in range(frames):
        scene.step()
        heights.append(scene.state()["x"][0, 1])
    return np.array(heights)


@pytest.mark.parametrize("integrator", ["symplectic_euler", "verlet"])
def test_a_bounce_keeps_the_fraction_e_squared_of_the_drop_height(integrator):
    # Falling from h, the ball hits at v = sqrt(2 g h), leaves at e v, and rises to e² h.
    e, h, r = 0.7, 1.0, 0.01
    heights = drop(integrator, e, h)
    after_first_bounce = heights[np.argmin(heights[:60]):]
    apex = after_first_bounce.max() - r
    assert apex == pytest.approx(e * e * (h - r), rel=0.01)


def test_coulomb_friction_slows_a_slide_at_mu_g():
    # On the ground with no bounce (e = 0) the normal impulse per substep is m g dt, so friction
    # takes μ g dt of the sliding speed per substep: v(t) = v0 - μ g t until it stops.
    mu, v0 = 0.5, 3.0
    scene = sandbox.load("particles", "projectile", n_particles=1, speed=v0, angle=0.0, spread=0.0,
                         integrator="symplectic_euler", ground=True, restitution=0.0, friction=mu,
                         radius=0.05, height=0.05, dt=1e-3, substeps=10)
    scene.run(20)
    t = scene.time
    assert scene.state()["v"][0, 0] == pytest.approx(v0 - mu * 9.81 * t, rel=1e-3)
    scene.run(50)  # past v0/(μ g) ≈ 0.61 s it rests and stays
    assert scene.state()["v"][0, 0] == 0.0


def test_the_fountain_stays_in_its_box_and_loses_energy_to_the_bounces():
    scene = sandbox.load("particles", n_particles=500, emit_rate=1000.0)
    rec = scene.run(60)
    assert rec["particles.escaped"].max() == 0
    assert rec["particles.active"][-1] == 500
    energy = rec["energy.total"]
    assert energy[-1] < 0.8 * energy[0]
    assert np.all(np.diff(energy) <= 1e-9 * energy[0])  # Verlet with damped contacts never gains


def test_with_elastic_contacts_verlet_keeps_the_energy():
    scene = sandbox.load("particles", n_particles=200, emit_rate=0.0, restitution=1.0, friction=0.0,
                         dt=1e-4, substeps=100)
    rec = scene.run(60)
    energy = rec["energy.total"]
    assert np.abs(energy - energy[0]).max() < 2e-3 * energy[0]


def test_dragging_moves_the_grabbed_particle_to_the_mouse():
    scene = sandbox.load("particles", "projectile", gravity=0.0, speed=0.0)
    assert scene.grab((0.05, 0.0)) is not None
    scene.drag((1.0, 2.0))
    scene.step()
    x = scene.state()["x"]
    assert np.allclose(x[scene.drag_index], (1.0, 2.0))
    others = np.delete(x, scene.drag_index, axis=0)
    assert np.allclose(others, 0.0)
    scene.release()
    assert scene.grab((50.0, 50.0)) is None


def test_states_are_bit_identical_across_runs_and_thread_counts():
    args = dict(lesson="particles", scene="default", overrides={"n_particles": 3000}, frames=40)
    one = state_digest(threads=1, **args)
    assert one == state_digest(threads=2, **args)
    here = sandbox.load("particles", "default", n_particles=3000)
    here.run(40)
    assert one == digest_of(here.state())  # a third run: this process, on its own thread count
