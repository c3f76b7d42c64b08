"""Weakly compressible SPH (Becker & Teschner 2007): density -> Tait pressure -> forces ->
symplectic Euler, one substep in one launch (wcsph_substep), each phase one ``@ti.func`` named for
the README's step.

Each pair of neighbours is evaluated once (Newton's third law) and its share written to both of
its particles. Nothing is scattered with float atomics, so results do not depend on thread timing:
the pair loops give each thread whole columns of cells, first the even ones, then the odd (a
column's pairs reach only into itself and the next column, so two columns of one colour never
touch the same slot), and every sum is added up in the same order on any number of threads. The
loops run over the slots of the sort and start a column at its first slot
(neighbours.column_head), so the threads share the columns by the particles in them. The updates
are written a = a + b: Taichi turns += on an array into an atomic, which the colouring makes
unnecessary and which doubles the cost of the pass.
"""
from collections import namedtuple

import taichi as ti

import sandbox
from .formulas import (FOAM, BEER, gravity_on, is_active, pressure_over_density2, raise_to, shepard_density,
                       volume_share, wall_density, wall_density_gradient, wall_pressure_acceleration,
                       wcsph_pair_acceleration)
from .neighbours import column_head, later_windows, sort_into_cells
from .smoothing import keep_in_glass, wendland_c2

vec2 = sandbox.vec2

# The groups the phases take the kernel's arguments in (made at compile time, ti.static): the
# particles' state, the grid, the per-slot work arrays, the fluid, the glass and the substep.
Particles = namedtuple("Particles", "x v kind rho birth decay_at")
Grid = namedtuple("Grid", "cell_count cell_start order slot_column x0 y0 nx ny")
Pairs = namedtuple("Pairs", "nbr nbr_count rho_sorted pressure x_sorted v_sorted acc stats volume")
Fluid = namedtuple("Fluid", "m h rho0 sound_speed mu foam_weight margin")
Glass = namedtuple("Glass", "hb slope height")
Step = namedtuple("Step", "t dt gx gy drag_index drag_x drag_y")


# -- one pair of neighbours, once ------------------------------------------------------------------
@ti.func
def share_densities(s, x_s, first, last, n, pairs: ti.template(), f: ti.template()):
    """For each slot k in [first, last) within h of slot s: w = m W_C2(|x_s - x_k|) added to
    ρ_k, and k listed as s's n-th later neighbour. Returns (Σ w, the new n): s's side of the pairs."""
    rho_s = 0.0
    for k in range(first, last):
        r = x_s - pairs.x_sorted[k]
        r2 = r.dot(r)
        if r2 < f.h * f.h:
            w = f.m * wendland_c2(r2, f.h)
            rho_s += w
            pairs.rho_sorted[k] = pairs.rho_sorted[k] + w  # not += (see the module's docstring)
            if n < pairs.nbr.shape[1]:
                pairs.nbr[s, n] = k
            n += 1
    return rho_s, n


@ti.func
def share_volumes(s, k, pairs: ti.template(), f: ti.template()):
    """The pair (s, k) once: V_k W_sk returned for s, V_s W_sk added to k's volume."""
    r = pairs.x_sorted[s] - pairs.x_sorted[k]
    w = wendland_c2(r.dot(r), f.h)
    pairs.volume[k] = pairs.volume[k] + f.m / pairs.rho_sorted[s] * w  # not += (see the module's docstring)
    return f.m / pairs.rho_sorted[k] * w


@ti.func
def share_acceleration(s, k, pairs: ti.template(), f: ti.template()):
    """The pair (s, k) once: a_sk = wcsph_pair_acceleration, -a_sk added to a_k (Newton's third
    law), a_sk returned for s."""
    a_sk = wcsph_pair_acceleration(f.m, f.mu, pairs.pressure[s], pairs.pressure[k], pairs.v_sorted[s],
                                   pairs.rho_sorted[s], pairs.v_sorted[k], pairs.rho_sorted[k],
                                   pairs.x_sorted[s] - pairs.x_sorted[k], f.h)
    pairs.acc[k] = pairs.acc[k] - a_sk  # not -= (see the module's docstring)
    return a_sk


