"""The fem lesson: materials (rest state, invariance, P = ∂Ψ/∂F, linearisation), forces = −∇E,
energy behaviour of the integrators, inversion recovery, the stability limit, the cantilever against
Euler–Bernoulli theory, parameter checks and determinism."""
import numpy as np
import pytest
import taichi as ti

import sandbox
from helpers import numerical_gradient, run_cli, state_digests

from lessons.fem import materials as mat
from lessons.fem.scene import lame

MU, LAM = 1.3, 2.1
NONLINEAR = ("corotated", "stvk", "neo_hookean")


def rotation(theta):
    return np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])


def evaluate(material, F, dF=None):
    """Ψ, P, dP and the definite dP of ``material`` at a batch of F (along dF)."""
    F = np.asarray(F, np.float64)
    dF = np.zeros_like(F) if dF is None else np.asarray(dF, np.float64)
    n = len(F)
    arrays = [ti.ndarray(sandbox.mat2, n) for _ in range(5)]
    psi = ti.ndarray(float, n)
    arrays[0].from_numpy(F)
    arrays[1].from_numpy(dF)
    mat.evaluate(arrays[0], arrays[1], psi, arrays[2], arrays[3], arrays[4], mat.MATERIALS.index(material), MU, LAM)
    return psi.to_numpy(), arrays[2].to_numpy(), arrays[3].to_numpy(), arrays[4].to_numpy()


def random_F(n, seed=0, spread=0.3):
    rng = np.random.default_rng(seed)
    return np.eye(2) + spread * rng.standard_normal((n, 2, 2))


# -- materials ----------------------------------------------------------------------------------
@pytest.mark.parametrize("material", mat.MATERIALS)
def test_rest_state_has_no_stress_and_no_energy(material):
    psi, P, _, _ = evaluate(material, np.eye(2)[None])
    assert psi[0] == pytest.approx(0.0, abs=1e-14)
    assert np.abs(P).max() < 1e-14


@pytest.mark.parametrize("material", NONLINEAR)
def test_energy_is_rotation_invariant(material):
    F = random_F(50, seed=1)
    R = np.stack([rotation(t) for t in np.random.default_rng(2).uniform(0, 2 * np.pi, 50)])
    psi, P, _, _ = evaluate(material, F)
    psi_r, P_r, _, _ = evaluate(material, R @ F)
    assert np.allclose(psi_r, psi, rtol=1e-12, atol=1e-12)
    assert np.allclose(P_r, R @ P, atol=1e-11)  # and the stress rotates with the body


def test_linear_elasticity_is_not_rotation_invariant():
    psi, _, _, _ = evaluate("linear", rotation(0.5)[None])
    assert psi[0] > 0.01  # a rigid rotation costs energy: why linear elasticity fails at large rotations


@pytest.mark.parametrize("material", mat.MATERIALS)
def test_stress_is_the_energy_gradient(material):
    F = random_F(12, seed=3)
    F[0] = np.diag([1.1, 0.15])            # strongly compressed: neo-Hookean's extended branch
    F[1] = np.diag([1.1, -0.3]) @ rotation(0.4)  # inverted
    _, P, _, _ = evaluate(material, F)
    for k in range(len(F)):
        numeric = numerical_gradient(lambda G: evaluate(material, G[None])[0][0], F[k], eps=1e-6)
        assert np.allclose(P[k], numeric, atol=1e-7 * (1 + np.abs(P[k]).max())), (k, P[k], numeric)


@pytest.mark.parametrize("material", mat.MATERIALS)
def test_stress_differential_is_the_derivative_of_the_stress(material):
    F, dF = random_F(20, seed=4), np.random.default_rng(5).standard_normal((20, 2, 2))
    _, _, dP, _ = evaluate(material, F, dF)
    h = 1e-6
    numeric = (evaluate(material, F + h * dF)[1] - evaluate(material, F - h * dF)[1]) / (2 * h)
    assert np.allclose(dP, numeric, atol=1e-6)


