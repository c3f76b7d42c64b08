"""R = the polar factor of A_pq, without fixing det = −1: a reflection for a mirrored cloud."""
import taichi as ti

import sandbox
import os  # noqa: E402

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own

mat2 = sandbox.mat2


@ti.func
def optimal_rotation(a_pq):
    # The 2D polar factor: (A + adj(A)ᵀ)/|…| where det A > 0, (A − adj(A)ᵀ)/|…| where det A < 0.
    a, b, c, d = a_pq[0, 0], a_pq[0, 1], a_pq[1, 0], a_pq[1, 1]
    r = mat2([[1.0, 0.0], [0.0, 1.0]])
    if a_pq.determinant() >= 0.0:
        n = ti.sqrt((a + d) ** 2 + (c - b) ** 2)
        if n > 0.0:
            r = mat2([[a + d, b - c], [c - b, a + d]]) / n
    else:
        n = ti.sqrt((a - d) ** 2 + (b + c) ** 2)
        r = mat2([[a - d, b + c], [b + c, d - a]]) / n
    return r