@ti.func
def later_pairs(s, grid: ti.template(), pairs: ti.template(), f: ti.template(), share: ti.template(), zero):
    """zero + Σ_k share(s, k, pairs, f) over the later neighbours k of slot s: its list, or, where s
    has more than the list holds, the slots of its later windows within h (neighbours.later_windows)."""
    total = zero
    if pairs.nbr_count[s] <= pairs.nbr.shape[1]:
        for n in range(pairs.nbr_count[s]):
            total += share(s, pairs.nbr[s, n], pairs, f)
    else:
        x_s = pairs.x_sorted[s]
        own_first, own_last, next_first, next_last = later_windows(x_s, grid.cell_start, s, grid.x0, grid.y0,
                                                                   f.h, grid.nx, grid.ny)
        for window in ti.static(range(2)):
            first, last = (own_first, own_last) if ti.static(window == 0) else (next_first, next_last)
            for k in range(first, last):
                r = x_s - pairs.x_sorted[k]
                if r.dot(r) < f.h * f.h:
                    total += share(s, k, pairs, f)
    return total


# -- the phases of a substep, in the README's order -------------------------------------------------
@ti.func
def sort_and_copy(particles: ti.template(), grid: ti.template(), pairs: ti.template(), f: ti.template(),
                  glass: ti.template(), step: ti.template(), pouring: ti.template(), walls: ti.template()):
    """1. The grid, and copies of x and v in its order (slot s holds particle order[s]: a column of
    cells lies in memory bottom to top); ρ_s starts at its own share m W(0) + ρ_wall."""
    sort_into_cells(particles.x, particles.birth, pouring, step.t, grid.cell_count, grid.cell_start, grid.order,
                    grid.slot_column, grid.x0, grid.y0, f.h, grid.nx, grid.ny)
    for s in grid.order:
        i = grid.order[s]
        pairs.x_sorted[s], pairs.v_sorted[s] = particles.x[i], particles.v[i]
        pairs.rho_sorted[s] = f.m * wendland_c2(0.0, f.h) + wall_density(
            particles.x[i], f.h, f.rho0, walls, glass.hb, glass.slope, glass.height, True)
        if s == 0:  # symplectic_euler takes the maxima of |v|, |a|, ρ and neighbours anew
            pairs.stats[0], pairs.stats[1], pairs.stats[2], pairs.stats[3] = 0.0, 0.0, 0.0, 0.0


@ti.func
def sum_densities(grid: ti.template(), pairs: ti.template(), f: ti.template()):
    """2. ρ_i = Σ_j m W_C2(x_i - x_j) + ρ_wall: for every pair within h, once, w = m W_C2 is added
    to both densities and the later slot listed. The later neighbours of s lie above it in its own
    column or within h in height in the next column: windows that only move up as s does."""
    h = f.h
    for colour in ti.static(range(2)):
        for head in range(grid.order.shape[0]):
            a = column_head(head, grid.slot_column, 2, colour, grid.nx)
            if a < 0:
                continue
            ny = grid.ny
            column_end = grid.cell_start[(a + 1) * ny]
            next_end = column_end
            if a + 1 < grid.nx:
                next_end = grid.cell_start[(a + 2) * ny]
            # A column is sorted by height, so the slots within h in height of slot s are [s + 1,
            # top) of its own column and [low, high) of the next, and all three only move up with s.
            top, low, high = grid.cell_start[a * ny], column_end, column_end
            for s in range(grid.cell_start[a * ny], column_end):
                xi = pairs.x_sorted[s]
                top = ti.max(top, s + 1)
                while top < column_end and pairs.x_sorted[top][1] < xi[1] + h:
                    top += 1
                while low < next_end and pairs.x_sorted[low][1] <= xi[1] - h:
                    low += 1
                while high < next_end and pairs.x_sorted[high][1] < xi[1] + h:
                    high += 1
                rho_own, n = share_densities(s, xi, s + 1, top, 0, pairs, f)
                rho_next, n = share_densities(s, xi, low, high, n, pairs, f)
                pairs.rho_sorted[s] = pairs.rho_sorted[s] + rho_own + rho_next
                pairs.nbr_count[s] = n


