"""The kernels of the three pressure solvers, the bubbles, the metrics and the rendered field.

Nothing is scattered with float atomics, so results do not depend on thread timing. The kernels
of the position-based solvers loop over particles and gather over neighbours (the 3 x 3 cells of
the grid in neighbours.py), and every parallel update that reads neighbours writes into a second
buffer (Jacobi); their Gauss-Seidel sweeps and WCSPH's pair loops, which write to both particles
of a pair, give each thread whole columns of cells, coloured so that no two threads of one pass
reach the same particle, and add up every sum in a fixed order. Those loops run over the slots of
the sort and start a column at its first slot (neighbours.column_head), so the threads share the
columns by the particles in them.

    wcsph   (Becker & Teschner 2007)  density -> Tait pressure -> forces -> symplectic Euler
    pbf     (Macklin & Müller 2013)   predict -> Jacobi iterations [λ_i; Δx_i] -> v = (x* - x)/dt -> XSPH
    pbf_gs  the same constraints      predict -> Gauss-Seidel sweeps [λ_i, move i and its neighbours] -> v
"""
import taichi as ti

import sandbox
from .kernels import (TINY, glass_distance, glass_planes, keep_in_glass, keep_in_planes, poly6,
                      poly6_gradient, spiky, spiky_gradient, tait_energy, tait_pressure, viscosity_gradient, viscosity_kernel,
                      viscosity_laplacian, wall_fraction, wall_fraction_slope, wall_plane, wendland_c2,
                      wendland_c2_gradient, wendland_wall_fraction, wendland_wall_fraction_slope)
from .neighbours import cell_of, column_head, later_windows, sort_into_cells

vec2 = sandbox.vec2

BEER, FOAM = 0, 1


@ti.func
def is_active(birth: ti.template(), pouring: ti.template(), i, t: float):
    """A particle takes part once it is poured in (always, when nothing is poured)."""
    active = True
    if ti.static(pouring):
        active = birth[i] <= t
    return active


@ti.func
def cell_window(x, x0: float, y0: float, h: float, nx: int, ny: int):
    """The 3 x 3 block of cells around x, clipped to the grid: [a0, a1) x [b0, b1)."""
    ci, cj = cell_of(x, x0, y0, h, nx, ny)
    return ti.max(ci - 1, 0), ti.min(ci + 2, nx), ti.max(cj - 1, 0), ti.min(cj + 2, ny)


@ti.func
def wall_shares(x, h: float, hb: float, slope: float, height: float, wendland: ti.template()):
    """Φ(d_k) and Φ'(d_k) n_k for the four walls at distances d_k = n_k·x - c_k, of WCSPH's kernel
    (Wendland C2) if ``wendland``, else poly6's; both are 0 for d_k >= h (most particles: a wall
    beyond the kernel's reach costs no asin, sine or logarithm)."""
    phi = ti.Vector([0.0, 0.0, 0.0, 0.0], dt=float)
    dphi = ti.Matrix.zero(float, 4, 2)
    for k in ti.static(range(4)):
        n, c = wall_plane(k, hb, slope, height)
        d = n.dot(x) - c
        if d < h:
            slope_k = vec2(0.0, 0.0)
            if ti.static(wendland):
                phi[k] = wendland_wall_fraction(d, h)
                slope_k = wendland_wall_fraction_slope(d, h) * n
            else:
                phi[k] = wall_fraction(d, h)
                slope_k = wall_fraction_slope(d, h) * n
            dphi[k, 0], dphi[k, 1] = slope_k[0], slope_k[1]
    return phi, dphi