@pytest.mark.parametrize("material", mat.MATERIALS)
def test_linearisation_at_rest_is_linear_elasticity(material):
    dF = np.random.default_rng(6).standard_normal((10, 2, 2))
    I = np.tile(np.eye(2), (10, 1, 1))
    _, _, dP, _ = evaluate(material, I, dF)
    tr = np.trace(dF, axis1=1, axis2=2)[:, None, None]
    assert np.allclose(dP, MU * (dF + dF.transpose(0, 2, 1)) + LAM * tr * np.eye(2), atol=1e-12)
    # and the energy agrees to second order: Ψ(I + h dF) = Ψ_lin(I + h dF) + O(h³)
    h = 1e-4
    psi, _, _, _ = evaluate(material, I + h * dF)
    psi_lin, _, _, _ = evaluate("linear", I + h * dF)
    assert np.allclose(psi, psi_lin, rtol=1e-3, atol=0)


def hessians(material, F):
    """∂P/∂F as 4×4 matrices (exact, definite) at each F, column k the response to unit dF_k."""
    n = len(F)
    exact, definite = np.zeros((n, 4, 4)), np.zeros((n, 4, 4))
    for k in range(4):
        unit = np.zeros((n, 4))
        unit[:, k] = 1
        _, _, dP, dD = evaluate(material, F, unit.reshape(n, 2, 2))
        exact[:, :, k], definite[:, :, k] = dP.reshape(n, 4), dD.reshape(n, 4)
    return exact, definite


@pytest.mark.parametrize("material", NONLINEAR)
def test_definite_stiffness_is_definite_and_exact_where_the_exact_one_is(material):
    F = random_F(300, seed=7, spread=0.6)  # includes compressed and inverted F
    exact, definite = hessians(material, F)
    assert np.abs(definite - definite.transpose(0, 2, 1)).max() < 1e-9
    assert np.linalg.eigvalsh(definite).min() > -1e-9
    assert np.linalg.eigvalsh(exact).min() < -0.1  # the projection had something to do
    psd = np.linalg.eigvalsh(exact).min(axis=1) > 1e-9
    assert psd.sum() > 20
    assert np.allclose(definite[psd], exact[psd], atol=1e-9)


def test_neo_hookean_energy_stays_defined_and_pushes_back_past_zero_area():
    J = np.array([0.5, 0.2, 0.05, 0.0, -0.3])
    F = np.stack([np.diag([1.0, j]) for j in J])
    psi, P, _, _ = evaluate("neo_hookean", F)
    assert np.all(np.isfinite(psi)) and np.all(np.isfinite(P))
    assert np.all(np.diff(psi) > 0)      # the energy keeps rising as the triangle flattens and inverts
    assert np.all(P[:, 1, 1] < 0)        # and the stress pushes it back open


def test_lame_parameters():
    mu, lam = lame(1e6, 0.25)
    assert mu == pytest.approx(4e5) and lam == pytest.approx(4e5)


# -- the mesh and its forces --------------------------------------------------------------------
@pytest.mark.parametrize("material", mat.MATERIALS)
def test_forces_are_minus_the_energy_gradient_and_sum_to_zero(material):
    scene = sandbox.load("fem", "default", mesh="blob", cell=0.35, pin="none", material=material)
    rng = np.random.default_rng(8)
    x = scene.X + 0.08 * rng.standard_normal(scene.X.shape)
    x = x @ rotation(0.3).T

    def energy(y):
        scene.x.from_numpy(y)
        scene.state_changed(rebase_energy=False)
        return scene.measure()["energy.elastic"]

    scene.x.from_numpy(x)
    forces = scene.elastic_forces()
    numeric = -numerical_gradient(energy, x, eps=1e-7)
    assert np.abs(forces).max() > 1e3
    assert np.allclose(forces, numeric, atol=1e-5 * np.abs(forces).max())
    assert np.abs(forces.sum(axis=0)).max() < 1e-9 * np.abs(forces).max()


