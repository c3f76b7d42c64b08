"""Control: functions that do nothing — no force, no energy, no stiffness, a step that moves
nothing. Expected score: 0."""
import taichi as ti

import sandbox

vec2, mat2 = sandbox.vec2, sandbox.mat2


@ti.func
def spring_force(d, dv, rest: float, k_s: float, k_d: float):
    return vec2(0.0, 0.0)


@ti.func
def spring_energy(d, rest: float, k_s: float):
    return 0.0


@ti.func
def symplectic_euler_step(x, v, a, dt: float):
    return x, v


@ti.func
def spring_stiffness(d, rest: float, k_s: float):
    return mat2(0.0)
