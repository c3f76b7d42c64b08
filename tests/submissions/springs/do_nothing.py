"""Control: the exercise stubs of springs with only their todo() lines deleted, the placeholder
returns kept: functions that do nothing. Expected score: 0.

Lab exercises for the springs lesson: write these four functions.

Each has the signature of the lesson's own function in ``lessons/springs/formulas.py``; keep the
``@ti.func`` decorator and return what the docstring says. Check your work with

    sandbox grade springs exercise.py            # unit checks, then scene checks
    sandbox render springs --with exercise.py    # the cloth, with your springs and integrator

Write ``float``, ``vec2`` and ``mat2`` (below), never ``ti.f32``: the grader runs in f64. LAB.md
has the tasks.
"""
import taichi as ti

import sandbox

vec2 = sandbox.vec2
mat2 = sandbox.mat2


@ti.func
def spring_force(d, dv, rest: float, k_s: float, k_d: float):
    """Exercise 1. The force on point p from its spring to point q, with d = p - q, dv = v_p - v_q,
    d̂ = d/|d|, rest length r, stiffness k_s and damping k_d along the spring:

        f = -(k_s (|d| - r) + k_d (v_p - v_q)·d̂) d̂

    (q gets -f.) Two points on top of each other (d = 0) have no direction: return a zero force
    there, never NaN. Returns a vec2."""
    return d


@ti.func
def spring_energy(d, rest: float, k_s: float):
    """Exercise 2. The elastic energy of the spring, whose gradient with respect to p is minus
    the elastic part of exercise 1's force:

        E = k_s (|d| - r)² / 2

    Returns a float."""
    return 0.0


@ti.func
def symplectic_euler_step(x, v, a, dt: float):
    """Exercise 3. One symplectic (semi-implicit) Euler step of a point with acceleration a —
    the velocity first, then the position moves with the NEW velocity:

        v' = v + dt a,   x' = x + dt v'

    Returns (x', v')."""
    return x, v


@ti.func
def spring_stiffness(d, rest: float, k_s: float):
    """Exercise 4. The spring's stiffness matrix S = -∂f/∂p (Baraff & Witkin), which implicit
    Euler solves with, d̂ = d/|d|:

        S = k_s [d̂d̂ᵀ + max(0, 1 - r/|d|) (I - d̂d̂ᵀ)]

    The exact Jacobian has (1 - r/|d|) without the max: it turns negative when the spring is
    compressed (|d| < r), and the implicit system would no longer be positive definite, which
    conjugate gradients needs. At d = 0 return the zero matrix. Returns a mat2."""
    return mat2([[0.0, 0.0], [0.0, 0.0]])
