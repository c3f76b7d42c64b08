"""Stability limits where theory puts them, on scenes small enough for a dense eigen-solve: the exact
ω_max of M⁻¹K (K assembled here: analytically for the springs, by central differences of the fem
lesson's forces and of the balloon's forces written here again; M lumped), and each explicit
integrator run from a small random displacement at 0.97× and 1.03× its limit dt·ω_max. Below, it
runs thousands of steps unstopped and its invariant holds; above, the guard stops it and quotes the
limit. And the guard's own ω_max (a Lanczos estimate) against the exact value; for the particles' drag,
whose limit k·dt < 2 is exact, both sides of it."""
import math

import numpy as np
import pytest

import sandbox

LIMITS = {"symplectic_euler": 2.0, "verlet": 2.0, "rk4": 2.0 * math.sqrt(2.0)}


def spring_stiffness_matrix(points, springs, k_s, free):
    """K = Σ_s k_s (n nᵀ) on the rows and columns of the spring's ends (rest state), free DOFs only."""
    n = len(points)
    K = np.zeros((2 * n, 2 * n))
    for a, b in springs:
        d = points[a] - points[b]
        nn = np.outer(d, d) / (d @ d)
        for i, j, sign in ((a, a, 1), (b, b, 1), (a, b, -1), (b, a, -1)):
            K[2 * i:2 * i + 2, 2 * j:2 * j + 2] += sign * k_s * nn
    dofs = np.flatnonzero(np.repeat(free, 2))
    return K[np.ix_(dofs, dofs)], dofs


# -- springs ---------------------------------------------------------------------------------------
def small_cloth(integrator, dt=1 / 2400, **overrides):
    return sandbox.load("springs", "cloth", nx=6, ny=6, spacing=0.2, gravity=0.0, drag=0.0, ground=False, k_d=0.0,
                        integrator=integrator, dt=dt, substeps=100, **overrides)


def cloth_exact_omega():
    scene = small_cloth("symplectic_euler")
    net = scene.network
    free = np.ones(len(net.points), bool)
    free[net.pinned] = False
    K, _ = spring_stiffness_matrix(net.points, net.springs, scene.p.k_s, free)
    return math.sqrt(np.linalg.eigvalsh(K / scene.p.mass).max()), scene.omega_bound()


def displaced(scene, seed=1, scale=1e-6):
    rng = np.random.default_rng(seed)
    x = scene.network.points + rng.normal(scale=scale, size=scene.network.points.shape)
    x[scene.network.pinned] = scene.network.points[scene.network.pinned]
    scene.set_state(x, np.zeros_like(x))
    return scene


def cloth_modified_energy(scene):
    """Q = E + (dt/2) f·v (no gravity here; pinned points do not move)."""
    v = scene.state()["v"].astype(np.float64)
    return sandbox.guard.modified_energy(scene.metrics()["energy.total"], scene.forces(damping=False), v, scene.p.dt)


def test_springs_estimate_is_the_exact_omega_max_where_gershgorin_is_far_off():
    omega, bound = cloth_exact_omega()
    assert bound / omega > 1.6  # the old verdict's bound on this cloth
    scene = displaced(small_cloth("symplectic_euler"))
    assert scene.omega_max() == pytest.approx(omega, rel=1e-3)
    assert scene.omega_max() <= omega * (1 + 1e-3)  # Lanczos approaches from below


@pytest.mark.parametrize("integrator", ["symplectic_euler", "verlet", "rk4"])
def test_springs_limit_on_both_sides(integrator):
    omega, _ = cloth_exact_omega()
    limit = LIMITS[integrator]
    below = displaced(small_cloth(integrator, dt=0.97 * limit / omega))
    q0 = cloth_modified_energy(below)
    rec = below.run(20)  # 2,000 steps, not stopped
    if integrator == "symplectic_euler":  # Q is conserved (to the springs' nonlinearity), E is not
        assert cloth_modified_energy(below) == pytest.approx(q0, rel=1e-3)
        assert rec["energy.total"].max() > 5 * q0
    elif integrator == "verlet":  # E stays within 1/(1 - z²/4) of its start
        assert rec["energy.total"].max() <= q0 / (1 - (0.97 * limit) ** 2 / 4) * 1.01
    else:  # RK4 only loses energy below its limit
        assert rec["energy.total"].max() <= q0 * (1 + 1e-6)
    above = displaced(small_cloth(integrator, dt=1.03 * limit / omega))
    with pytest.raises(sandbox.InstabilityError) as caught:
        above.run(20)
    assert f"dt·ω_max = {1.03 * limit:.3g} > {limit:.3g} (Lanczos estimate)" in str(caught.value)
    assert "unstable" in str(caught.value)


# -- fem -------------------------------------------------------------------------------------------
def small_beam(dt, **overrides):
    return sandbox.load("fem", "beam", nx=6, ny=2, gravity=0.0, dt=dt, substeps=100, **overrides)


def beam_exact_omega():
    """√λ_max(M⁻¹K), K by central differences of the lesson's elastic forces at rest, M lumped."""
    scene = small_beam(1e-4)
    X, eps = scene.X.astype(np.float64), 1e-7
    free = ~scene.pinned_np
    dofs = np.flatnonzero(np.repeat(free, 2))
    K = np.zeros((2 * len(X), len(dofs)))
    for column, k in enumerate(dofs):
        forces = []
        for sign in (1, -1):
            x = X.copy()
            x.flat[k] += sign * eps
            scene.x.from_numpy(x)
            forces.append(scene.elastic_forces())
        K[:, column] = -(forces[0] - forces[1]).ravel() / (2 * eps)
    K = K[dofs]
    m = np.repeat(scene.mass_np, 2)[dofs]
    return math.sqrt(np.linalg.eigvalsh(0.5 * (K + K.T) / np.sqrt(np.outer(m, m))).max())