@ti.func
def shepard_normalise(grid: ti.template(), pairs: ti.template(), f: ti.template(), glass: ti.template(),
                      walls: ti.template()):
    """2b. (``shepard``) ρ̃_i = ρ_i / Σ_j V_j W_ij (shepard_density), the sum over the same pairs
    once more, the glass's share counted at ρ0."""
    for s in grid.order:
        pairs.volume[s] = volume_share(f.m, pairs.rho_sorted[s], 0.0, f.h) + wall_density(
            pairs.x_sorted[s], f.h, f.rho0, walls, glass.hb, glass.slope, glass.height, True) / f.rho0
    for colour in ti.static(range(2)):
        for head in range(grid.order.shape[0]):
            a = column_head(head, grid.slot_column, 2, colour, grid.nx)
            if a < 0:
                continue
            for s in range(grid.cell_start[a * grid.ny], grid.cell_start[(a + 1) * grid.ny]):
                pairs.volume[s] = pairs.volume[s] + later_pairs(s, grid, pairs, f, share_volumes, 0.0)
    for s in grid.order:
        pairs.rho_sorted[s] = shepard_density(pairs.rho_sorted[s], pairs.volume[s])


@ti.func
def tait_pressures(particles: ti.template(), grid: ti.template(), pairs: ti.template(), f: ti.template(),
                   glass: ti.template(), step: ti.template(), walls: ti.template()):
    """3. p_i = tait_pressure(ρ_i), kept as q_i = p_i/ρ_i²; a_i starts at gravity and the glass's
    push, -q_i ∇ρ_wall."""
    for s in grid.order:
        i = grid.order[s]
        rho_i = pairs.rho_sorted[s]
        particles.rho[i] = rho_i
        q_i = pressure_over_density2(rho_i, f.rho0, f.sound_speed)
        pairs.pressure[s] = q_i
        pairs.acc[s] = gravity_on(particles.kind[i], step.gx, step.gy, f.foam_weight) + wall_pressure_acceleration(
            q_i, wall_density_gradient(pairs.x_sorted[s], f.h, f.rho0, walls, glass.hb, glass.slope, glass.height,
                                       True))


@ti.func
def pair_accelerations(grid: ti.template(), pairs: ti.template(), f: ti.template()):
    """4. a_i += Σ_j a_ij, the pressure and viscous accelerations (wcsph_pair_acceleration): for
    every listed pair, once, a_sk goes to s and -a_sk to k (exactly opposite)."""
    for colour in ti.static(range(2)):
        for head in range(grid.order.shape[0]):
            a = column_head(head, grid.slot_column, 2, colour, grid.nx)
            if a < 0:
                continue
            for s in range(grid.cell_start[a * grid.ny], grid.cell_start[(a + 1) * grid.ny]):
                pairs.acc[s] = pairs.acc[s] + later_pairs(s, grid, pairs, f, share_acceleration,
                                                                    vec2(0.0, 0.0))