@pytest.mark.parametrize("material", mat.MATERIALS)
def test_symplectic_euler_conserves_momentum_and_angular_momentum_only_of_invariant_materials(material):
    # A free, deformed, spinning blob: the forces sum to zero, and their torque is zero exactly when
    # Ψ(R F) = Ψ(F); symplectic Euler then keeps Σ m v and Σ m x × v to round-off.
    scene = sandbox.load("fem", "default", mesh="blob", cell=0.2, pin="none", gravity=0.0, material=material,
                         youngs=1e5, dt=1e-3, substeps=10)
    rng = np.random.default_rng(9)
    centre = scene.X.mean(axis=0)
    r = scene.X - centre
    scene.x.from_numpy(centre + 1.1 * r @ rotation(0.2).T)
    scene.v.from_numpy(3.0 * np.stack([-r[:, 1], r[:, 0]], axis=1) + 0.1 * rng.standard_normal(r.shape))
    m = scene.mass_np

    def momenta():
        x, v = scene.state()["x"], scene.state()["v"]
        return m @ v, float(m @ (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]))

    p0, L0 = momenta()
    for _ in range(20):  # the integrator alone: the guard's reference energy predates the state set here
        scene.advance()
    p1, L1 = momenta()
    assert np.abs(p1 - p0).max() < 1e-11 * np.abs(m).sum()
    if material == "linear":
        assert abs(L1 - L0) > 1e-3 * abs(L0)  # a rotation costs energy, so the forces have a torque
    else:
        assert abs(L1 - L0) < 1e-11 * abs(L0)


def test_meshes_cover_their_shapes():
    disc = sandbox.load("fem", "drop")
    assert disc.rest_area_np.sum() == pytest.approx(np.pi * 0.3 ** 2, rel=0.02)
    beam = sandbox.load("fem", "beam")
    assert beam.rest_area_np.sum() == pytest.approx(2.0 * 0.5, rel=1e-12)
    assert len(beam.triangles) == 2 * 16 * 4
    blob = sandbox.load("fem", "default", mesh="blob", outline="0,0; 1,0; 1,1; 0,1", cell=0.1, pin="none")
    assert blob.rest_area_np.sum() == pytest.approx(1.0, rel=1e-9)
    assert np.all(blob.rest_area_np > 0)


# -- integrators ----------------------------------------------------------------------------------
def test_symplectic_euler_keeps_energy_bounded_and_implicit_euler_decays_it():
    rec = sandbox.load("fem", "beam", nx=8, ny=2).run(90)
    total, elastic = rec["energy.total"], rec["energy.elastic"]
    swing = elastic.max()  # the energy that sloshes between kinetic, potential and elastic
    assert swing > 100
    assert np.abs(total - total[0]).max() < 0.01 * swing
    half = len(total) // 2
    assert np.abs(total[half:] - total[0]).max() < 2 * np.abs(total[:half] - total[0]).max() + 1e-9 * swing
    rec = sandbox.load("fem", "beam", nx=8, ny=2, integrator="implicit_euler", dt=1 / 60, substeps=1,
                       tolerance=1e-8).run(90)
    total = rec["energy.total"]
    assert np.all(np.diff(total) < 1e-6 * swing)
    # For a linear oscillator under a constant load the energy above equilibrium is a quarter of
    # the elastic swing; in these 1.5 s implicit Euler has taken more than 40 % of it.
    assert total[-1] < total[0] - 0.1 * swing


