"""The damping with the wrong sign: f = -(k_s (|d| - r) - k_d (v_p - v_q)·d̂) d̂ — it feeds energy in."""
import taichi as ti
import sandbox
from lessons.springs.scene import spring_energy, spring_stiffness, symplectic_euler_step  # noqa: F401

vec2 = sandbox.vec2


@ti.func
def spring_force(d, dv, rest: float, k_s: float, k_d: float):
    f = vec2(0.0, 0.0)
    length = d.norm()
    if length > 0.0:
        n = d / length
        f = -(k_s * (length - rest) - k_d * dv.dot(n)) * n
    return f
