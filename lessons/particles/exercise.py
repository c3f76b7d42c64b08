"""Lab exercises for the particles lesson: write these four functions.

Each has the signature of the lesson's own function in ``lessons/particles/scene.py``; keep the
``@ti.func`` decorator and return what the docstring says. Check your work with

    sandbox grade particles exercise.py            # unit checks, then scene checks
    sandbox render particles --with exercise.py    # the fountain, with your integrator
    sandbox study particles --with exercise.py --out study/   # your error against run time

Write ``float`` and ``vec2`` (below), never ``ti.f32``: the grader runs in f64.
"""
import taichi as ti

import sandbox
from sandbox.exercise import todo

vec2 = sandbox.vec2


@ti.func
def acceleration(v, gravity: float, damping: float):
    """Exercise 1. The acceleration of a particle with velocity v: gravity pulls down with g
    (m/s²) and linear air drag of rate k = damping (1/s) opposes the velocity:

        a = (0, -g) - k v

    Returns a vec2."""
    todo("Newton's second law for a point mass: gravity pulls down with g, linear drag opposes v with rate k "
         "(force / mass)")
    return v


@ti.func
def explicit_euler_step(x, v, dt: float, gravity: float, damping: float):
    """Exercise 2. One explicit (forward) Euler step — both updates from the OLD state:

        x' = x + dt v,   v' = v + dt a(v)

    Returns (x', v')."""
    todo("forward Euler takes the slope at the START of the step: both updates from the old x and v")
    return x, v


@ti.func
def symplectic_euler_step(x, v, dt: float, gravity: float, damping: float):
    """Exercise 3. One symplectic Euler step — the velocity first, then the position moves with
    the NEW velocity:

        v' = v + dt a(v),   x' = x + dt v'

    Returns (x', v')."""
    todo("update v first, then x with the new v: the semi-implicit order that keeps the energy bounded")
    return x, v


@ti.func
def verlet_step(x, x_prev, dt: float, gravity: float, damping: float):
    """Exercise 4. Position Verlet: the new position from the current one x and the previous
    one x* (the velocity is implicit in x - x*). Without drag (damping = 0):

        x' = 2x - x* + a dt²,   a = (0, -g)

    (The lecture's slide writes a·dt; that drops a factor dt.) With drag k, use the central
    velocity (x' - x*)/(2 dt), which keeps it second order and explicit:

        x' = (2x - (1 - c) x* + (0, -g) dt²) / (1 + c),   c = k dt / 2

    Returns x'."""
    todo("Taylor-expand x(t + dt) + x(t - dt): the acceleration enters with dt squared; drag on the central "
         "velocity (x' - x*)/(2 dt)")
    return x

# The lab's numeric questions (LAB.md): replace each None by your number. The grader compares
# each with the value the lesson computes (within ±2% unless the line says otherwise).
ANSWERS = {
    "euler_lag":            None,  # explicit Euler's lag behind the parabola after the 30 frames of task 2 (m)
    "euler_drag_dt_limit":  None,  # the largest stable dt of Euler with drag k = 1000 1/s (s)
    "verlet_drag_order":    None,  # the order of Verlet with drag that the study's slope shows (±10%)
}
