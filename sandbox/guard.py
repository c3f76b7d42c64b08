"""The instability guard: every frame, every metric finite and the energy within its bound.

A lesson declares how far ``energy.total`` may rise above its starting value
(``Scene.energy_growth``, in units of ``Scene.energy_scale()``) and, where theory gives one, its
stability limit in words (``Scene.stability_limit()``, e.g. "dt·ω = 2.30 > 2"), which the error
message quotes.
"""
import math

from .errors import InstabilityError


def check(scene, metrics, reference_energy):
    """Raise InstabilityError if ``metrics`` of ``scene``'s current frame show an instability."""
    for name, value in metrics.items():
        if not math.isfinite(value):
            _fail(scene, name, value, f"{name} is {value}")
    growth = scene.energy_growth
    if growth is None or reference_energy is None or "energy.total" not in metrics:
        return
    energy = metrics["energy.total"]
    bound = reference_energy + growth * scene.energy_scale()
    if energy > bound:
        _fail(scene, "energy.total", energy,
              f"energy.total grew to {energy:.4g} J from {reference_energy:.4g} J (bound {bound:.4g} J)")


def _fail(scene, metric, value, what):
    limit = scene.stability_limit()
    message = f"{scene.lesson}/{scene.preset}: unstable at frame {scene.frame} (t = {scene.time:.4g} s): {what}"
    if limit:
        message += f"; stability limit: {limit}"
    raise InstabilityError(message, frame=scene.frame, metric=metric, value=value, limit=limit)
