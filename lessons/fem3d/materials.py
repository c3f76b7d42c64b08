"""Hyperelastic materials in 3D: the energy density Ψ(F) and the first Piola–Kirchhoff stress
P = ∂Ψ/∂F, each in one function.

Symbols as in Sifakis & Barbič (2012): F the 3×3 deformation gradient, J = det F, μ and λ the Lamé
parameters, R the rotation of the polar decomposition F = R S, E = (FᵀF − I)/2 the Green strain,
ε = (F + Fᵀ)/2 − I the small strain, and C(F) = ∂J/∂F = J F⁻ᵀ the cofactor matrix, whose columns
are cross products of F's columns (c₀ = f₁ × f₂, c₁ = f₂ × f₀, c₂ = f₀ × f₁): no division by J.

Inversion: the polar rotation comes from the SVD F = U Σ Vᵀ with U and V made rotations, the sign
of det F moved onto the smallest singular value (Irving, Teran & Fedkiw 2004), so R = U Vᵀ is a
rotation even for an inverted element and the corotated energy μ|F − R|² + λ/2 (J − 1)² pushes it
back. Neo-Hookean's ln J has no value at J <= 0; below J_EXTEND its volume term is continued by its
second-order Taylor polynomial, an energy defined past J = 0 (the 2D lesson's choice). Linear
elasticity is not rotation invariant, and StVK's energy vanishes for a reflection and fades as an
element flattens: neither is built to undo an inversion.
"""
import taichi as ti

import sandbox

MATERIALS = ("linear", "corotated", "stvk", "neo_hookean")
LINEAR, COROTATED, STVK, NEO_HOOKEAN = range(4)
J_EXTEND = 0.2  # neo-Hookean's ln J is replaced by its Taylor polynomial below this J


def lame(youngs, poisson):
    """μ = E / (2 (1 + ν)),  λ = E ν / ((1 + ν)(1 − 2ν))."""
    return youngs / (2 * (1 + poisson)), youngs * poisson / ((1 + poisson) * (1 - 2 * poisson))


@ti.func
def identity():
    return sandbox.mat3([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


@ti.func
def cofactor(F):
    """C(F) = ∂J/∂F = J F⁻ᵀ, columns c₀ = f₁ × f₂, c₁ = f₂ × f₀, c₂ = f₀ × f₁ (fᵢ the columns of F)."""
    f0 = ti.Vector([F[0, 0], F[1, 0], F[2, 0]])
    f1 = ti.Vector([F[0, 1], F[1, 1], F[2, 1]])
    f2 = ti.Vector([F[0, 2], F[1, 2], F[2, 2]])
    c0, c1, c2 = f1.cross(f2), f2.cross(f0), f0.cross(f1)
    return sandbox.mat3([[c0.x, c1.x, c2.x], [c0.y, c1.y, c2.y], [c0.z, c1.z, c2.z]])


@ti.func
def ddot(A, B):
    """A : B = Σ A_ij B_ij."""
    return (A * B).sum()


@ti.func
def polar_rotation(F):
    """R of F = R S: R = U Vᵀ from the SVD F = U Σ Vᵀ (ti.svd), with U and V turned into
    rotations (a reflection's sign moved onto Σ's last entry), so R is a rotation for any F."""
    U, sig, V = ti.svd(F)
    if U.determinant() < 0.0:
        for i in ti.static(range(3)):
            U[i, 2] = -U[i, 2]
    if V.determinant() < 0.0:
        for i in ti.static(range(3)):
            V[i, 2] = -V[i, 2]
    return U @ V.transpose()


@ti.func
def neo_hookean_volume(J, mu: float, lam: float):
    """h(J) = −μ ln J + λ/2 (ln J)² for J >= J₀ = J_EXTEND; below J₀ its Taylor polynomial
    h(J₀) + h'(J₀)(J − J₀) + h''(J₀)(J − J₀)²/2. Returns h and h' = (λ ln J − μ)/J."""
    Jc = ti.max(J, J_EXTEND)
    L = ti.log(Jc)
    h, h1, h2 = -mu * L + 0.5 * lam * L * L, (lam * L - mu) / Jc, (mu + lam - lam * L) / (Jc * Jc)
    d = J - Jc  # zero above J₀
    return h + h1 * d + 0.5 * h2 * d * d, h1 + h2 * d


@ti.func
def energy_density(F, material: ti.template(), mu: float, lam: float):
    """Ψ(F) per unit rest volume:
    linear       Ψ = μ ε:ε + λ/2 tr(ε)²,          ε = (F + Fᵀ)/2 − I
    corotated    Ψ = μ |F − R|² + λ/2 (J − 1)²    (fixed corotated)
    stvk         Ψ = μ E:E + λ/2 tr(E)²,          E = (FᵀF − I)/2
    neo_hookean  Ψ = μ/2 (|F|² − 3) + h(J),       h(J) = −μ ln J + λ/2 (ln J)² (extended below J₀)"""
    I = identity()
    psi = 0.0
    if ti.static(material == LINEAR):
        eps = 0.5 * (F + F.transpose()) - I
        psi = mu * ddot(eps, eps) + 0.5 * lam * eps.trace() ** 2
    elif ti.static(material == COROTATED):
        R = polar_rotation(F)
        psi = mu * ddot(F - R, F - R) + 0.5 * lam * (F.determinant() - 1.0) ** 2
    elif ti.static(material == STVK):
        E = 0.5 * (F.transpose() @ F - I)
        psi = mu * ddot(E, E) + 0.5 * lam * E.trace() ** 2
    else:
        h, _ = neo_hookean_volume(F.determinant(), mu, lam)
        psi = 0.5 * mu * (ddot(F, F) - 3.0) + h
    return psi


@ti.func
def piola_stress(F, material: ti.template(), mu: float, lam: float):
    """P(F) = ∂Ψ/∂F:
    linear       P = 2μ ε + λ tr(ε) I
    corotated    P = 2μ (F − R) + λ (J − 1) C(F)
    stvk         P = F (2μ E + λ tr(E) I)
    neo_hookean  P = μ F + h'(J) C(F)   (= μ (F − F⁻ᵀ) + λ ln J F⁻ᵀ for J >= J₀)"""
    I = identity()
    P = sandbox.mat3(0.0)
    if ti.static(material == LINEAR):
        eps = 0.5 * (F + F.transpose()) - I
        P = 2.0 * mu * eps + lam * eps.trace() * I
    elif ti.static(material == COROTATED):
        P = 2.0 * mu * (F - polar_rotation(F)) + lam * (F.determinant() - 1.0) * cofactor(F)
    elif ti.static(material == STVK):
        E = 0.5 * (F.transpose() @ F - I)
        P = F @ (2.0 * mu * E + lam * E.trace() * I)
    else:
        _, h1 = neo_hookean_volume(F.determinant(), mu, lam)
        P = mu * F + h1 * cofactor(F)
    return P


@ti.kernel
def evaluate(F: ti.types.ndarray(), psi: ti.types.ndarray(), P: ti.types.ndarray(), material: ti.template(),
             mu: float, lam: float):
    """Ψ(F_k) and P(F_k) for a batch of F_k (for the tests)."""
    for k in F:
        psi[k] = energy_density(F[k], material, mu, lam)
        P[k] = piola_stress(F[k], material, mu, lam)
