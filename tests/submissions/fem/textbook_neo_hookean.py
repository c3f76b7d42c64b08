"""Neo-Hookean straight from the textbook, P = μ(F − F⁻ᵀ) + λ ln(J) F⁻ᵀ, without the lesson's
continuation below J_EXTEND: NaN once a triangle is flattened to J <= 0."""
import taichi as ti

import sandbox
from lessons.fem.materials import NEO_HOOKEAN  # noqa: F401
from lessons.fem.materials import piola_stress as lesson_stress  # noqa: F401
import os  # noqa: E402

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own

mat2 = sandbox.mat2


@ti.func
def piola_stress(F, material: ti.template(), mu: float, lam: float):
    P = mat2(0.0)
    if ti.static(material == NEO_HOOKEAN):
        F_inv_T = F.inverse().transpose()
        P = mu * (F - F_inv_T) + lam * ti.log(F.determinant()) * F_inv_T
    else:
        P = lesson_stress(F, material, mu, lam)
    return P
