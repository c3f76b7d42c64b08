"""The position-based solvers: predict -> project the density constraints -> v = (x* - x)/dt.

    pbf     (Macklin & Müller 2013)   predict -> Jacobi iterations [λ_i; Δx_i] -> v = (x* - x)/dt -> XSPH
    pbf_gs  the same constraints      predict -> Gauss-Seidel sweeps [λ_i, move i and its neighbours] -> v
    ddr     (Clavet et al. 2005)      predict -> relaxation sweeps [ρ_i, ρ_near,i, move i and its neighbours] -> v

The kernels loop over particles and gather over the substep's neighbour list; every parallel update
that reads neighbours writes into a second buffer (Jacobi). The sweeps, which move a particle's
neighbours too, give each thread whole columns of cells, three passes of columns three apart, so
that no two threads of one pass reach the same particle; the loops run over the slots of the sort
and start a column at its first slot (neighbours.column_head), so the threads share the columns by
the particles in them. Nothing is scattered with float atomics, so results do not depend on thread
timing.
"""
import taichi as ti

import sandbox
from .formulas import (BEER, FOAM, buoyant_gravity, damped, ddr_densities, ddr_displacement, gravity_on,
                       is_active, kept_in_planes, pbf_density_lambda, pbf_gradient, raise_to, volume_fraction,
                       wall_density_gradient, xsph_velocity)
from .neighbours import column_head
from .smoothing import glass_planes, keep_in_glass

vec2 = sandbox.vec2


@ti.kernel
def predict(x: ti.types.ndarray(), v: ti.types.ndarray(), kind: ti.types.ndarray(),
            birth: ti.types.ndarray(), pouring: ti.template(), t: float, x_pred: ti.types.ndarray(),
            submerged: ti.types.ndarray(), foam: ti.template(),
            dt: float, gx: float, gy: float, foam_weight: float, margin: float,
            walls: ti.template(), hb: float, slope: float, height: float,
            drag_index: int, drag_x: float, drag_y: float):
    """x* = x + dt (v + dt g_i), kept in the glass."""
    for i in x:
        xp = x[i]
        if is_active(birth, pouring, i, t):
            g = gravity_on(kind[i], gx, gy, foam_weight)
            if ti.static(foam):
                if kind[i] == FOAM:
                    g = buoyant_gravity(gx, gy, foam_weight, submerged[i])
            vp = v[i] + dt * g
            xp = x[i] + dt * vp
            if i == drag_index:
                xp = vec2(drag_x, drag_y)
            if ti.static(walls):
                xp, vp = keep_in_glass(xp, vp, margin, hb, slope, height)
        x_pred[i] = xp


@ti.kernel
def finish_step(x: ti.types.ndarray(), v: ti.types.ndarray(), kind: ti.types.ndarray(),
                birth: ti.types.ndarray(), pouring: ti.template(), t: float,
                nbr: ti.types.ndarray(), nbr_count: ti.types.ndarray(),
                x_pred: ti.types.ndarray(), v_tmp: ti.types.ndarray(), stats: ti.types.ndarray(),
                decay_at: ti.types.ndarray(), submerged: ti.types.ndarray(), foam: ti.template(),
                dt: float, m: float, h: float, rho0: float, xsph: float):
    """v = (x* - x)/dt, smoothed by XSPH; x = x*; for foam, the beer fraction c around it."""
    for i in x:
        if i == 0:
            stats[0], stats[1] = 0.0, 0.0
        v_tmp[i] = v[i]
        if is_active(birth, pouring, i, t):
            v_tmp[i] = (x_pred[i] - x[i]) / dt
            if ti.static(foam):
                # Here, not below, where the other particles read the kinds of their neighbours.
                if kind[i] == FOAM and t + dt >= decay_at[i]:
                    kind[i] = BEER
    for i in x:
        if is_active(birth, pouring, i, t):
            vi = v_tmp[i]
            dv = vec2(0.0, 0.0)
            beer = 0.0
            if ti.static(foam):
                if kind[i] == BEER:
                    beer = volume_fraction(m, rho0, 0.0, h)  # its own share
            for n in range(ti.min(nbr_count[i], nbr.shape[1])):
                j = nbr[i, n]
                r = x_pred[i] - x_pred[j]
                dv += xsph_velocity(xsph, m, rho0, vi, v_tmp[j], r.dot(r), h)
                if ti.static(foam):
                    if kind[j] == BEER:
                        beer += volume_fraction(m, rho0, r.dot(r), h)
            if ti.static(foam):
                submerged[i] = beer
            v[i] = vi + dv
            x[i] = x_pred[i]
            raise_to(stats, 0, v[i].norm())



