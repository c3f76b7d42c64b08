"""The Lamé parameters returned in the wrong order: (λ, μ) instead of (μ, λ)."""
from lessons.fem.scene import corner_force, deformation_gradient, piola_stress  # noqa: F401


def lame(youngs, poisson):
    mu = youngs / (2 * (1 + poisson))
    lam = youngs * poisson / ((1 + poisson) * (1 - 2 * poisson))
    return lam, mu
