"""The picture's field: the liquid's surface as an implicit function, the level set c(x) = 1/2 of
the volume fraction of beer (and of foam)."""
import taichi as ti

import sandbox
from .formulas import FOAM, volume_fraction
from .neighbours import cell_window

vec2 = sandbox.vec2


@ti.kernel
def liquid_field(x: ti.types.ndarray(), kind: ti.types.ndarray(),
                 birth: ti.types.ndarray(), pouring: ti.template(), t: float,
                 cell_start: ti.types.ndarray(), order: ti.types.ndarray(),
                 x0: float, y0: float, nx: int, ny: int,
                 beer: ti.types.ndarray(), foam: ti.types.ndarray(),
                 ox: float, oy: float, spacing: float, m: float, h: float, rho0: float):
    """At each node of the picture's grid, the volume fractions c(x) = Σ_j (m/ρ0) W_poly6(x - x_j)
    of beer and of foam: ~1 inside, 0 outside, their level set c = 1/2 is the liquid's surface
    (the lecture's implicit modelling)."""
    for u, w in beer:
        p = vec2(ox + u * spacing, oy + w * spacing)
        c_beer, c_foam = 0.0, 0.0
        a0, a1, b0, b1 = cell_window(p, x0, y0, h, nx, ny)
        for a in range(a0, a1):
            for b in range(b0, b1):
                c = a * ny + b
                for k in range(cell_start[c], cell_start[c + 1]):
                    j = order[k]
                    r = p - x[j]
                    share = volume_fraction(m, rho0, r.dot(r), h)
                    if kind[j] == FOAM:
                        c_foam += share
                    else:
                        c_beer += share
        beer[u, w] = c_beer
        foam[u, w] = c_foam