@ti.func
def wall_density_and_gradient(x, h: float, rho0: float, walls: ti.template(), hb: float, slope: float,
                              height: float, wendland: ti.template()):
    """ρ_wall = ρ0 (Σ_k Φ(d_k) - Σ_corners Φ(d_a) Φ(d_b)): the kernel mass the glass adds at
    distances d_k from its walls, less the corner quadrants beyond two walls that the sum counts
    twice (Φ(d_a) Φ(d_b) is exact at the corner, 1/4, and vanishes with either factor); and
    ∇ρ_wall = ρ0 (Σ_k Φ'(d_k) n_k - Σ_corners (Φ'(d_a) Φ(d_b) n_a + Φ(d_a) Φ'(d_b) n_b)), pointing
    out of the fluid, towards the glass. The corners are the pairs (bottom or rim) x (a side).
    Φ is the share of the density's kernel: Wendland C2's for WCSPH (``wendland``), poly6's for the
    position-based solvers."""
    rho = 0.0
    g = vec2(0.0, 0.0)
    if ti.static(walls):
        phi, dphi = wall_shares(x, h, hb, slope, height, wendland)
        rho = rho0 * (phi.sum() - (phi[0] + phi[1]) * (phi[2] + phi[3]))
        for k in ti.static(range(4)):
            # d(Φa Φb) = Φa' Φb + Φa Φb'
            other = (phi[2] + phi[3]) if ti.static(k < 2) else (phi[0] + phi[1])
            g += rho0 * (1.0 - other) * vec2(dphi[k, 0], dphi[k, 1])
    return rho, g


@ti.func
def wall_density(x, h: float, rho0: float, walls: ti.template(), hb: float, slope: float, height: float,
                 wendland: ti.template()):
    """ρ_wall alone (see wall_density_and_gradient)."""
    rho, _ = wall_density_and_gradient(x, h, rho0, walls, hb, slope, height, wendland)
    return rho


@ti.func
def wall_density_gradient(x, h: float, rho0: float, walls: ti.template(), hb: float, slope: float,
                          height: float, wendland: ti.template()):
    """∇ρ_wall alone (see wall_density_and_gradient)."""
    _, g = wall_density_and_gradient(x, h, rho0, walls, hb, slope, height, wendland)
    return g


@ti.func
def gravity_on(kind, gx: float, gy: float, foam_weight: float):
    """g_i: gravity, reduced to foam_weight·g for the foam, which the beer's pressure then lifts."""
    g = vec2(gx, gy)
    if kind == FOAM:
        g *= foam_weight
    return g


@ti.func
def buoyant_gravity(gx: float, gy: float, foam_weight: float, submerged: float):
    """g_foam = (1 - c/w) g for the position-based solvers (Archimedes): foam of density w ρ0 where
    a fraction c of its surroundings is beer is pushed up by c ρ0 g per unit volume and pulled down
    by w ρ0 g. In the air (c ~ 0) it falls like everything else; submerged (c ~ 1) it rises at
    (1/w - 1) g; it floats where c = w, on the beer. (Their equal-mass projections push a light
    particle no harder than a heavy one, so buoyancy must be put in; WCSPH gets it from the
    pressure.)"""
    return (1.0 - submerged / foam_weight) * vec2(gx, gy)


@ti.func
def pressure_acceleration(m: float, q_i: float, q_j: float, r, h: float):
    """a_ij = -m (q_i + q_j) ∇W_C2(x_i - x_j), q = p/ρ² (kept per particle: no division per
    pair): a_ij = -m (p_i/ρ_i² + p_j/ρ_j²) ∇W, symmetric in i, j, so a_ij = -a_ji and
    the pressure forces conserve momentum exactly. With the density's own kernel (WCSPH sums ρ with
    Wendland C2) it is exactly -∇ Σ_k m e(ρ_k) / m, so the pressure forces conserve energy too;
    Müller's spiky gradient with another kernel's density would pump energy into the beer, and
    poly6's gradient, which peaks outside the nearest neighbour, draws the particles into pairs."""
    return -m * (q_i + q_j) * wendland_c2_gradient(r, h)


@ti.func
def viscous_acceleration(m: float, mu: float, v_i, rho_i: float, v_j, rho_j: float, r2: float, h: float):
    """a_ij = μ m (v_j - v_i)/(ρ_i ρ_j) ∇²W_visc (Müller's f = μ Σ m_j (v_j - v_i)/ρ_j ∇²W, per unit
    mass and symmetrised, so it too conserves momentum)."""
    return mu * m * (v_j - v_i) / (rho_i * rho_j) * viscosity_laplacian(r2, h)


