"""The stick correction with its sign flipped (x1 -= w1 diff d, x2 += w2 diff d): a stretched stick stretches further."""
import taichi as ti

import sandbox
import os  # noqa: E402

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own

vec2 = sandbox.vec2


@ti.func
def stick_correction(x1, x2, w1: float, w2: float, d_min: float, d_max: float):
    d = x2 - x1
    length = d.norm()
    target = ti.math.clamp(length, d_min, d_max)
    dx1, dx2 = vec2(0.0, 0.0), vec2(0.0, 0.0)
    if length != target and length > 0.0 and w1 + w2 > 0.0:
        diff = (length - target) / (length * (w1 + w2))
        dx1, dx2 = -w1 * diff * d, w2 * diff * d
    return dx1, dx2
