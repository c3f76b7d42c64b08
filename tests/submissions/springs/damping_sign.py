"""The damping with the wrong sign: f = -(k_s (|d| - r) - k_d (v_p - v_q)·d̂) d̂ — it feeds energy in."""
import taichi as ti
import sandbox
import os  # noqa: E402

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own

vec2 = sandbox.vec2


@ti.func
def spring_force(d, dv, rest: float, k_s: float, k_d: float):
    f = vec2(0.0, 0.0)
    length = d.norm()
    if length > 0.0:
        n = d / length
        f = -(k_s * (length - rest) - k_d * dv.dot(n)) * n
    return f


# A wrong numeric answer too: the amplitude's factor exp(-k_d t/m) for the energy's
ANSWERS = dict(ANSWERS, damped_energy_ratio=0.3012)
