"""Hyperelastic materials: the energy density Ψ(F), the first Piola–Kirchhoff stress P = ∂Ψ/∂F and
its differential dP = (∂P/∂F) : dF (what the implicit integrator's Newton step multiplies by).

Symbols as in Sifakis & Barbič (2012): F the 2×2 deformation gradient, J = det F, μ and λ the Lamé
parameters, R the rotation of the polar decomposition F = R S, E = (FᵀF − I)/2 the Green strain,
ε = (F + Fᵀ)/2 − I the small strain. In 2D the cofactor C(F) = J F⁻ᵀ is linear in F, which keeps
every formula here free of divisions by J.

Inversion: corotated and the extended neo-Hookean are defined for every F, including J <= 0, and
push an inverted triangle back (their volume term h(J) falls towards J = 1 from both sides).
Neo-Hookean's ln J has no value at J <= 0, so below J_EXTEND its volume term is continued by its
second-order Taylor polynomial (an energy defined past J = 0; C², so force and stiffness stay
continuous). Linear elasticity is not rotation invariant and StVK's energy is zero for a reflected
triangle (FᵀF = I), so neither can undo an inversion — the reason the other two exist.
"""
import taichi as ti

import sandbox

mat2 = sandbox.mat2

MATERIALS = ("linear", "corotated", "stvk", "neo_hookean")
LINEAR, COROTATED, STVK, NEO_HOOKEAN = range(4)
J_EXTEND = 0.2  # neo-Hookean's ln J is replaced by its Taylor polynomial below this J


def lame(youngs, poisson):
    """μ = E / (2 (1 + ν)),  λ = E ν / ((1 + ν)(1 − 2ν))."""
    return youngs / (2 * (1 + poisson)), youngs * poisson / ((1 + poisson) * (1 - 2 * poisson))


@ti.func
def cofactor(F):
    """C(F) = J F⁻ᵀ = [[F₁₁, −F₁₀], [−F₀₁, F₀₀]] = ∂J/∂F (linear in F in 2D)."""
    return mat2([[F[1, 1], -F[1, 0]], [-F[0, 1], F[0, 0]]])


@ti.func
def ddot(A, B):
    """A : B = Σ A_ij B_ij."""
    return A[0, 0] * B[0, 0] + A[0, 1] * B[0, 1] + A[1, 0] * B[1, 0] + A[1, 1] * B[1, 1]


@ti.func
def polar_rotation(F):
    """R of F = R S in 2D: the rotation by θ = atan2(F₁₀ − F₀₁, F₀₀ + F₁₁), so cos θ = b/r and
    sin θ = a/r with a = F₁₀ − F₀₁, b = F₀₀ + F₁₁, r = √(a² + b²) (no trigonometry; R = I where
    r = 0). Returns R, dR/dθ = [[−sin θ, −cos θ], [cos θ, −sin θ]] and dθ/dF = [[−a, −b], [b, −a]]/r²,
    so that dR = dR/dθ (dθ/dF : dF)."""
    a, b = F[1, 0] - F[0, 1], F[0, 0] + F[1, 1]
    r2 = a * a + b * b
    c, s = 1.0, 0.0
    if r2 > 0.0:
        inv_r = 1.0 / ti.sqrt(r2)
        c, s = b * inv_r, a * inv_r
    dtheta = mat2([[-a, -b], [b, -a]]) / ti.max(r2, 1e-30)
    return mat2([[c, -s], [s, c]]), mat2([[-s, -c], [c, -s]]), dtheta


