"""Control: the exercise stubs of fem with only their todo() lines deleted, the placeholder
returns kept: functions that do nothing. Expected score: 0.

Lab exercises for the fem lesson: write these four functions.

Each has the signature of the lesson's own function (``lame`` and ``piola_stress`` in
``lessons/fem/materials.py``, ``deformation_gradient`` and ``corner_force`` in
``lessons/fem/elements.py``); keep the ``@ti.func`` decorators and return what the docstrings say.
Check your work with

    sandbox grade fem exercise.py                          # unit checks, then scene checks
    sandbox render fem --with exercise.py                  # the cantilever, with your forces
    sandbox render fem --scene crush --with exercise.py    # inverted triangles, your neo-Hookean

Write ``float``, ``vec2`` and ``mat2`` (below), never ``ti.f32``: the grader runs in f64. LAB.md has the tasks.
"""
import taichi as ti

import sandbox
# For exercise 3: the material numbers, J₀, the cofactor C(F) = J F⁻ᵀ, the polar rotation R of
# F = R S, and h'(J) of neo-Hookean's volume term (its continuation below J₀ included).
from lessons.fem.materials import (COROTATED, J_EXTEND, LINEAR, STVK, cofactor,  # noqa: F401
                                   neo_hookean_volume, polar_rotation)

mat2 = sandbox.mat2
vec2 = sandbox.vec2


def lame(youngs, poisson):
    """Exercise 1 (plain Python). The Lamé parameters from Young's modulus E and Poisson's ratio ν:

        μ = E / (2 (1 + ν)),   λ = E ν / ((1 + ν)(1 − 2ν))

    Returns (μ, λ), in that order."""
    return youngs, youngs


@ti.func
def deformation_gradient(x0, x1, x2, Dm_inv):
    """Exercise 2. The deformation gradient of a triangle with current corners x₀, x₁, x₂ and
    inverse rest shape matrix D_m⁻¹:

        D_s = [x₁ − x₀, x₂ − x₀]   (the edge vectors as COLUMNS),   F = D_s D_m⁻¹

    Returns F, a mat2 (mat2([[a, b], [c, d]]) lists rows)."""
    return Dm_inv


@ti.func
def piola_stress(F, material: ti.template(), mu: float, lam: float):
    """Exercise 3. The first Piola–Kirchhoff stress P(F) = ∂Ψ/∂F of the material. Linear and
    corotated are written for you; write StVK and neo-Hookean (J = det F, I the identity):

    stvk         P = F (2μ E + λ tr(E) I),   E = (FᵀF − I)/2 the Green strain
    neo_hookean  P = μ (F − F⁻ᵀ) + λ ln(J) F⁻ᵀ   for J >= J_EXTEND (= 0.2)

    ln J has no value at J <= 0 and F⁻ᵀ none at J = 0, so the lesson continues the volume term
    below J_EXTEND by its Taylor polynomial. Write the same stress as P = μ F + h'(J) C(F), with
    C(F) = J F⁻ᵀ = cofactor(F) and ``_, h1, _ = neo_hookean_volume(J, mu, lam)`` for h'(J): the
    two agree for J >= J_EXTEND (check it on paper: h'(J) = (λ ln J − μ)/J there), and only the
    second is defined for an inverted triangle.

    Returns P, a mat2."""
    I = mat2([[1.0, 0.0], [0.0, 1.0]])
    P = mat2(0.0)
    if ti.static(material == LINEAR):
        eps = 0.5 * (F + F.transpose()) - I
        P = 2.0 * mu * eps + lam * eps.trace() * I
    elif ti.static(material == COROTATED):
        R, _, _ = polar_rotation(F)
        P = 2.0 * mu * (F - R) + lam * (F.determinant() - 1.0) * cofactor(F)
    elif ti.static(material == STVK):
        pass
    else:
        pass
    return P


@ti.func
def corner_force(P, Dm_inv, W: float, corner):
    """Exercise 4. The elastic force of a triangle (rest area W) on its corner ``corner`` (0, 1
    or 2), from its stress P:

        H = [f₁ f₂] = −W P D_m⁻ᵀ   (f₁, f₂ the columns of H),   f₀ = −f₁ − f₂

    so the three forces of a triangle sum to zero. Returns f_corner, a vec2 (H[0, 1] is row 0,
    column 1)."""
    return vec2(0.0)
