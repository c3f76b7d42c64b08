"""The metrics' per-particle terms: energies, compression, neighbour counts, containment."""
import taichi as ti

import sandbox
from .formulas import density_share, is_active, shepard_density, volume_share, wall_density
from .neighbours import cell_window
from .smoothing import glass_distance, tait_energy

vec2 = sandbox.vec2


@ti.kernel
def measure_terms(x: ti.types.ndarray(), v: ti.types.ndarray(),
                  birth: ti.types.ndarray(), pouring: ti.template(), t: float,
                  cell_start: ti.types.ndarray(), order: ti.types.ndarray(),
                  x0: float, y0: float, nx: int, ny: int,
                  rho: ti.types.ndarray(), out: ti.types.ndarray(),
                  gx: float, gy: float, m: float, h: float, rho0: float, sound_speed: float,
                  walls: ti.template(), hb: float, slope: float, height: float, wendland: ti.template(),
                  shepard: ti.template(), volume: ti.types.ndarray()):
    """Per particle: kinetic ½ m v², potential -m g·x, internal m e(ρ), compression
    max(ρ/ρ0 - 1, 0), neighbour count, outside the glass (1/0), active (1/0); ρ summed with the
    solver's kernel and its share of the glass: Wendland C2 for WCSPH (``wendland``), else poly6;
    with ``shepard`` then normalised as the solver does (shepard_density)."""
    for s in order:  # cell by cell: neighbours shared by consecutive particles stay in cache
        i = order[s]
        for q in ti.static(range(7)):
            out[i, q] = 0.0
        if is_active(birth, pouring, i, t):
            xi = x[i]
            rho_i = wall_density(xi, h, rho0, walls, hb, slope, height, wendland)
            count = 0
            a0, a1, b0, b1 = cell_window(xi, x0, y0, h, nx, ny)
            for a in range(a0, a1):
                for b in range(b0, b1):
                    c = a * ny + b
                    for k in range(cell_start[c], cell_start[c + 1]):
                        j = order[k]
                        r = xi - x[j]
                        r2 = r.dot(r)
                        rho_i += density_share(m, r2, h, wendland)
                        if j != i and r2 < h * h:
                            count += 1
            rho[i] = rho_i
            out[i, 0] = 0.5 * m * v[i].dot(v[i])
            out[i, 1] = -m * vec2(gx, gy).dot(xi)
            out[i, 2] = m * tait_energy(rho_i, rho0, sound_speed)
            out[i, 3] = ti.max(rho_i / rho0 - 1.0, 0.0)
            out[i, 4] = count
            if ti.static(walls):
                # A particle on the glass is inside: allow round-off of the projection.
                out[i, 5] = 1.0 if glass_distance(xi, hb, slope, height) < -1e-9 * height else 0.0
            out[i, 6] = 1.0
    if ti.static(shepard):
        for s in order:  # Σ_j V_j W_ij from the raw densities, then ρ̃ and the terms that use it
            i = order[s]
            if is_active(birth, pouring, i, t):
                xi = x[i]
                volume_i = wall_density(xi, h, rho0, walls, hb, slope, height, True) / rho0
                a0, a1, b0, b1 = cell_window(xi, x0, y0, h, nx, ny)
                for a in range(a0, a1):
                    for b in range(b0, b1):
                        c = a * ny + b
                        for k in range(cell_start[c], cell_start[c + 1]):
                            j = order[k]
                            r = xi - x[j]
                            volume_i += volume_share(m, rho[j], r.dot(r), h)
                volume[i] = volume_i
        for i in range(x.shape[0]):
            if is_active(birth, pouring, i, t):
                rho[i] = shepard_density(rho[i], volume[i])
                out[i, 2] = m * tait_energy(rho[i], rho0, sound_speed)
                out[i, 3] = ti.max(rho[i] / rho0 - 1.0, 0.0)