def displaced_beam(scene, seed=2, scale=1e-6):
    x = scene.X + np.random.default_rng(seed).normal(scale=scale, size=scene.X.shape) * ~scene.pinned_np[:, None]
    scene.x.from_numpy(x)
    scene.state_changed()
    return scene


def beam_modified_energy(scene):
    v = scene.state()["v"].astype(np.float64)
    return sandbox.guard.modified_energy(scene.metrics()["energy.total"], scene.elastic_forces(), v, scene.p.dt)


def test_fem_limit_on_both_sides():
    omega = beam_exact_omega()
    assert small_beam(1e-4).omega_max() == pytest.approx(omega, rel=1e-4)
    below = displaced_beam(small_beam(0.97 * 2 / omega))
    q0 = beam_modified_energy(below)
    rec = below.run(20)  # 2,000 steps, not stopped, while E swings far above its start
    assert rec["energy.total"].max() > 5 * rec["energy.total"][0]
    assert beam_modified_energy(below) == pytest.approx(q0, rel=1e-3)
    above = displaced_beam(small_beam(1.03 * 2 / omega))
    with pytest.raises(sandbox.InstabilityError) as caught:
        above.run(20)
    assert "unstable" in str(caught.value) and "dt·ω_max = 2.06 > 2 (Lanczos estimate" in str(caught.value)


# -- pressure --------------------------------------------------------------------------------------
def small_balloon(dt):
    return sandbox.load("pressure", "default", n_points=16, gravity=0.0, ground=False, k_d=0.0, dt=dt, substeps=100)


def balloon_forces(scene, x):
    """The shell's spring and gas forces, written here again: f_i = Σ -k_s (|d| - r) d̂ over its two
    edges, plus ½ P perp_clockwise(x_{i+1} - x_{i-1}) with P = nRT / A (shoelace)."""
    p = scene.p
    after, before = np.roll(x, -1, axis=0), np.roll(x, 1, axis=0)
    f = np.zeros_like(x)
    for other in (after, before):
        d = x - other
        length = np.linalg.norm(d, axis=1)[:, None]
        f -= p.k_s * (length - scene.rest) * d / length
    area = 0.5 * np.sum(x[:, 0] * after[:, 1] - after[:, 0] * x[:, 1])
    edge = after - before
    return f + 0.5 * p.nRT / area * np.stack([edge[:, 1], -edge[:, 0]], axis=1)


def balloon_exact_omega():
    scene = small_balloon(1e-4)
    x0, eps = scene.state()["x"].astype(np.float64), 1e-7
    K = np.zeros((x0.size, x0.size))
    for k in range(x0.size):
        plus, minus = x0.copy(), x0.copy()
        plus.flat[k] += eps
        minus.flat[k] -= eps
        K[:, k] = -(balloon_forces(scene, plus) - balloon_forces(scene, minus)).ravel() / (2 * eps)
    return math.sqrt(np.linalg.eigvalsh(0.5 * (K + K.T) / scene.p.mass).max())


def displaced_balloon(scene, seed=3, scale=1e-6):
    x = scene.state()["x"].astype(np.float64)
    scene.x.from_numpy(x + np.random.default_rng(seed).normal(scale=scale, size=x.shape))
    scene.state_changed()
    return scene


def balloon_modified_energy(scene):
    """Q = T + U + (dt/2) f·v with the stored velocity (the lesson's E_k uses the synchronised one)."""
    m, state = scene.metrics(), scene.state()
    x, v = state["x"].astype(np.float64), state["v"].astype(np.float64)
    energy = m["energy.total"] - m["energy.kinetic"] + 0.5 * scene.p.mass * np.sum(v * v)
    return sandbox.guard.modified_energy(energy, balloon_forces(scene, x), v, scene.p.dt)


def test_pressure_limit_on_both_sides():
    omega = balloon_exact_omega()
    scene = small_balloon(1.03 * 2 / omega)
    assert scene.omega_max() == pytest.approx(omega, rel=1e-4)
    z_bound, _ = scene.gershgorin(scene.rest_area)
    assert z_bound > 1.03 * 2  # the bound alone would have called the stable run below unstable
    below = displaced_balloon(small_balloon(0.97 * 2 / omega))
    q0 = balloon_modified_energy(below)
    below.run(20)  # 2,000 steps, not stopped
    assert balloon_modified_energy(below) == pytest.approx(q0, rel=1e-9)
    above = displaced_balloon(small_balloon(1.03 * 2 / omega))
    with pytest.raises(sandbox.InstabilityError) as caught:
        above.run(20)
    assert "unstable" in str(caught.value) and "dt·ω_max = 2.06 > 2 (Lanczos estimate" in str(caught.value)


# -- particles: linear drag, whose limit k·dt < 2 is exact -----------------------------------------
@pytest.mark.parametrize("integrator", ["explicit_euler", "symplectic_euler"])
def test_particles_drag_limit_on_both_sides(integrator):
    def load(factor):
        return sandbox.load("particles", "projectile", integrator=integrator, damping=1000.0, dt=factor * 2 / 1000.0,
                            substeps=100)
    below = load(0.97)
    below.run(20)  # 2,000 steps: v' = (1 - k dt) v + g dt decays to the terminal speed g/k, in sign flips
    speed = np.linalg.norm(below.state()["v"].astype(np.float64), axis=1)
    assert speed.max() <= below.p.gravity / below.p.damping * (1 + 1e-6)
    with pytest.raises(sandbox.InstabilityError) as caught:
        load(1.03).run(20)
    assert "unstable" in str(caught.value) and "damping·dt = 2.06 > 2 (exact" in str(caught.value)
