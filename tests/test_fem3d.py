"""The fem3d lesson: materials (rest state, P = ∂Ψ/∂F, rotation invariance), forces = −∇E, exact
momentum, the cantilever against Euler–Bernoulli and Timoshenko, crush and recovery, the stability
limit on both sides of an independently computed ω_max, and the 3D render path."""
import math

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spl
import taichi as ti

import sandbox
from sandbox import InstabilityError
from sandbox.view3d import View3D

from lessons.fem3d import materials as mat
from lessons.fem3d import mesh as meshes
from lessons.fem3d.materials import lame
from lessons.fem3d.model import linear_stiffness_triplets

MU, LAM = 1.3, 2.1
NONLINEAR = ("corotated", "stvk", "neo_hookean")
# The tests' small free body, shared so that its kernels compile once.
SMALL = dict(nx=2, ny=1, nz=1, length=0.2, height=0.1, depth=0.1, ground=False, gravity=0.0, damping=0.0,
             material="neo_hookean", youngs=1e4, dt=1e-3, substeps=5)


def evaluate(material, F):
    """Ψ and P of ``material`` at a batch of F (n, 3, 3)."""
    F = np.asarray(F, np.float64)
    n = len(F)
    Fs, P, psi = ti.ndarray(sandbox.mat3, n), ti.ndarray(sandbox.mat3, n), ti.ndarray(float, n)
    Fs.from_numpy(F)
    mat.evaluate(Fs, psi, P, mat.MATERIALS.index(material), MU, LAM)
    return psi.to_numpy(), P.to_numpy()


def random_rotations(n, seed):
    q = np.random.default_rng(seed).standard_normal((n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
                     np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
                     np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], 1)


def test_box_meshes_fill_the_box_with_positive_tetrahedra():
    for split in (5, 6):
        X, tets = meshes.box((0.3, 0.2, 0.1), (3, 2, 2), split)
        volume = meshes.signed_volumes(X, tets)
        assert len(tets) == split * 12 and (volume > 0).all()
        assert volume.sum() == pytest.approx(0.3 * 0.2 * 0.1, rel=1e-12)
        faces, _ = meshes.boundary_faces(tets)
        # A conforming mesh's surface is the box's: 2 triangles per cell face, turned outwards.
        assert len(faces) == 2 * 2 * (3 * 2 + 3 * 2 + 2 * 2)
        a, b, c = (X[faces[:, k]] for k in range(3))
        outward = (np.cross(b - a, c - a) * ((a + b + c) / 3 - X.mean(axis=0))).sum(axis=1)
        assert (outward > 0).all()


@pytest.mark.parametrize("material", mat.MATERIALS)
def test_rest_state_has_no_stress_and_the_stress_is_the_energy_gradient(material):
    rng = np.random.default_rng(3)
    F = np.eye(3) + 0.3 * rng.standard_normal((6, 3, 3))
    F[0] = np.diag([1.1, 0.9, 0.12])                       # compressed: neo-Hookean's extended branch
    F[1] = np.diag([1.1, 0.9, -0.3]) @ random_rotations(1, 4)[0]   # inverted
    F = np.concatenate([np.eye(3)[None], F])
    psi, P = evaluate(material, F)
    assert psi[0] == pytest.approx(0.0, abs=1e-14) and np.abs(P[0]).max() < 1e-13
    h = 1e-6
    steps = np.eye(9).reshape(9, 3, 3) * h
    plus, _ = evaluate(material, (F[:, None] + steps[None]).reshape(-1, 3, 3))
    minus, _ = evaluate(material, (F[:, None] - steps[None]).reshape(-1, 3, 3))
    numeric = ((plus - minus) / (2 * h)).reshape(len(F), 3, 3)
    assert np.allclose(P, numeric, atol=1e-7 * (1 + np.abs(P).max()))


def test_energy_is_rotation_invariant_except_linear():
    F = np.eye(3) + 0.3 * np.random.default_rng(1).standard_normal((20, 3, 3))
    R = random_rotations(20, seed=2)
    for material in NONLINEAR:
        psi, P = evaluate(material, F)
        psi_r, P_r = evaluate(material, R @ F)
        assert np.allclose(psi_r, psi, rtol=1e-11, atol=1e-12), material
        assert np.allclose(P_r, R @ P, atol=1e-10), material  # and the stress turns with the body
    psi, _ = evaluate("linear", R[:1])
    assert psi[0] > 0.01  # a rigid rotation costs linear elasticity energy


@pytest.fixture(scope="module")
def small():
    return sandbox.load("fem3d", "default", **SMALL)