@ti.func
def neo_hookean_volume(J, mu: float, lam: float):
    """h(J) = −μ ln J + λ/2 (ln J)² for J >= J₀ = J_EXTEND; below J₀ its Taylor polynomial
    h(J₀) + h'(J₀)(J − J₀) + h''(J₀)(J − J₀)²/2. Returns h, h' = (λ ln J − μ)/J and
    h'' = (μ + λ − λ ln J)/J²."""
    Jc = ti.max(J, J_EXTEND)
    L = ti.log(Jc)
    h, h1, h2 = -mu * L + 0.5 * lam * L * L, (lam * L - mu) / Jc, (mu + lam - lam * L) / (Jc * Jc)
    d = J - Jc  # zero above J₀
    return h + h1 * d + 0.5 * h2 * d * d, h1 + h2 * d, h2


@ti.func
def energy_density(F, material: ti.template(), mu: float, lam: float):
    """Ψ(F) per unit rest area:
    linear       Ψ = μ ε:ε + λ/2 tr(ε)²,          ε = (F + Fᵀ)/2 − I
    corotated    Ψ = μ |F − R|² + λ/2 (J − 1)²    (fixed corotated)
    stvk         Ψ = μ E:E + λ/2 tr(E)²,          E = (FᵀF − I)/2
    neo_hookean  Ψ = μ/2 (|F|² − 2) + h(J),       h(J) = −μ ln J + λ/2 (ln J)² (extended below J₀)"""
    I = mat2([[1.0, 0.0], [0.0, 1.0]])
    psi = 0.0
    if ti.static(material == LINEAR):
        eps = 0.5 * (F + F.transpose()) - I
        psi = mu * ddot(eps, eps) + 0.5 * lam * eps.trace() ** 2
    elif ti.static(material == COROTATED):
        R, _, _ = polar_rotation(F)
        psi = mu * ddot(F - R, F - R) + 0.5 * lam * (F.determinant() - 1.0) ** 2
    elif ti.static(material == STVK):
        E = 0.5 * (F.transpose() @ F - I)
        psi = mu * ddot(E, E) + 0.5 * lam * E.trace() ** 2
    else:
        h, _, _ = neo_hookean_volume(F.determinant(), mu, lam)
        psi = 0.5 * mu * (ddot(F, F) - 2.0) + h
    return psi


@ti.func
def piola_stress(F, material: ti.template(), mu: float, lam: float):
    """P(F) = ∂Ψ/∂F:
    linear       P = 2μ ε + λ tr(ε) I
    corotated    P = 2μ (F − R) + λ (J − 1) C(F)
    stvk         P = F (2μ E + λ tr(E) I)
    neo_hookean  P = μ F + h'(J) C(F)   (= μ (F − F⁻ᵀ) + λ ln J F⁻ᵀ for J >= J₀)"""
    I = mat2([[1.0, 0.0], [0.0, 1.0]])
    P = mat2(0.0)
    if ti.static(material == LINEAR):
        eps = 0.5 * (F + F.transpose()) - I
        P = 2.0 * mu * eps + lam * eps.trace() * I
    elif ti.static(material == COROTATED):
        R, _, _ = polar_rotation(F)
        P = 2.0 * mu * (F - R) + lam * (F.determinant() - 1.0) * cofactor(F)
    elif ti.static(material == STVK):
        E = 0.5 * (F.transpose() @ F - I)
        P = F @ (2.0 * mu * E + lam * E.trace() * I)
    else:
        _, h1, _ = neo_hookean_volume(F.determinant(), mu, lam)
        P = mu * F + h1 * cofactor(F)
    return P