@ti.func
def wall_pressure_acceleration(q_i: float, grad_wall):
    """a_wall = -p_i/ρ_i² ∇ρ_wall (q_i = p_i/ρ_i²): the glass's share of the density pushes back,
    the force of the internal energy m e(ρ_i) through the wall term of ρ_i (de/dρ = p/ρ²)."""
    return -q_i * grad_wall


@ti.func
def xsph_velocity(c: float, m: float, rho0: float, v_i, v_j, r2: float, h: float):
    """XSPH: Δv_i = c Σ_j (m/ρ0) (v_j - v_i) W_poly6 — a viscosity that stays stable at any step."""
    return c * m / rho0 * (v_j - v_i) * poly6(r2, h)


@ti.func
def pbf_constraint(rho: float, rho0: float):
    """C_i = max(ρ_i/ρ0 - 1, 0): only compression is corrected (a free surface is short of
    neighbours, and pulling it together would clump it)."""
    return ti.max(rho / rho0 - 1.0, 0.0)


# -- WCSPH ------------------------------------------------------------------------------------------
@ti.func
def wcsph_pair_acceleration(m: float, mu: float, q_i: float, q_j: float, v_i, rho_i: float, v_j,
                            rho_j: float, r, h: float):
    """What neighbour j does to i: pressure_acceleration + viscous_acceleration (r = x_i - x_j)."""
    return (pressure_acceleration(m, q_i, q_j, r, h)
            + viscous_acceleration(m, mu, v_i, rho_i, v_j, rho_j, r.dot(r), h))


@ti.func
def volume_share(m: float, rho_j: float, r2: float, h: float):
    """V_j W_ij = (m/ρ_j) W_C2(|x_i - x_j|): neighbour j's share of the kernel's volume at i
    (Σ_j V_j W_ij = 1 where the kernel is full and the density smooth)."""
    return m / rho_j * wendland_c2(r2, h)


@ti.func
def shepard_density(rho_i: float, volume_i: float):
    """ρ̃_i = Σ_j m W_ij / Σ_j V_j W_ij = ρ_i / Σ_j V_j W_ij (Shepard's zeroth-order correction of
    the kernel, the density re-initialisation of Colagrossi & Landrini 2003): a kernel-weighted
    harmonic mean of the neighbours' densities, so a density that alternates from one particle row
    to the next — a mode the symmetric pressure gradient (p_i/ρ_i² + p_j/ρ_j²) ∇W hardly sees, and
    so never removes — is averaged out before the pressure is taken from it."""
    return rho_i / volume_i


@ti.func
def share_volumes(s, k, x_sorted: ti.template(), rho_sorted: ti.template(), volume: ti.template(), m: float,
                  h: float):
    """The pair (s, k) once: V_k W_sk returned for s, V_s W_sk added to k's volume."""
    r = x_sorted[s] - x_sorted[k]
    w = wendland_c2(r.dot(r), h)
    volume[k] = volume[k] + m / rho_sorted[s] * w  # not +=, which Taichi makes atomic (see wcsph_substep)
    return m / rho_sorted[k] * w


@ti.func
def raise_to(stats: ti.template(), k: ti.template(), value: float):
    """stats[k] = max(stats[k], value); the atomic only where it raises the maximum, so the threads
    do not fight over one cache line for every particle."""
    if value > stats[k]:
        ti.atomic_max(stats[k], value)


@ti.func
def share_densities(s, x_s, first, last, n, x_sorted: ti.template(), rho_sorted: ti.template(),
                    nbr: ti.template(), m: float, h: float):
    """For each slot k in [first, last) within h of slot s: w = m W_C2(|x_s - x_k|) added to
    ρ_k, and k listed as s's n-th later neighbour. Returns (Σ w, the new n): s's side of the pairs."""
    rho_s = 0.0
    for k in range(first, last):
        r = x_s - x_sorted[k]
        r2 = r.dot(r)
        if r2 < h * h:
            w = m * wendland_c2(r2, h)
            rho_s += w
            rho_sorted[k] = rho_sorted[k] + w  # not +=, which Taichi makes atomic (see wcsph_substep)
            if n < nbr.shape[1]:
                nbr[s, n] = k
            n += 1
    return rho_s, n


