"""The α pull without /dt: v' = v + α (g − x) + dt g."""
import taichi as ti

import sandbox
import os  # noqa: E402

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own

vec2 = sandbox.vec2


@ti.func
def goal_pull_velocity(v, x, g, alpha: float, dt: float, gravity: float):
    return v + alpha * (g - x) + dt * vec2(0.0, -gravity)


# A wrong numeric answer too: α m / dt, one dt short
ANSWERS = dict(ANSWERS, point_stiffness=0.9)
