"""Bubbles: tracers that ride the beer's smoothed velocity, rise, grow, and pop at the surface,
turning the nearest beer particle into foam."""
import taichi as ti

import sandbox
from .formulas import BEER, FOAM, volume_fraction
from .neighbours import cell_window
from .smoothing import keep_in_glass

vec2 = sandbox.vec2


@ti.func
def hash01(i, n):
    """A deterministic pseudo-random number in [0, 1) from two integers (a 32-bit integer hash)."""
    u = ti.cast(i * 73856093 + n * 19349663 + 83492791, ti.u32)
    u = (u ^ (u >> 16)) * ti.u32(0x45D9F3B)
    u = (u ^ (u >> 16)) * ti.u32(0x45D9F3B)
    u = u ^ (u >> 16)
    return ti.cast(u & ti.u32(0xFFFFFF), float) / 16777216.0


@ti.kernel
def advance_bubbles(bx: ti.types.ndarray(), size: ti.types.ndarray(), spawn: ti.types.ndarray(),
                    target: ti.types.ndarray(), x: ti.types.ndarray(), v: ti.types.ndarray(),
                    kind: ti.types.ndarray(), decay_at: ti.types.ndarray(), foam: ti.template(),
                    birth: ti.types.ndarray(), pouring: ti.template(), t: float, tick: int,
                    cell_start: ti.types.ndarray(), order: ti.types.ndarray(),
                    x0: float, y0: float, nx: int, ny: int,
                    dt: float, gx: float, gy: float, m: float, h: float, rho0: float, foam_life: float,
                    rise: float, growth: float, r0: float, hb: float, slope: float, height: float):
    """Bubbles ride the beer's velocity u = Σ (m/ρ0) v_j W / Σ (m/ρ0) W, rise against gravity at
    ``rise`` and grow at ``growth``; where the beer fraction falls below 1/2 (the surface, the foam)
    they pop, turning the nearest beer particle into foam (with a new life), and start again at the
    bottom of the glass."""
    up = -vec2(gx, gy) / ti.max(vec2(gx, gy).norm(), 1e-12)
    for b in bx:
        p = bx[b]
        share, flow = 0.0, vec2(0.0, 0.0)
        nearest, nearest_r2 = -1, h * h
        a0, a1, b0, b1 = cell_window(p, x0, y0, h, nx, ny)
        for a in range(a0, a1):
            for c2 in range(b0, b1):
                c = a * ny + c2
                for k in range(cell_start[c], cell_start[c + 1]):
                    j = order[k]
                    if kind[j] == BEER:
                        r = p - x[j]
                        w = volume_fraction(m, rho0, r.dot(r), h)
                        share += w
                        flow += w * v[j]
                        if r.dot(r) < nearest_r2:
                            nearest, nearest_r2 = j, r.dot(r)
        target[b] = -1
        if share < 0.5:
            target[b] = nearest
            spawn[b] += 1
            half = hb - 2.0 * r0
            p = vec2((2.0 * hash01(b, spawn[b]) - 1.0) * half, 2.0 * r0 * (1.0 + hash01(spawn[b], b)))
            size[b] = r0
        else:
            p += dt * (flow / share + rise * up)
            size[b] += growth * dt
        p, _ = keep_in_glass(p, vec2(0.0, 0.0), size[b], hb, slope, height)
        bx[b] = p
    for b in bx:
        if ti.static(foam):
            j = target[b]
            if j >= 0:
                # Two bubbles may pick the same particle: both write the same values.
                kind[j] = FOAM
                decay_at[j] = t - foam_life * ti.log(1.0 - 0.999 * hash01(j, tick))

