"""The instability guard: every frame, every metric finite and the energy within its bound.

A lesson declares how far ``energy.total`` may rise above its starting value
(``Scene.energy_growth``, in units of ``Scene.energy_scale()``), from its integrator's theory:
symplectic Euler conserves the modified energy Q = E − (dt/2) ∇U·v (exactly, for linear forces),
which bounds E by (1 + z/2)/(1 − z/2) of its start at z = dt·ω_max < 2 — Q alone cannot be the
test, since it stays constant even while a mode above the limit grows.

Where theory gives a stability limit the lesson states it as a :class:`Limit` (or in words from
``Scene.stability_limit()``), which the error message quotes. A :class:`Limit` knows whether it
holds, so the message never calls a run "unstable" next to a limit that holds: the guard then
says the energy grew *below* the limit.

The highest frequency ω_max of a scene is what limits its explicit integrators: :func:`lanczos_top`
estimates the largest eigenvalue of M⁻¹K from a lesson's matrix-free stiffness product.
"""
import math
import numpy as np

from .errors import InstabilityError


class Limit(str):
    """A stability limit in words that knows whether it holds: the step is stable while z < bound
    (z = dt·ω_max, or k·dt for drag).

    z, bound: the dimensionless step and the integrator's limit on it; how: how z was found
    ("Lanczos estimate", "Gershgorin bound", "exact"); name: how the words write z; needs: what the
    integrator needs, in words, and anything worth quoting beside it; within: the sign the words put
    between z and a bound that holds ("<" or "<=")."""

    def __new__(cls, z, bound, how, name="dt·ω_max", needs="", within="<"):
        relation = within if z < bound else "=" if z == bound else ">"
        words = f"{name} = {z:.3g} {relation} {bound:.3g} ({how})"
        self = super().__new__(cls, f"{words}; {needs}" if needs else words)
        self.z, self.bound, self.how = float(z), float(bound), how
        return self

    @property
    def holds(self):
        return self.z < self.bound


def check(scene, metrics, reference_energy):
    """Raise InstabilityError if ``metrics`` of ``scene``'s current frame show an instability."""
    for name, value in metrics.items():
        if not math.isfinite(value):
            _fail(scene, name, value, f"{name} is {value}")
    growth = scene.energy_growth
    if growth is None or reference_energy is None or "energy.total" not in metrics:
        return
    energy = metrics["energy.total"]
    scale = scene.energy_scale()
    bound = reference_energy + growth * scale
    if energy > bound:
        _fail(scene, "energy.total", energy,
              f"energy.total grew to {energy:.4g} J from {reference_energy:.4g} J (by "
              f"{(energy - reference_energy) / scale:.3g}× its scale {scale:.3g} J; bound {bound:.4g} J)",
              energy_grew=True)


def _fail(scene, metric, value, what, energy_grew=False):
    limit = scene.stability_limit()
    where = f"{scene.lesson}/{scene.preset}"
    when = f"frame {scene.frame} (t = {scene.time:.4g} s)"
    if isinstance(limit, Limit) and limit.holds:
        cause = "the energy grew" if energy_grew else "the state is no longer finite"
        message = (f"{where}: stopped at {when}: {what}; {cause} below the stability limit ({limit}): "
                   "not the step size's instability, but a force that does work or differs from the one "
                   "analysed, a contact, or a state far from the linear analysis")
    else:
        message = f"{where}: unstable at {when}: {what}"
        if limit:
            message += f"; stability limit: {limit}"
    raise InstabilityError(message, frame=scene.frame, metric=metric, value=value,
                           limit=None if limit is None else str(limit))


def modified_energy(energy, conservative_force, velocity, dt):
    """Q = E − (dt/2) ∇U·v = E + (dt/2) Σ_i f_i·v_i: the quantity symplectic Euler
    (v' = v + dt f(x)/m, x' = x + dt v') conserves exactly for linear forces, at any dt, evaluated at
    the stored (x, v) of a step. Below the limit it is positive definite and
    (1 − z/2) E <= Q <= (1 + z/2) E; above it, it is indefinite and stays constant while E grows."""
    return float(energy + 0.5 * dt * np.sum(np.asarray(conservative_force) * np.asarray(velocity)))


def lanczos_top(apply, mass, start=None, steps=40, seed=0):
    """The largest eigenvalue λ of M⁻¹K and its vector, by ``steps`` Lanczos steps with full
    re-orthogonalisation.

    apply(u) -> M⁻¹K u for u of shape (N, d); mass: (N,) weights, 0 for points that do not move
    (apply must return 0 there). ``start``: the vector to begin from (warm start: the last call's
    vector), else a seeded random one. The steps run on the symmetric M^½ (M⁻¹K) M^-½, whose
    eigenvalues are those of M⁻¹K. The largest Ritz value approaches λ_max from below: it is an
    estimate, exact once the steps span the top eigenvector. Returns (λ, vector)."""
    mass = np.asarray(mass, dtype=np.float64)
    u = np.random.default_rng(seed).standard_normal((len(mass), 2)) if start is None else np.array(start, float)
    shape, root = u.shape, np.sqrt(mass)[:, None]
    y = (root * u).ravel()
    dimension = int(np.count_nonzero(mass)) * shape[1]
    steps = min(steps, dimension)
    if steps == 0 or not np.any(y):
        return 0.0, u
    basis = np.zeros((steps, y.size))
    basis[0] = y / np.linalg.norm(y)
    alpha, beta = [], []
    inverse_root = np.divide(1.0, root, out=np.zeros_like(root), where=root > 0)
    for k in range(steps):
        w = (root * np.asarray(apply((inverse_root * basis[k].reshape(shape))), dtype=np.float64)).ravel()
        alpha.append(float(w @ basis[k]))
        before = np.linalg.norm(w)
        for _ in range(2):  # full re-orthogonalisation, twice ("twice is enough")
            w -= basis[:k + 1].T @ (basis[:k + 1] @ w)
        b = np.linalg.norm(w)
        if b <= 1e-8 * before or k == steps - 1:  # an invariant subspace is spanned, or the steps are done
            break
        beta.append(b)
        basis[k + 1] = w / b
    n = len(alpha)
    values, vectors = np.linalg.eigh(np.diag(alpha) + np.diag(beta[:n - 1], 1) + np.diag(beta[:n - 1], -1))
    return float(values[-1]), inverse_root * (vectors[:, -1] @ basis[:n]).reshape(shape)
