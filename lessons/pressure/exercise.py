"""Lab exercises for the pressure lesson: write these four functions.

Each has the signature of the lesson's own function in ``lessons/pressure/formulas.py``; keep the
``@ti.func`` decorator and return what the docstring says. Check your work with

    sandbox grade pressure exercise.py            # unit checks, then scene checks
    sandbox render pressure --with exercise.py    # the water balloon, with your forces

Write ``float`` and ``vec2`` (below), never ``ti.f32``: the grader runs in f64. LAB.md has the tasks.
"""
import taichi as ti

import sandbox
from lessons.pressure.formulas import perp_clockwise  # noqa: F401  (perp_clockwise(a) = (a_y, -a_x): for exercise 4)
from sandbox.exercise import todo

vec2 = sandbox.vec2


@ti.func
def spring_force(xi, xj, vi, vj, rest: float, k_s: float, k_d: float):
    """Exercise 1. The force on point i from the spring to point j: a Hooke spring of stiffness
    k_s and rest length r, damped along its own direction by k_d:

        d = x_i - x_j,   d̂ = d / |d|
        f_i = -(k_s (|d| - r) + k_d (v_i - v_j)·d̂) d̂

    Two points on top of each other (|d| = 0) have no direction: return a zero force there, not
    NaN (divide by max(|d|, 1e-12)). Returns a vec2."""
    todo("Hooke's law plus damping along the spring's direction, as in the springs lesson; zero where the points "
         "coincide")
    return xi


@ti.func
def shoelace_term(a, b):
    """Exercise 2. One edge's share of the shoelace area of a ring x_0 ... x_{N-1}:

        A = ½ Σ_i (x_i y_{i+1} - x_{i+1} y_i),   so the edge from a = x_i to b = x_{i+1} adds
        ½ (a_x b_y - b_x a_y)

    (positive for a counter-clockwise ring, as the lesson's balloons are). Returns a float."""
    todo("one edge's share of the shoelace formula (a cross product of its ends): mind the ½ and the order of a "
         "and b")
    return 0.0


@ti.func
def gas_pressure(nRT: float, area: float, area_floor: float):
    """Exercise 3. The ideal gas at constant temperature (2D, so a pressure in N/m):

        P = nRT / max(A, A_floor)

    The floor keeps P finite should a shell ever be crushed flat (A = 0) or turned inside out
    (A < 0). Returns a float."""
    todo("the ideal gas law in 2D at constant temperature, with the area kept above its floor")
    return nRT


@ti.func
def pressure_force(pressure: float, x_prev, x_next):
    """Exercise 4. The gas pushes each edge e = x_{i+1} - x_i outwards with P L n = P perp_clockwise(e)
    (L its length, n its outward normal; perp_clockwise(a) = (a_y, -a_x) is imported above). Each edge's
    force is shared half and half by its two ends, so point i, between x_{i-1} and x_{i+1}, gets

        f_i = ½ P perp_clockwise(x_i - x_{i-1}) + ½ P perp_clockwise(x_{i+1} - x_i) = ½ P perp_clockwise(x_{i+1} - x_{i-1})

    Returns a vec2."""
    todo("the gas pushes on each edge with P times its length along its outward normal; a point gets half of each "
         "of its two edges")
    return x_prev

# The lab's numeric questions (LAB.md): replace each None by your number. The grader compares
# each with the value the lesson computes (within ±2% unless the line says otherwise).
ANSWERS = {
    "breathing_gamma":  None,  # the breathing's damping rate γ of the default shell, task 1 (1/s)
}
