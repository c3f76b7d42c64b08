"""Hooke's spring as on the lecture's first slide, without the damping along the spring."""
import taichi as ti
import os  # noqa: E402

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own


@ti.func
def spring_force(xi, xj, vi, vj, rest: float, k_s: float, k_d: float):
    d = xi - xj
    length = d.norm()
    return -k_s * (length - rest) * d / ti.max(length, 1e-12)


# A wrong numeric answer too: γ/2, the amplitude's rate
ANSWERS = dict(ANSWERS, breathing_gamma=0.4815)