@ti.func
def symplectic_euler(particles: ti.template(), grid: ti.template(), pairs: ti.template(), f: ti.template(),
                     glass: ti.template(), step: ti.template(), pouring: ti.template(), foam: ti.template(),
                     walls: ti.template()):
    """5. v ← v + dt a, x ← x + dt v, kept in the glass (keep_in_glass), per particle; the maxima
    of |v|, |a|, ρ and the neighbour count into stats; foam past its life turns back into beer."""
    for s in grid.order:
        i = grid.order[s]
        xi, vi = pairs.x_sorted[s], pairs.v_sorted[s]
        if is_active(particles.birth, pouring, i, step.t):
            vi = vi + step.dt * pairs.acc[s]
            xi = xi + step.dt * vi
            if i == step.drag_index:
                target = vec2(step.drag_x, step.drag_y)
                xi, vi = target, (target - pairs.x_sorted[s]) / step.dt
            if ti.static(walls):
                xi, vi = keep_in_glass(xi, vi, f.margin, glass.hb, glass.slope, glass.height)
            raise_to(pairs.stats, 0, vi.norm())
            raise_to(pairs.stats, 1, pairs.acc[s].norm())
            raise_to(pairs.stats, 2, pairs.rho_sorted[s])
            raise_to(pairs.stats, 3, ti.cast(pairs.nbr_count[s], float))
            if ti.static(foam):
                if particles.kind[i] == FOAM and step.t + step.dt >= particles.decay_at[i]:
                    particles.kind[i] = BEER  # the foam collapses back into beer
        particles.x[i], particles.v[i] = xi, vi


@ti.kernel
def wcsph_substep(x: ti.types.ndarray(), v: ti.types.ndarray(), kind: ti.types.ndarray(),
                  birth: ti.types.ndarray(), pouring: ti.template(), t: float,
                  cell_count: ti.types.ndarray(), cell_start: ti.types.ndarray(), order: ti.types.ndarray(),
                  slot_column: ti.types.ndarray(), x0: float, y0: float, nx: int, ny: int,
                  nbr: ti.types.ndarray(), nbr_count: ti.types.ndarray(),
                  rho: ti.types.ndarray(), rho_sorted: ti.types.ndarray(), pressure: ti.types.ndarray(),
                  x_sorted: ti.types.ndarray(), v_sorted: ti.types.ndarray(), acc: ti.types.ndarray(),
                  stats: ti.types.ndarray(), decay_at: ti.types.ndarray(), foam: ti.template(),
                  shepard: ti.template(), volume: ti.types.ndarray(), dt: float, gx: float, gy: float,
                  foam_weight: float, m: float, h: float, rho0: float, sound_speed: float, mu: float, margin: float,
                  walls: ti.template(), hb: float, slope: float, height: float, drag_index: int, drag_x: float,
                  drag_y: float) -> ti.types.vector(4, float):
    """One WCSPH substep, its phases in order: sort_and_copy, sum_densities, (shepard_normalise),
    tait_pressures, pair_accelerations, symplectic_euler. Steps 2 and 4 write to both slots of a
    pair (see the module's docstring). A slot with more later neighbours than the list holds finds
    them in the cells again (later_pairs; stats[3] reports the most, and the scene makes the list
    longer). Returns the maxima in stats (a kernel's return is cheaper than reading the array).

    The arguments come one by one, not in ``ti.types.argpack``s and ``ti.dataclass``es: on Taichi
    1.7.4 those cost more to launch than the plain arguments they hold. The phases take them in
    groups (namedtuples, made when the kernel compiles)."""
    particles = ti.static(Particles(x, v, kind, rho, birth, decay_at))
    grid = ti.static(Grid(cell_count, cell_start, order, slot_column, x0, y0, nx, ny))
    pairs = ti.static(Pairs(nbr, nbr_count, rho_sorted, pressure, x_sorted, v_sorted, acc, stats, volume))
    f = ti.static(Fluid(m, h, rho0, sound_speed, mu, foam_weight, margin))
    glass = ti.static(Glass(hb, slope, height))
    step = ti.static(Step(t, dt, gx, gy, drag_index, drag_x, drag_y))
    sort_and_copy(particles, grid, pairs, f, glass, step, pouring, walls)
    sum_densities(grid, pairs, f)
    if ti.static(shepard):
        shepard_normalise(grid, pairs, f, glass, walls)
    tait_pressures(particles, grid, pairs, f, glass, step, walls)
    pair_accelerations(grid, pairs, f)
    symplectic_euler(particles, grid, pairs, f, glass, step, pouring, foam, walls)
    return ti.Vector([stats[0], stats[1], stats[2], stats[3]])