@ti.func
def share_acceleration(s, k, x_sorted: ti.template(), v_sorted: ti.template(), rho_sorted: ti.template(),
                       pressure: ti.template(), acc: ti.template(), m: float, mu: float, h: float):
    """The pair (s, k) once: a_sk = wcsph_pair_acceleration, -a_sk added to a_k (Newton's third
    law), a_sk returned for s."""
    a_sk = wcsph_pair_acceleration(m, mu, pressure[s], pressure[k], v_sorted[s], rho_sorted[s], v_sorted[k],
                                   rho_sorted[k], x_sorted[s] - x_sorted[k], h)
    acc[k] = acc[k] - a_sk  # not -=, which Taichi makes atomic (see wcsph_substep)
    return a_sk


@ti.kernel
def wcsph_substep(x: ti.types.ndarray(), v: ti.types.ndarray(), kind: ti.types.ndarray(),
                  birth: ti.types.ndarray(), pouring: ti.template(), t: float,
                  cell_count: ti.types.ndarray(), cell_start: ti.types.ndarray(), order: ti.types.ndarray(),
                  slot_column: ti.types.ndarray(), x0: float, y0: float, nx: int, ny: int,
                  nbr: ti.types.ndarray(), nbr_count: ti.types.ndarray(),
                  rho: ti.types.ndarray(), rho_sorted: ti.types.ndarray(), pressure: ti.types.ndarray(),
                  x_sorted: ti.types.ndarray(), v_sorted: ti.types.ndarray(), acc: ti.types.ndarray(),
                  stats: ti.types.ndarray(), decay_at: ti.types.ndarray(), foam: ti.template(),
                  shepard: ti.template(), volume: ti.types.ndarray(), dt: float, gx: float, gy: float, foam_weight: float, m: float, h: float, rho0: float,
                  sound_speed: float, mu: float, margin: float, walls: ti.template(), hb: float,
                  slope: float, height: float, drag_index: int, drag_x: float,
                  drag_y: float) -> ti.types.vector(4, float):
    """One WCSPH substep in one launch, each pair of neighbours evaluated once (Newton's third law):

    1. the grid, and copies of x and v in its order (slot s holds particle order[s]: a column of
       cells lies in memory bottom to top); ρ_s starts at its own share m W(0) + ρ_wall;
    2. for every pair within h, once: w = m W_C2 is added to both densities, and the later slot
       listed. The later neighbours of s lie above it in its own column or within h in height in
       the next column: windows that only move up as s does;
    2b. with ``shepard``, the same pairs once more for Σ_j V_j W_sj (the glass's share counted at
       ρ0), and ρ_s becomes shepard_density;
    3. per slot q_s = p_s/ρ_s², and a_s starts at gravity + the glass's push;
    4. for every listed pair, once: a_sk goes to s and -a_sk to k (exactly opposite);
    5. per particle the symplectic Euler step v += dt a, x += dt v, kept in the glass.

    Steps 2 and 4 write to both slots of a pair, so threads take whole columns of cells (each from
    its first slot, column_head), first the even ones, then the odd: a column's pairs reach only
    into itself and the next column, so two columns of one colour never touch the same slot, and
    every sum is added up in the same order on any number of threads. (The updates are written a = a + b: Taichi turns += on an array into
    an atomic, which the colouring makes unnecessary and which doubles the cost of the pass.) A slot
    with more later neighbours than the list holds finds them in the cells again in step 4
    (stats[3] reports the most, and the scene makes the list longer). Returns the maxima in stats
    (a kernel's return is ~7x cheaper than reading the array back afterwards)."""
    sort_into_cells(x, birth, pouring, t, cell_count, cell_start, order, slot_column, x0, y0, h, nx, ny)
    for s in order:
        i = order[s]
        x_sorted[s], v_sorted[s] = x[i], v[i]
        rho_sorted[s] = m * wendland_c2(0.0, h) + wall_density(x[i], h, rho0, walls, hb, slope, height, True)
        if s == 0:  # step 5 takes the maxima of |v|, |a|, ρ and neighbours anew
            stats[0], stats[1], stats[2], stats[3] = 0.0, 0.0, 0.0, 0.0
    for colour in ti.static(range(2)):
        for head in range(order.shape[0]):
            a = column_head(head, slot_column, 2, colour, nx)
            if a < 0:
                continue
            column_end = cell_start[(a + 1) * ny]
            next_end = column_end
            if a + 1 < nx:
                next_end = cell_start[(a + 2) * ny]
            # A column is sorted by height, so the slots within h in height of slot s are [s + 1,
            # top) of its own column and [low, high) of the next, and all three only move up with s.
            top, low, high = cell_start[a * ny], column_end, column_end
            for s in range(cell_start[a * ny], column_end):
                xi = x_sorted[s]
                top = ti.max(top, s + 1)
                while top < column_end and x_sorted[top][1] < xi[1] + h:
                    top += 1
                while low < next_end and x_sorted[low][1] <= xi[1] - h:
                    low += 1
                while high < next_end and x_sorted[high][1] < xi[1] + h:
                    high += 1
                rho_own, n = share_densities(s, xi, s + 1, top, 0, x_sorted, rho_sorted, nbr, m, h)
                rho_next, n = share_densities(s, xi, low, high, n, x_sorted, rho_sorted, nbr, m, h)
                rho_sorted[s] = rho_sorted[s] + rho_own + rho_next
                nbr_count[s] = n
    if ti.static(shepard):
        for s in order:
            volume[s] = volume_share(m, rho_sorted[s], 0.0, h) + wall_density(
                x_sorted[s], h, rho0, walls, hb, slope, height, True) / rho0
        for colour in ti.static(range(2)):
            for head in range(order.shape[0]):
                a = column_head(head, slot_column, 2, colour, nx)
                if a < 0:
                    continue
                for s in range(cell_start[a * ny], cell_start[(a + 1) * ny]):
                    volume_s = 0.0
                    if nbr_count[s] <= nbr.shape[1]:
                        for n in range(nbr_count[s]):
                            volume_s += share_volumes(s, nbr[s, n], x_sorted, rho_sorted, volume, m, h)
                    else:
                        own_first, own_last, next_first, next_last = later_windows(
                            x_sorted[s], cell_start, s, x0, y0, h, nx, ny)
                        for window in ti.static(range(2)):
                            first, last = (own_first, own_last) if ti.static(window == 0) else (next_first,
                                                                                               next_last)
                            for k in range(first, last):
                                r = x_sorted[s] - x_sorted[k]
                                if r.dot(r) < h * h:
                                    volume_s += share_volumes(s, k, x_sorted, rho_sorted, volume, m, h)
                    volume[s] = volume[s] + volume_s
        for s in order:
            rho_sorted[s] = shepard_density(rho_sorted[s], volume[s])
    for s in order:
        i = order[s]
        rho_i = rho_sorted[s]
        rho[i] = rho_i
        q_i = tait_pressure(rho_i, rho0, sound_speed) / rho_i ** 2
        pressure[s] = q_i
        acc[s] = gravity_on(kind[i], gx, gy, foam_weight) + wall_pressure_acceleration(
            q_i, wall_density_gradient(x_sorted[s], h, rho0, walls, hb, slope, height, True))
    for colour in ti.static(range(2)):
        for head in range(order.shape[0]):
            a = column_head(head, slot_column, 2, colour, nx)
            if a < 0:
                continue
            for s in range(cell_start[a * ny], cell_start[(a + 1) * ny]):
                xi = x_sorted[s]
                acc_i = vec2(0.0, 0.0)
                if nbr_count[s] <= nbr.shape[1]:
                    for n in range(nbr_count[s]):
                        acc_i += share_acceleration(s, nbr[s, n], x_sorted, v_sorted, rho_sorted, pressure, acc,
                                                    m, mu, h)
                else:
                    own_first, own_last, next_first, next_last = later_windows(xi, cell_start, s, x0, y0, h,
                                                                               nx, ny)
                    for window in ti.static(range(2)):
                        first, last = (own_first, own_last) if ti.static(window == 0) else (next_first, next_last)
                        for k in range(first, last):
                            r = xi - x_sorted[k]
                            if r.dot(r) < h * h:
                                acc_i += share_acceleration(s, k, x_sorted, v_sorted, rho_sorted, pressure, acc,
                                                            m, mu, h)
                acc[s] = acc[s] + acc_i
    for s in order:
        i = order[s]
        xi, vi = x_sorted[s], v_sorted[s]
        if is_active(birth, pouring, i, t):
            vi = vi + dt * acc[s]
            xi = xi + dt * vi
            if i == drag_index:
                target = vec2(drag_x, drag_y)
                xi, vi = target, (target - x_sorted[s]) / dt
            if ti.static(walls):
                xi, vi = keep_in_glass(xi, vi, margin, hb, slope, height)
            raise_to(stats, 0, vi.norm())
            raise_to(stats, 1, acc[s].norm())
            raise_to(stats, 2, rho_sorted[s])
            raise_to(stats, 3, ti.cast(nbr_count[s], float))
            if ti.static(foam):
                if kind[i] == FOAM and t + dt >= decay_at[i]:
                    kind[i] = BEER  # the foam collapses back into beer
        x[i], v[i] = xi, vi
    return ti.Vector([stats[0], stats[1], stats[2], stats[3]])


