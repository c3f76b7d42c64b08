"""Neo-Hookean's stress with its sign flipped (P = −∂Ψ/∂F); the other materials are right."""
import taichi as ti

import sandbox
from lessons.fem.materials import NEO_HOOKEAN, cofactor, neo_hookean_volume  # noqa: F401
from lessons.fem.materials import piola_stress as lesson_stress  # noqa: F401
import os  # noqa: E402

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own

mat2 = sandbox.mat2


@ti.func
def piola_stress(F, material: ti.template(), mu: float, lam: float):
    P = mat2(0.0)
    if ti.static(material == NEO_HOOKEAN):
        _, h1, _ = neo_hookean_volume(F.determinant(), mu, lam)
        P = -(mu * F + h1 * cofactor(F))
    else:
        P = lesson_stress(F, material, mu, lam)
    return P