def test_implicit_matrix_is_mass_minus_dt_squared_stiffness_by_central_differences():
    """A = M (1 + c dt) - dt² ∂f/∂x (linear elasticity: the definite ∂P/∂F is exact), assembled
    from the triangles' blocks; identity rows for the pinned vertices, their columns dropped."""
    scene = sandbox.load("fem", "beam", nx=3, ny=2, material="linear", integrator="implicit_euler", dt=1e-3,
                         damping=0.5)
    rng = np.random.default_rng(4)
    x0 = scene.X + 0.01 * rng.standard_normal(scene.X.shape)
    n, p = len(x0), scene.p

    def force_of(x):
        scene.x.from_numpy(x)
        return scene.elastic_forces().reshape(-1)

    ddx = np.zeros((2 * n, 2 * n))
    for k in range(2 * n):
        step = np.zeros(2 * n)
        step[k] = 1e-6
        ddx[:, k] = (force_of(x0 + step.reshape(n, 2)) - force_of(x0 - step.reshape(n, 2))) / 2e-6
    expected = np.repeat(scene.mass_np, 2) * (1 + p.damping * p.dt) * np.eye(2 * n) - p.dt ** 2 * ddx
    held = np.repeat(scene.pinned_np, 2)
    expected[held, :], expected[:, held] = 0.0, 0.0
    expected[held, held] = 1.0
    scene.x.from_numpy(x0)
    scene.assemble_system()
    assert 0 < held.sum() < 2 * n
    np.testing.assert_allclose(scene.matrix.to_numpy(), expected, atol=1e-7 * np.abs(expected).max())


def test_implicit_euler_is_stable_where_symplectic_euler_is_not():
    with pytest.raises(sandbox.InstabilityError) as err:
        sandbox.load("fem", "stiff", nx=8, ny=2).run(30)
    assert "dt·ω_max" in str(err.value) and err.value.limit
    scene = sandbox.load("fem", "stiff", nx=8, ny=2, integrator="implicit_euler", dt=1 / 60, substeps=1)
    rec = scene.run(30)
    assert np.all(np.isfinite(rec["energy.total"]))
    assert rec["energy.total"].max() <= rec["energy.total"][0] + 1e-6
    # E 1000× stiffer: the static sag is 1000× smaller, δ ≈ 1.5 ρ g L⁴ / (E H²) = 0.47 mm
    assert 0.0 < rec["tip.deflection"][-1] < 1e-3


def test_the_stability_limit_is_where_theory_puts_it():
    scene = sandbox.load("fem", "beam", nx=6, ny=2)
    # Brute force: the largest eigenvalue of M⁻¹ K of the free vertices, from the assembled matrix.
    from lessons.fem.model import linear_stiffness_product
    mu, lam = lame(scene.p.youngs, scene.p.poisson)
    free = np.flatnonzero(~scene.pinned_np)
    n = len(scene.X)
    K = np.zeros((2 * n, 2 * n))
    for k in range(2 * n):
        u = np.zeros(2 * n)
        u[k] = 1.0
        K[:, k] = -linear_stiffness_product(u.reshape(n, 2), scene.triangles, scene.grads,
                                            scene.rest_area_np, mu, lam).reshape(-1)
    dofs = np.stack([2 * free, 2 * free + 1], axis=1).reshape(-1)
    m = np.repeat(scene.mass_np, 2)[dofs]
    omega = np.sqrt(np.linalg.eigvalsh(K[np.ix_(dofs, dofs)] / np.sqrt(np.outer(m, m))).max())
    assert scene.omega_max() == pytest.approx(omega, rel=1e-3)
    limit = 2 / omega
    rec = sandbox.load("fem", "beam", nx=6, ny=2, dt=0.95 * limit, substeps=20).run(20)
    assert np.all(np.isfinite(rec["energy.total"]))
    with pytest.raises(sandbox.InstabilityError) as err:
        sandbox.load("fem", "beam", nx=6, ny=2, dt=1.05 * limit, substeps=20).run(20)
    assert "dt·ω_max = 2.1 > 2" in err.value.limit


def test_cantilever_converges_to_euler_bernoulli_under_refinement():
    from lessons.fem.study import cantilever, deflection_error
    errors = []
    for cells_across in (1, 2, 4, 8):
        scene = sandbox.load("fem", "beam", **cantilever(cells_across, "corotated"))
        scene.run(2)
        errors.append(deflection_error(scene))
    # Linear triangles lock in bending: 75 % too stiff with one cell across; once the mesh
    # resolves the bending the error falls about 4× per halving of the cell size.
    assert all(fine < coarse for coarse, fine in zip(errors, errors[1:])), errors
    assert errors[-1] < errors[-2] / 3 < errors[-3] / 6
    assert errors[-1] < 0.05


