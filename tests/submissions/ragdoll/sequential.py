"""The "parallel" sweep written sequentially: each stick moves its points at once, so the next
stick sees the moved positions (Gauss–Seidel) instead of every stick proposing from the old ones."""
import taichi as ti

from lessons.ragdoll.solver import inverse_mass  # noqa: F401
import os  # noqa: E402

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own


@ti.func
def sticks_in_parallel(x: ti.template(), w: ti.template(), sticks: ti.template(), limits: ti.template(),
                       s0, s1, p0, p1, inc_start: ti.template(), inc: ti.template(), delta: ti.template(),
                       active: ti.template(), share: ti.template(), drag_index):
    for s in range(s0, s1):
        i, j = sticks[s, 0], sticks[s, 1]
        dxi, dxj = stick_correction(x[i], x[j], inverse_mass(w, i, drag_index), inverse_mass(w, j, drag_index),
                                    limits[s, 0], limits[s, 1])
        x[i] += dxi
        x[j] += dxj