def deform(scene, seed, amount=0.2):
    """Positions of the scene's rest mesh, moved at random by ``amount`` of its smallest size."""
    rng = np.random.default_rng(seed)
    return scene.X + amount * 0.1 * rng.standard_normal(scene.X.shape)


def test_forces_are_minus_the_energy_gradient(small):
    small.reset()
    x = deform(small, 5)

    def energy(y):
        small.x.from_numpy(y)
        small._metrics = None
        return small.metrics()["energy.elastic"]

    small.x.from_numpy(x)
    forces = small.elastic_forces()
    h = 1e-7
    for i, k in [(0, 0), (3, 1), (7, 2), (11, 0), (len(x) - 1, 1)]:
        e = np.zeros_like(x)
        e[i, k] = h
        numeric = -(energy(x + e) - energy(x - e)) / (2 * h)
        assert forces[i, k] == pytest.approx(numeric, rel=1e-5, abs=1e-6 * np.abs(forces).max())
    assert np.abs(forces.sum(axis=0)).max() < 1e-11 * np.abs(forces).max()


def test_momentum_is_exact_without_gravity_or_ground(small):
    small.reset()
    small.x.from_numpy(deform(small, 6))
    v = np.random.default_rng(7).standard_normal(small.X.shape)
    small.v.from_numpy(v)
    start = small.mass_np @ v
    small._metrics = None
    small.state_changed()
    rec = small.run(frames=20)
    got = np.array([rec[f"momentum.{c}"][-1] for c in "xyz"])
    scale = small.mass_np.sum() * np.abs(v).max()
    assert np.abs(got - start).max() < 1e-12 * scale
    assert rec["energy.elastic"].max() > 0  # the body did deform and vibrate


def timoshenko_tip(L, a, E, nu, q):
    """Tip deflection of a square cantilever under a uniform load q per length: Euler–Bernoulli
    δ = qL⁴/(8EI), I = a⁴/12, and Timoshenko's shear term qL²/(2κGA), κ = 5/6, G = E/(2(1 + ν))."""
    eb = q * L ** 4 / (8 * E * a ** 4 / 12)
    return eb, eb + q * L ** 2 / (2 * (5 / 6) * E / (2 * (1 + nu)) * a * a)


def static_tip_deflection(n, split=6):
    """The linear cantilever (8n × n × n cells) in static equilibrium under its weight, solved from
    the assembled K; also the scene's own kernel forces at that equilibrium."""
    s = sandbox.load("fem3d", "beam", nx=8 * n, ny=n, nz=n, split=split, poisson=0.0, material="linear")
    mu, lam = lame(s.p.youngs, 0.0)
    rows, cols, vals = linear_stiffness_triplets(s.tets, s.grads, s.rest_volume_np, mu, lam)
    N = len(s.X)
    K = sp.coo_matrix((vals, (rows, cols)), shape=(3 * N, 3 * N)).tocsr()
    free = np.repeat(s.free(), 3)
    weight = np.zeros((N, 3))
    weight[:, 1] = -s.mass_np * s.p.gravity
    u = np.zeros(3 * N)
    u[free] = spl.spsolve(-K[free][:, free].tocsc(), weight.reshape(-1)[free])
    u = u.reshape(N, 3)
    s.x.from_numpy(s.X + u)
    residual = (s.elastic_forces() + weight)[s.free()]
    end = s.X[:, 0] >= s.X[:, 0].max() - 1e-9
    return -u[end, 1].mean(), np.abs(residual).max() / np.abs(weight).max(), s


def test_beam_tip_deflection_converges_to_beam_theory():
    deflections = []
    for n in (1, 2, 4):
        tip, residual, s = static_tip_deflection(n)
        assert residual < 1e-8  # the kernels' linear forces balance the weight at K's solution
        deflections.append(tip)
    p = s.p
    eb, timoshenko = timoshenko_tip(p.length, p.height, p.youngs, 0.0, p.density * p.gravity * p.height * p.depth)
    errors = [abs(d - timoshenko) / timoshenko for d in deflections]
    # Linear tetrahedra are too stiff in bending (locking): the error falls, towards second order.
    assert deflections[0] < deflections[1] < deflections[2] < timoshenko
    rates = [errors[k] / errors[k + 1] for k in range(2)]
    assert rates[0] > 1.5 and rates[1] > 2.3 and rates[1] > rates[0]
    assert errors[2] < 0.2
    assert timoshenko / eb - 1 == pytest.approx(0.8 * (p.height / p.length) ** 2)  # the shear correction


def test_crush_inverts_tetrahedra_and_they_recover():
    s = sandbox.load("fem3d", "crush", nx=2, ny=2, nz=2)
    rec = s.run(frames=40)  # down in 0.1 s, held 0.2 s, then released
    assert rec["elements.inverted"].max() > 0
    assert rec["elements.inverted"][-1] == 0
    assert abs(rec["volume.rel_error"][-1]) < 0.2 < abs(rec["volume.rel_error"]).max()


