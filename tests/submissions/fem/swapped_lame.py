"""The Lamé parameters returned in the wrong order: (λ, μ) instead of (μ, λ)."""
import os  # noqa: E402

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own


def lame(youngs, poisson):
    mu = youngs / (2 * (1 + poisson))
    lam = youngs * poisson / ((1 + poisson) * (1 - 2 * poisson))
    return lam, mu


# A wrong numeric answer too: E's factor for ω_max's
ANSWERS = dict(ANSWERS, omega_growth=1000.0)