def test_crushed_triangles_invert_and_all_recover():
    rec = sandbox.load("fem", "crush").run(60)
    inverted = rec["elements.inverted"]
    assert inverted.max() >= 4
    assert inverted[-1] == 0
    for name in rec.names:
        assert np.all(np.isfinite(rec[name]))
    assert abs(rec["area.rel_error"][-1]) < 0.1


def test_incompressible_disc_keeps_its_area():
    rec = sandbox.load("fem", "incompressible").run(20)
    squash = sandbox.load("fem", "drop").run(40)
    assert np.abs(rec["area.rel_error"]).max() < 0.01
    assert np.abs(squash["area.rel_error"]).max() > 2 * np.abs(rec["area.rel_error"]).max()


def test_contacts_hold_the_body_above_ground_and_obstacle():
    scene = sandbox.load("fem", "drop", obstacle=True, obstacle_x=0.0, obstacle_y=0.3, obstacle_radius=0.1,
                         elevation=1.0)
    scene.run(40)
    x = scene.state()["x"]
    assert x[:, 1].min() >= -1e-12
    assert np.linalg.norm(x - [0.0, 0.3], axis=1).min() >= 0.1 - 1e-9


def test_dragging_moves_the_grabbed_vertex():
    for integrator in ("symplectic_euler", "implicit_euler"):
        scene = sandbox.load("fem", "beam", integrator=integrator)
        tip = scene.X[scene.tip]
        assert scene.grab(tip) == scene.tip
        scene.drag(tip + [0.0, 0.3])
        scene.step()
        assert np.allclose(scene.state()["x"][scene.tip], tip + [0.0, 0.3], atol=1e-9)


# -- parameters, determinism, CLI -------------------------------------------------------------------
@pytest.mark.parametrize("overrides", [dict(poisson=0.5), dict(poisson=0.7), dict(poisson=-1.0),
                                       dict(youngs=0.0), dict(youngs=-5.0), dict(dt=0.0),
                                       dict(mesh="blob", outline="0,0; 1,0; 2,0"),
                                       dict(mesh="file"), dict(plate=True, ground=False)])
def test_bad_parameters_are_refused(overrides):
    with pytest.raises(sandbox.ParamError):
        sandbox.load("fem", "default", **overrides)


def test_a_mesh_with_a_degenerate_triangle_is_refused(tmp_path):
    x = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [2.0, 0.0]])
    good = tmp_path / "good.npz"
    np.savez(good, x=x, triangles=np.array([[0, 1, 2]]))
    assert len(sandbox.load("fem", "default", mesh="file", mesh_file=str(good), pin="none").triangles) == 1
    bad = tmp_path / "bad.npz"
    np.savez(bad, x=x, triangles=np.array([[0, 1, 2], [0, 1, 3]]))  # 0, 1, 3 lie on a line
    with pytest.raises(sandbox.ParamError, match="triangle 1"):
        sandbox.load("fem", "default", mesh="file", mesh_file=str(bad), pin="none")


def test_runs_are_deterministic_across_runs_and_thread_counts():
    # Both runs in one fresh process a thread count (two start-ups instead of four).
    runs = [("fem", "crush", {}, 15),
            ("fem", "beam", dict(integrator="implicit_euler", dt=1 / 60, substeps=1), 5)]
    one, two = state_digests(runs, threads=1), state_digests(runs, threads=2)
    for run, a, b in zip(runs, one, two):
        assert a == b, run


def test_cli_reports_the_stiff_instability(tmp_path):
    out = run_cli("render", "fem", "--scene", "stiff", "--frames", "10", "--out", str(tmp_path / "s.gif"))
    assert out.returncode == 3, out.stderr
    assert "dt·ω_max" in out.stdout + out.stderr
    assert not (tmp_path / "s.gif").exists()