@ti.kernel
def damp(v: ti.types.ndarray(), factor: float):
    """Every velocity damped, v ← f v."""
    for i in v:
        v[i] = damped(v[i], factor)




# -- PBF ---------------------------------------------------------------------------------------------
@ti.kernel
def pbf_lambda(x_pred: ti.types.ndarray(), birth: ti.types.ndarray(), pouring: ti.template(), t: float,
               nbr: ti.types.ndarray(), nbr_count: ti.types.ndarray(),
               rho: ti.types.ndarray(), lam: ti.types.ndarray(),
               m: float, h: float, rho0: float, relaxation: float,
               walls: ti.template(), hb: float, slope: float, height: float):
    """ρ_i and λ_i of every particle (pbf_density_lambda with the spiky gradient), from the
    predicted positions: the Jacobi half of an iteration that pbf_project completes."""
    for i in x_pred:
        if is_active(birth, pouring, i, t):
            rho_i, lam_i, _ = pbf_density_lambda(i, x_pred[i], x_pred, nbr, nbr_count, m, h, rho0, relaxation,
                                                 walls, hb, slope, height, False)
            rho[i] = rho_i
            lam[i] = lam_i


@ti.kernel
def pbf_project(x_pred: ti.types.ndarray(), birth: ti.types.ndarray(), pouring: ti.template(), t: float,
                nbr: ti.types.ndarray(), nbr_count: ti.types.ndarray(),
                lam: ti.types.ndarray(), x_out: ti.types.ndarray(),
                m: float, h: float, rho0: float, omega: float, margin: float,
                walls: ti.template(), hb: float, slope: float, height: float):
    """Δx_i = ω ((m/ρ0) Σ_j (λ_i + λ_j) ∇W_spiky(x_i - x_j) + λ_i ∇ρ_wall/ρ0), kept in the glass;
    ω < 1 under-relaxes the Jacobi sweep, which with ~15 neighbours per particle overshoots."""
    for i in x_pred:
        xi = x_pred[i]
        if is_active(birth, pouring, i, t):
            lam_i = lam[i]
            dx = lam_i * wall_density_gradient(xi, h, rho0, walls, hb, slope, height, False) / rho0
            for n in range(ti.min(nbr_count[i], nbr.shape[1])):
                j = nbr[i, n]
                dx += m / rho0 * (lam_i + lam[j]) * pbf_gradient(xi - x_pred[j], h, False)
            xi += omega * dx
            if ti.static(walls):
                xi, _ = keep_in_glass(xi, vec2(0.0, 0.0), margin, hb, slope, height)
        x_out[i] = xi


@ti.func
def gs_project(i, x_pred: ti.template(), nbr: ti.template(), nbr_count: ti.template(), rho: ti.template(),
               m: float, h: float, rho0: float, relaxation: float, margin: float, walls: ti.template(),
               hb: float, slope: float, height: float):
    """Project particle i's density constraint C_i = max(ρ_i/ρ0 - 1, 0) at once:
    λ = -C_i/(Σ_k |∇_k C_i|² + ε/h²), then x_k += λ ∇_k C_i for i and each neighbour k
    (∇_j C_i = -(m/ρ0) ∇W_poly6(x_i - x_j)), each kept in the glass. The neighbours are the
    substep's list, all in the 3 x 3 cells around i's cell of the sort, so a projection touches
    only the columns of cells next to its own (what lets columns three apart run in parallel)."""
    xi = x_pred[i]
    rho_i, lam, grad_i = pbf_density_lambda(i, xi, x_pred, nbr, nbr_count, m, h, rho0, relaxation, walls, hb,
                                            slope, height, True)
    rho[i] = rho_i
    if lam < 0.0:
        normals, offsets = glass_planes(hb, slope, height)
        for n in range(ti.min(nbr_count[i], nbr.shape[1])):
            j = nbr[i, n]
            r = xi - x_pred[j]
            if r.dot(r) < h * h:
                x_pred[j] = kept_in_planes(x_pred[j] - lam * m / rho0 * pbf_gradient(r, h, True), margin, walls,
                                           normals, offsets)
        x_pred[i] = kept_in_planes(xi + lam * grad_i, margin, walls, normals, offsets)


