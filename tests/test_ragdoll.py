"""The ragdoll lesson: stick and angle projections, the two solvers, symmetry, collisions, presets."""
import math

import numpy as np
import pytest
import taichi as ti

import sandbox
from lessons.ragdoll import model
from lessons.ragdoll import scene as ragdoll
from helpers import run_cli, state_digest

vec2 = sandbox.vec2


@ti.kernel
def project_stick(x: ti.types.ndarray(), w: ti.types.ndarray(), d_min: float, d_max: float) -> int:
    dx1, dx2, active = ragdoll.stick_correction(x[0], x[1], w[0], w[1], d_min, d_max)
    x[0] += dx1
    x[1] += dx2
    return active


@ti.kernel
def project_angle(x: ti.types.ndarray(), w: ti.types.ndarray(), theta_min: float, theta_max: float) -> int:
    dxi, dxj, dxk, active = ragdoll.angle_correction(x[0], x[1], x[2], w[0], w[1], w[2], theta_min, theta_max)
    x[0] += dxi
    x[1] += dxj
    x[2] += dxk
    return active


@ti.kernel
def angle_of(x: ti.types.ndarray()) -> float:
    return ragdoll.chain_angle(x[0], x[1], x[2])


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
    assert project_stick(x, w, 1.0, 1.0) == 1
    x1 = x.to_numpy()
    assert np.linalg.norm(x1[1] - x1[0]) == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_allclose(m @ x1, m @ x0, atol=1e-14)
    # The lighter point moves seven times as far as the heavier one.
    moved = np.linalg.norm(x1 - x0, axis=1)
    assert moved[0] == pytest.approx(7.0 * moved[1], rel=1e-12)


def test_min_max_stick_projects_only_outside_its_interval():
    x0 = np.array([[0.0, 0.0], [0.8, 0.0]])
    x, w = vec_array(x0), float_array([1.0, 1.0])
    assert project_stick(x, w, 0.0, 1.0) == 0           # a slack rope link: untouched
    np.testing.assert_array_equal(x.to_numpy(), x0)
    assert project_stick(x, w, 0.9, 1.0) == 1           # too short for a min distance of 0.9
    assert np.linalg.norm(np.diff(x.to_numpy(), axis=0)) == pytest.approx(0.9, abs=1e-14)


def test_angle_projection_conserves_momentum_and_reaches_the_range():
    rng = np.random.default_rng(3)
    x0 = np.array([[-1.0, 0.0], [0.0, 0.0], [0.3, 0.9]]) + rng.normal(0, 0.05, (3, 2))
    m = np.array([1.0, 2.5, 0.4])
    lo, hi = math.pi - 0.3, math.pi + 0.3
    x, w = vec_array(x0), float_array(1.0 / m)
    assert not lo <= angle_of(x) <= hi
    for _ in range(20):
        project_angle(x, w, lo, hi)
        np.testing.assert_allclose(m @ x.to_numpy(), m @ x0, rtol=0, atol=1e-12)
    assert lo - 1e-9 <= angle_of(x) <= hi + 1e-9
    # Rotation-invariant constraint: angular momentum about the origin is preserved too (first order),
    # so a projection from rest turns nothing.
    assert project_angle(x, w, lo, hi) == 0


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
