"""The pressure force with its sign flipped: pressure pulls neighbours together."""
import taichi as ti

from lessons.sph_beer.smoothing import wendland_c2_gradient  # noqa: F401
import os  # noqa: E402

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own


@ti.func
def pressure_acceleration(m: float, q_i: float, q_j: float, r, h: float):
    return m * (q_i + q_j) * wendland_c2_gradient(r, h)


# A wrong numeric answer too: a dt ten times the CFL limit
ANSWERS = dict(ANSWERS, cfl_dt_limit=0.004)