def dense_omega_max(scene):
    """ω_max from a dense generalised eigen-solve of K u = −ω² M u on the free vertices (SciPy)."""
    mu, lam = lame(scene.p.youngs, scene.p.poisson)
    rows, cols, vals = linear_stiffness_triplets(scene.tets, scene.grads, scene.rest_volume_np, mu, lam)
    n = 3 * len(scene.X)
    K = np.zeros((n, n))
    np.add.at(K, (rows, cols), vals)
    free = np.repeat(scene.free(), 3)
    M = np.repeat(scene.mass_np, 3)[free]
    eig = scipy.linalg.eigh(-K[free][:, free], np.diag(M), eigvals_only=True)
    return math.sqrt(eig.max())


@pytest.mark.parametrize("factor, stable", [(0.95, True), (1.05, False)])
def test_stability_limit_on_both_sides(factor, stable):
    tiny = dict(SMALL, pin="left", gravity=9.81, youngs=1e5, substeps=40)
    omega = dense_omega_max(sandbox.load("fem3d", "default", **tiny))
    s = sandbox.load("fem3d", "default", **dict(tiny, dt=factor * 2.0 / omega))
    assert s.omega_max() == pytest.approx(omega, rel=1e-6)  # the lesson's power iteration
    if stable:
        rec = s.run(frames=25)
        assert np.isfinite(rec["energy.total"]).all()
    else:
        with pytest.raises(InstabilityError, match=r"dt·ω_max = 2.1 > 2"):
            s.run(frames=25)


def test_implicit_euler_is_stable_far_past_the_limit_and_settles_on_the_static_solution():
    """Implicit Euler at 100× the explicit limit: no blow-up, and (its linearisation exact for the
    linear material) the beam comes to rest where K u = f says, CG to a tight tolerance."""
    tiny = dict(SMALL, pin="left", gravity=9.81, youngs=1e5, material="linear", substeps=1)
    limit = 2.0 / sandbox.load("fem3d", "default", **tiny).omega_max()
    s = sandbox.load("fem3d", "default", **dict(tiny, integrator="implicit_euler", dt=100 * limit,
                                               tolerance=1e-10, iterations=1000))
    assert s.stability_limit() is None
    rec = s.run(frames=40)
    mu, lam = lame(s.p.youngs, s.p.poisson)
    rows, cols, vals = linear_stiffness_triplets(s.tets, s.grads, s.rest_volume_np, mu, lam)
    N = len(s.X)
    K = sp.coo_matrix((vals, (rows, cols)), shape=(3 * N, 3 * N)).toarray()
    free = np.repeat(s.free(), 3)
    weight = np.zeros((N, 3))
    weight[:, 1] = -s.mass_np * s.p.gravity
    u = np.zeros(3 * N)
    u[free] = np.linalg.solve(-K[free][:, free], weight.reshape(-1)[free])
    assert np.abs(s.state()["x"] - s.X - u.reshape(N, 3)).max() < 1e-6 * np.abs(u).max()
    assert rec["energy.total"].max() <= rec["energy.total"][0] + 1e-9 * abs(rec["energy.total"][0])
    assert 0 < rec["solver.iterations"][1] < 1000


def test_stiff_preset_is_stopped_by_the_guard_naming_the_limit():
    s = sandbox.load("fem3d", "stiff", nx=4, ny=1, nz=1, material="neo_hookean")
    with pytest.raises(InstabilityError, match=r"dt·ω_max = [0-9.]+ > 2"):
        s.run(frames=5)


def test_render_draws_the_3d_scene(tmp_path):
    import imageio.v3 as iio
    s = sandbox.load("fem3d", "default", nx=1, ny=1, nz=1, material="neo_hookean")
    sandbox.render(s, tmp_path / "cube.gif", frames=2, size=48)
    frames = iio.imread(tmp_path / "cube.gif", index=None)
    assert frames.shape == (2, 48, 48, 3)
    # The body is drawn: the frame differs from the empty ground seen through the same camera.
    empty = View3D(48, s.camera, ground=0.0)
    empty.clear()
    changed = np.abs(frames[-1].astype(int) - empty.to_numpy()).max(axis=2) > 40
    assert changed.sum() > 40


def test_bad_parameters_are_refused():
    with pytest.raises(sandbox.ParamError, match="plate=true needs ground=true"):
        sandbox.load("fem3d", "default", plate=True, ground=False)
    with pytest.raises(sandbox.ParamError, match="split"):
        sandbox.load("fem3d", "default", split=7)