# -- position-based solvers (shared steps) ------------------------------------------------------------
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
                    beer = m / rho0 * poly6(0.0, h)  # its own share
            for n in range(ti.min(nbr_count[i], nbr.shape[1])):
                j = nbr[i, n]
                r = x_pred[i] - x_pred[j]
                dv += xsph_velocity(xsph, m, rho0, vi, v_tmp[j], r.dot(r), h)
                if ti.static(foam):
                    if kind[j] == BEER:
                        beer += m / rho0 * poly6(r.dot(r), h)
            if ti.static(foam):
                submerged[i] = beer
            v[i] = vi + dv
            x[i] = x_pred[i]
            raise_to(stats, 0, v[i].norm())


@ti.func
def damped(v, factor: float):
    """v ← f v: the settling substeps' damping (scene.settle)."""
    return factor * v


@ti.kernel
def damp(v: ti.types.ndarray(), factor: float):
    """Every velocity damped, v ← f v."""
    for i in v:
        v[i] = damped(v[i], factor)


# -- PBF ---------------------------------------------------------------------------------------------
@ti.func
def pbf_density_lambda(i, xi, x_pred: ti.template(), nbr: ti.template(), nbr_count: ti.template(), m: float,
                       h: float, rho0: float, relaxation: float, walls: ti.template(), hb: float, slope: float,
                       height: float, gradient: ti.template()):
    """ρ_i (the glass's share and i's own m W(0) included), λ_i = -C_i / (Σ_k |∇_k C_i|² + ε/h²),
    C_i = max(ρ_i/ρ0 - 1, 0) (Macklin & Müller, eq. 11) over the substep's neighbour list, and
    ∇_i C_i; ∇_j C_i = -(m/ρ0) ``gradient``(x_i - x_j, h), the kernel gradient of the solver
    (pbf: spiky_gradient, pbf_gs: poly6_gradient)."""
    rho_i, grad_i = wall_density_and_gradient(xi, h, rho0, walls, hb, slope, height, False)
    rho_i += m * poly6(0.0, h)
    grad_i /= rho0
    sum_grad2 = 0.0
    for n in range(ti.min(nbr_count[i], nbr.shape[1])):
        r = xi - x_pred[nbr[i, n]]
        rho_i += m * poly6(r.dot(r), h)
        grad_j = m / rho0 * gradient(r, h)
        grad_i += grad_j
        sum_grad2 += grad_j.dot(grad_j)
    lam = -pbf_constraint(rho_i, rho0) / (sum_grad2 + grad_i.dot(grad_i) + relaxation / (h * h))
    return rho_i, lam, grad_i


