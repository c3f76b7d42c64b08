"""The lesson's own functions: full marks."""
from lessons.sph_beer.kernels import poly6, poly6_gradient, spiky_gradient, tait_pressure  # noqa: F401
from lessons.sph_beer.solvers import pressure_acceleration  # noqa: F401
