"""H = −W P D_m⁻¹: the corner forces without the transpose of D_m⁻¹."""
import taichi as ti

import sandbox
import os  # noqa: E402

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own

vec2 = sandbox.vec2


@ti.func
def corner_force(P, Dm_inv, W: float, corner):
    H = -W * P @ Dm_inv
    f1, f2 = vec2(H[0, 0], H[1, 0]), vec2(H[0, 1], H[1, 1])
    f = -f1 - f2
    if corner == 1:
        f = f1
    elif corner == 2:
        f = f2
    return f