@ti.kernel
def pbf_sweep(x_pred: ti.types.ndarray(), cell_start: ti.types.ndarray(), order: ti.types.ndarray(),
              slot_column: ti.types.ndarray(),
              nbr: ti.types.ndarray(), nbr_count: ti.types.ndarray(), backwards: int, nx: int, ny: int,
              rho: ti.types.ndarray(), m: float, h: float, rho0: float, relaxation: float, margin: float,
              walls: ti.template(), hb: float, slope: float, height: float):
    """One Gauss-Seidel sweep over the density constraints (gs_project), column of cells by column,
    each column bottom to top: each projection sees the ones below it, so one sweep lifts the whole
    column off the bottom, where a Jacobi sweep moves information one neighbour ring. A projection
    reaches one column either side, so the columns a ≡ 0, 1, 2 (mod 3) are three passes, and within
    a pass the columns run in parallel, each on one thread: no two touch the same particle, so the
    result does not depend on the threads. Every other sweep runs backwards (top to bottom, the
    passes 2, 1, 0: symmetric Gauss-Seidel)."""
    for p in ti.static(range(3)):
        for head in range(order.shape[0]):
            a = column_head(head, slot_column, 3, 2 - p if backwards else p, nx)
            if a >= 0:
                first, last = cell_start[a * ny], cell_start[a * ny + ny]  # the column, bottom to top
                for u in range(last - first):
                    k = last - 1 - u if backwards else first + u
                    gs_project(order[k], x_pred, nbr, nbr_count, rho, m, h, rho0, relaxation, margin,
                               walls, hb, slope, height)



# -- double density relaxation (Clavet, Beaudoin & Poulin 2005) ----------------------------------------
@ti.func
def ddr_relax(i, x_pred: ti.template(), nbr: ti.template(), nbr_count: ti.template(), rho: ti.template(),
              h: float, dt: float, rest: float, k: float, k_near: float, margin: float,
              walls: ti.template(), hb: float, slope: float, height: float):
    """Relax particle i at once (Algorithm 2): its density ρ_i and near-density from the current
    positions, P_i = k (ρ_i - ρ0), P_near,i = k_near ρ_near,i, then each neighbour j moves by
    D_ij/2 and i by -Σ_j D_ij/2, each kept in the glass."""
    xi = x_pred[i]
    count = ti.min(nbr_count[i], nbr.shape[1])
    rho_i, near_i = 0.0, 0.0
    for n in range(count):
        r = x_pred[nbr[i, n]] - xi
        w, w_near = ddr_densities(r.dot(r), h)
        rho_i += w
        near_i += w_near
    rho[i] = rho_i
    pressure, near_pressure = k * (rho_i - rest), k_near * near_i
    normals, offsets = glass_planes(hb, slope, height)
    dx = vec2(0.0, 0.0)
    for n in range(count):
        j = nbr[i, n]
        d = ddr_displacement(pressure, near_pressure, x_pred[j] - xi, h, dt)
        x_pred[j] = kept_in_planes(x_pred[j] + 0.5 * d, margin, walls, normals, offsets)
        dx -= 0.5 * d
    x_pred[i] = kept_in_planes(xi + dx, margin, walls, normals, offsets)


@ti.kernel
def ddr_sweep(x_pred: ti.types.ndarray(), cell_start: ti.types.ndarray(), order: ti.types.ndarray(),
              slot_column: ti.types.ndarray(),
              nbr: ti.types.ndarray(), nbr_count: ti.types.ndarray(), backwards: int, nx: int, ny: int,
              rho: ti.types.ndarray(), h: float, dt: float, rest: float, k: float, k_near: float,
              margin: float, walls: ti.template(), hb: float, slope: float, height: float):
    """One sweep of double density relaxation in pbf_sweep's order: columns of cells bottom to top,
    columns three apart in parallel (each relaxation moves only i and its listed neighbours)."""
    for p in ti.static(range(3)):
        for head in range(order.shape[0]):
            a = column_head(head, slot_column, 3, 2 - p if backwards else p, nx)
            if a >= 0:
                first, last = cell_start[a * ny], cell_start[a * ny + ny]
                for u in range(last - first):
                    kk = last - 1 - u if backwards else first + u
                    ddr_relax(order[kk], x_pred, nbr, nbr_count, rho, h, dt, rest, k, k_near, margin,
                              walls, hb, slope, height)

