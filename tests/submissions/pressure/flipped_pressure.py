"""The gas pulls instead of pushing: perp_clockwise of the edge taken the wrong way round."""
import taichi as ti
from lessons.pressure.formulas import perp_clockwise  # noqa: F401
import os  # noqa: E402

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own


@ti.func
def pressure_force(pressure: float, x_prev, x_next):
    return 0.5 * pressure * perp_clockwise(x_prev - x_next)