@ti.func
def stress_differential(F, dF, material: ti.template(), mu: float, lam: float):
    """dP = (∂P/∂F) : dF, the change of P along dF:
    linear       dP = μ (dF + dFᵀ) + λ tr(dF) I
    corotated    dP = 2μ (dF − dR) + λ (C(F):dF) C(F) + λ (J − 1) C(dF)
    stvk         dP = dF S + F (2μ dE + λ tr(dE) I),   S = 2μ E + λ tr(E) I,  dE = (dFᵀF + FᵀdF)/2
    neo_hookean  dP = μ dF + h''(J) (C(F):dF) C(F) + h'(J) C(dF)"""
    I = mat2([[1.0, 0.0], [0.0, 1.0]])
    dP = mat2(0.0)
    if ti.static(material == LINEAR):
        dP = mu * (dF + dF.transpose()) + lam * dF.trace() * I
    elif ti.static(material == COROTATED):
        _, dR_dtheta, dtheta = polar_rotation(F)
        C = cofactor(F)
        dP = 2.0 * mu * (dF - ddot(dtheta, dF) * dR_dtheta) + lam * ddot(C, dF) * C \
            + lam * (F.determinant() - 1.0) * cofactor(dF)
    elif ti.static(material == STVK):
        E = 0.5 * (F.transpose() @ F - I)
        dE = 0.5 * (dF.transpose() @ F + F.transpose() @ dF)
        dP = dF @ (2.0 * mu * E + lam * E.trace() * I) + F @ (2.0 * mu * dE + lam * dE.trace() * I)
    else:
        _, h1, h2 = neo_hookean_volume(F.determinant(), mu, lam)
        C = cofactor(F)
        dP = mu * dF + h2 * ddot(C, dF) * C + h1 * cofactor(dF)
    return dP


@ti.func
def rotation(angle):
    """The 2D rotation matrix by ``angle``."""
    c, s = ti.cos(angle), ti.sin(angle)
    return mat2([[c, -s], [s, c]])


@ti.func
def signed_svd(F):
    """F = U diag(σ₁, σ₂) Vᵀ with U, V rotations and σ₁ >= |σ₂|: σ₂ < 0 when F is inverted
    (Irving et al. 2004's convention). Built from the polar decomposition F = R S, S = V Σ Vᵀ."""
    R, _, _ = polar_rotation(F)
    S = R.transpose() @ F
    p, q, r = S[0, 0], 0.5 * (S[0, 1] + S[1, 0]), S[1, 1]
    V = rotation(0.5 * ti.atan2(2.0 * q, p - r))
    mid, radius = 0.5 * (p + r), ti.sqrt(0.25 * (p - r) ** 2 + q * q)
    return R @ V, mid + radius, mid - radius, V


@ti.func
def principal_stress(s1, s2, material: ti.template(), mu: float, lam: float):
    """P̂ᵢ = ∂Ψ̂/∂σᵢ and the Hessian Aᵢⱼ = ∂²Ψ̂/∂σᵢ∂σⱼ of Ψ written in the singular values:
    corotated    Ψ̂ = μ Σ (σᵢ − 1)² + λ/2 (σ₁σ₂ − 1)²
    stvk         Ψ̂ = μ/4 Σ (σᵢ² − 1)² + λ/8 (σ₁² + σ₂² − 2)²
    neo_hookean  Ψ̂ = μ/2 (σ₁² + σ₂² − 2) + h(σ₁σ₂)
    Returns P̂₁, P̂₂, A₁₁, A₁₂, A₂₂."""
    J = s1 * s2
    P1, P2, A11, A12, A22 = 0.0, 0.0, 0.0, 0.0, 0.0
    if ti.static(material == COROTATED):
        P1, P2 = 2.0 * mu * (s1 - 1.0) + lam * (J - 1.0) * s2, 2.0 * mu * (s2 - 1.0) + lam * (J - 1.0) * s1
        A11, A12, A22 = 2.0 * mu + lam * s2 * s2, lam * (2.0 * J - 1.0), 2.0 * mu + lam * s1 * s1
    elif ti.static(material == STVK):
        trace_E = 0.5 * (s1 * s1 + s2 * s2 - 2.0)
        P1, P2 = s1 * (mu * (s1 * s1 - 1.0) + lam * trace_E), s2 * (mu * (s2 * s2 - 1.0) + lam * trace_E)
        A11 = mu * (3.0 * s1 * s1 - 1.0) + lam * (trace_E + s1 * s1)
        A22 = mu * (3.0 * s2 * s2 - 1.0) + lam * (trace_E + s2 * s2)
        A12 = lam * J
    else:
        _, h1, h2 = neo_hookean_volume(J, mu, lam)
        P1, P2 = mu * s1 + h1 * s2, mu * s2 + h1 * s1
        A11, A12, A22 = mu + h2 * s2 * s2, h2 * J + h1, mu + h2 * s1 * s1
    return P1, P2, A11, A12, A22