@ti.func
def kept_in_planes(x, margin: float, walls: ti.template(), normals, offsets):
    """Position x, kept in the glass (its planes ``normals``, ``offsets``) where there is one: what
    the sweeps do to each position they move."""
    y = x
    if ti.static(walls):
        y, _ = keep_in_planes(x, vec2(0.0, 0.0), margin, normals, offsets)
    return y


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
                                                 walls, hb, slope, height, spiky_gradient)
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
                dx += m / rho0 * (lam_i + lam[j]) * spiky_gradient(xi - x_pred[j], h)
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
                                            slope, height, poly6_gradient)
    rho[i] = rho_i
    if lam < 0.0:
        normals, offsets = glass_planes(hb, slope, height)
        for n in range(ti.min(nbr_count[i], nbr.shape[1])):
            j = nbr[i, n]
            r = xi - x_pred[j]
            if r.dot(r) < h * h:
                x_pred[j] = kept_in_planes(x_pred[j] - lam * m / rho0 * poly6_gradient(r, h), margin, walls,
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
def ddr_densities(r2: float, h: float):
    """The density and near-density of one neighbour, (1 - q)² and (1 - q)³ with q = r/h < 1
    (Clavet et al. 2005, eqs. 1 and 4): number densities, ρ_i = Σ_j (1 - q_ij)²."""
    rho, near = 0.0, 0.0
    if r2 < h * h:
        u = 1.0 - ti.sqrt(r2) / h
        rho, near = u * u, u * u * u
    return rho, near


@ti.func
def ddr_displacement(pressure: float, near_pressure: float, r, h: float, dt: float):
    """D_ij = dt² (P_i (1 - q) + P_near,i (1 - q)²) r̂_ij, r = x_j - x_i (Clavet et al., Algorithm 2):
    j moves by D/2 away from i and i by D/2 away from j. P = k (ρ - ρ0) pushes apart where the
    beer is too dense (and pulls together where it is thin: the surface tension of the method);
    P_near = k_near ρ_near >= 0 always pushes, which keeps the pull from clumping particles."""
    d = vec2(0.0, 0.0)
    r2 = r.dot(r)
    if TINY * TINY < r2 < h * h:
        length = ti.sqrt(r2)
        u = 1.0 - length / h
        d = dt * dt * (pressure * u + near_pressure * u * u) / length * r
    return d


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


# -- bubbles -----------------------------------------------------------------------------------------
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
                        w = m / rho0 * poly6(r.dot(r), h)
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


# -- measurements and the rendered field ---------------------------------------------------------------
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
                        if ti.static(wendland):
                            rho_i += m * wendland_c2(r2, h)
                        else:
                            rho_i += m * poly6(r2, h)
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
                    share = m / rho0 * poly6(r.dot(r), h)
                    if kind[j] == FOAM:
                        c_foam += share
                    else:
                        c_beer += share
        beer[u, w] = c_beer
        foam[u, w] = c_foam


@ti.kernel
def evaluate_kernels(r: ti.types.ndarray(), h: float, values: ti.types.ndarray(),
                     gradients: ti.types.ndarray()):
    """W and ∇W of poly6, spiky, viscosity and Wendland C2, and Φ, Φ' of the wall for poly6 and
    Wendland C2 (for r[i, 0] as d), at points r (N, 2): for the tests and the README's plots.
    values: poly6, spiky, viscosity, Φ_poly6, ∇²W_visc, W_C2, Φ_C2; gradients: poly6, spiky,
    viscosity, (Φ'_poly6, 0), ∇W_C2, (Φ'_C2, 0)."""
    for i in range(r.shape[0]):
        ri = vec2(r[i, 0], r[i, 1])
        r2 = ri.dot(ri)
        values[i, 0] = poly6(r2, h)
        values[i, 1] = spiky(r2, h)
        values[i, 2] = viscosity_kernel(r2, h)
        values[i, 3] = wall_fraction(r[i, 0], h)
        values[i, 4] = viscosity_laplacian(r2, h)
        g0, g1, g2 = poly6_gradient(ri, h), spiky_gradient(ri, h), viscosity_gradient(ri, h)
        for d in ti.static(range(2)):
            gradients[i, 0, d] = g0[d]
            gradients[i, 1, d] = g1[d]
            gradients[i, 2, d] = g2[d]
        gradients[i, 3, 0] = wall_fraction_slope(r[i, 0], h)
        gradients[i, 3, 1] = 0.0
        values[i, 5] = wendland_c2(r2, h)
        values[i, 6] = wendland_wall_fraction(r[i, 0], h)
        g3 = wendland_c2_gradient(ri, h)
        for d in ti.static(range(2)):
            gradients[i, 4, d] = g3[d]
        gradients[i, 5, 0] = wendland_wall_fraction_slope(r[i, 0], h)
        gradients[i, 5, 1] = 0.0
