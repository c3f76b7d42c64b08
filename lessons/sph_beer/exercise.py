"""Lab exercises for the sph_beer lesson: write these five functions.

Each has the signature of the lesson's own function in ``lessons/sph_beer/smoothing.py`` and
``formulas.py``; keep the ``@ti.func`` decorator and return what the docstring says. The kernels are
the 2D ones (their constants make them integrate to 1 over a DISC, not a ball). Check your work with

    sandbox grade sph_beer exercise.py                      # unit checks, then scene checks
    sandbox render sph_beer --scene still --with exercise.py   # a column of water at rest

Write ``float`` and ``vec2`` (below), never ``ti.f32``: the grader runs in f64. LAB.md has the tasks.
"""
import math  # noqa: F401  (math.pi, for the kernels' constants)

import taichi as ti

import sandbox
from sandbox.exercise import todo

from lessons.sph_beer.smoothing import wendland_c2_gradient  # noqa: F401  (the lesson's, for exercise 5)

vec2 = sandbox.vec2

#: r below this (metres) counts as zero where a direction r̂ is needed (coincident particles).
TINY = 1e-12


@ti.func
def poly6(r2: float, h: float):
    """Exercise 1. The poly6 smoothing kernel in 2D, from the squared distance r² = |x_i - x_j|²
    (no square root needed) and the support radius h:

        W(r) = 4/(π h⁸) (h² - r²)³   for r < h,   0 otherwise

    The constant 4/(π h⁸) makes ∫W dA = 1 over the disc |r| < h: the density sum
    ρ_i = Σ_j m W(x_i - x_j) then gives ρ0 in beer at rest. Returns a float."""
    todo("the 2D poly6 kernel in r²: its normalisation makes it integrate to 1 over the disc of radius h; 0 outside")
    return r2


@ti.func
def poly6_gradient(r, h: float):
    """Exercise 2. The gradient of poly6 with respect to x_i, for r = x_i - x_j (a vec2):

        ∇W(r) = -24/(π h⁸) (h² - |r|²)² r   for |r| < h,   0 otherwise

    (differentiate exercise 1: d/dr (h² - r²)³ = -6 r (h² - r²)²). The Gauss-Seidel PBF uses it.
    Returns a vec2."""
    todo("the gradient of poly6 with respect to r (chain rule through r²); 0 outside the support")
    return r


@ti.func
def spiky_gradient(r, h: float):
    """Exercise 3. The gradient of Müller's spiky kernel W = 10/(π h⁵) (h - |r|)³ (2D), for
    r = x_i - x_j:

        ∇W(r) = -30/(π h⁵) (h - |r|)² r̂,   r̂ = r/|r|,   for 0 < |r| < h,   0 otherwise

    Two particles on top of each other (|r| = 0) have no direction r̂: return a zero vector there,
    not NaN (test r² > TINY² before dividing by |r|). The Jacobi PBF uses it. Returns a vec2."""
    todo("the spiky kernel's gradient along r̂; it has no direction at r = 0, so only where TINY * TINY < r2 < h * h")
    return r


@ti.func
def tait_pressure(rho: float, rho0: float, sound_speed: float):
    """Exercise 4. WCSPH's equation of state (Tait, γ = 7): the pressure of beer at density ρ,

        p = B ((ρ/ρ0)^γ - 1),   B = ρ0 c_s²/γ,   clamped at p >= 0

    B makes the speed of sound sqrt(dp/dρ) at ρ0 equal c_s. The clamp: at the free surface the
    kernel is short of neighbours (ρ < ρ0), and a negative pressure there would pull the particles
    into clumps. Returns a float."""
    todo("Tait's equation of state with γ = 7 and B = ρ0 c_s²/γ; the free surface must not pull (clamp at 0)")
    return rho


@ti.func
def pressure_acceleration(m: float, q_i: float, q_j: float, r, h: float):
    """Exercise 5. The acceleration of particle i by the pressure of its neighbour j, with
    q = p/ρ² per particle and r = x_i - x_j (the symmetric SPH pressure force per unit mass):

        a_ij = -m (p_i/ρ_i² + p_j/ρ_j²) ∇W(r) = -m (q_i + q_j) ∇W_C2(r)

    ∇W is the gradient of the kernel WCSPH sums its density with, Wendland C2 (the lesson's
    ``wendland_c2_gradient``, imported above; README): the same kernel, so the force conserves
    energy, and not poly6, whose gradient peaks outside the nearest neighbour and draws the
    particles into pairs. Pressure pushes particles APART: ∇W(r) points from i towards j
    (W falls with distance), so -∇W points away from j. Symmetric in i and j, so a_ij = -a_ji
    and Σ m a conserves momentum. Returns a vec2."""
    todo("the symmetric pressure acceleration with q = p/ρ² of both particles and the Wendland C2 gradient (equal "
         "and opposite pairs)")
    return r

# The lab's numeric questions (LAB.md): replace each None by your number. The grader compares
# each with the value the lesson computes (within ±2% unless the line says otherwise).
ANSWERS = {
    "still_density_error":  None,  # the density error δ at the bottom of the still column, task 3
    "cfl_dt_limit":         None,  # the CFL limit 0.4 h/c_s of the 400-particle dam break, task 5 (s)
}