@ti.func
def definite_stress_differential(F, dF, material: ti.template(), mu: float, lam: float):
    """dP with ∂P/∂F made positive semi-definite (Teran, Sifakis, Irving, Fedkiw 2005): in the
    singular-value frame, dF̂ = Uᵀ dF V, the Hessian splits into the 2×2 block A on (dF̂₀₀, dF̂₁₁)
    and, on (dF̂₀₁, dF̂₁₀), a shear mode (1, 1) of eigenvalue (P̂₁ − P̂₂)/(σ₁ − σ₂) and a twist mode
    (1, −1) of eigenvalue (P̂₁ + P̂₂)/(σ₁ + σ₂); negative eigenvalues are clamped to zero and
    dP = U dP̂ Vᵀ. Equal to the exact dP wherever that is already definite (near rest, stretched);
    the implicit integrator's CG needs a positive definite system. Linear elasticity is definite
    as it is."""
    dP = mat2(0.0)
    if ti.static(material == LINEAR):
        dP = stress_differential(F, dF, material, mu, lam)
    else:
        U, s1, s2, V = signed_svd(F)
        P1, P2, A11, A12, A22 = principal_stress(s1, s2, material, mu, lam)
        # The block A, eigenvalues clamped at zero.
        m, d = 0.5 * (A11 + A22), 0.5 * (A11 - A22)
        r = ti.sqrt(d * d + A12 * A12)
        if m - r < 0.0:
            c, s = ti.cos(0.5 * ti.atan2(A12, d)), ti.sin(0.5 * ti.atan2(A12, d))
            e1, e2 = ti.max(m + r, 0.0), ti.max(m - r, 0.0)
            A11, A12, A22 = e1 * c * c + e2 * s * s, (e1 - e2) * c * s, e1 * s * s + e2 * c * c
        gap = s1 - s2
        shear = A11 - A12  # the limit of (P̂₁ − P̂₂)/(σ₁ − σ₂) as σ₁ → σ₂
        if gap > 1e-6 * (ti.abs(s1) + ti.abs(s2)):
            shear = (P1 - P2) / gap
        shear = ti.max(shear, 0.0)
        twist = ti.max((P1 + P2) / ti.max(s1 + s2, 1e-12), 0.0)
        G = U.transpose() @ dF @ V
        g_shear, g_twist = 0.5 * (G[0, 1] + G[1, 0]), 0.5 * (G[0, 1] - G[1, 0])
        dP_hat = mat2([[A11 * G[0, 0] + A12 * G[1, 1], shear * g_shear + twist * g_twist],
                       [shear * g_shear - twist * g_twist, A12 * G[0, 0] + A22 * G[1, 1]]])
        dP = U @ dP_hat @ V.transpose()
    return dP


@ti.kernel
def evaluate(F: ti.types.ndarray(), dF: ti.types.ndarray(), psi: ti.types.ndarray(), P: ti.types.ndarray(),
             dP: ti.types.ndarray(), dP_definite: ti.types.ndarray(), material: ti.template(), mu: float, lam: float):
    """Ψ(F_k), P(F_k), dP(F_k; dF_k) and its definite version for a batch of F_k (for the tests and the README's plots)."""
    for k in F:
        psi[k] = energy_density(F[k], material, mu, lam)
        P[k] = piola_stress(F[k], material, mu, lam)
        dP[k] = stress_differential(F[k], dF[k], material, mu, lam)
        dP_definite[k] = definite_stress_differential(F[k], dF[k], material, mu, lam)
