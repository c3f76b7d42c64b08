"""The formulas of the pressure solvers, one ``@ti.func`` each, with the glass's share of the
density: what the kernels of wcsph.py, position_based.py, bubbles.py, metrics.py and surface.py
evaluate per particle and per pair of neighbours.

The lab's exercises (grading.py) are globals of this module: ``poly6``, ``poly6_gradient``,
``spiky_gradient`` and ``tait_pressure`` from smoothing.py, and ``pressure_acceleration``. The
kernels reach them only through the functions here, so a student's function put in their place is
the one every solver runs.
"""
import taichi as ti

import sandbox
from .smoothing import (TINY, keep_in_planes, poly6, poly6_gradient, spiky_gradient, tait_pressure,
                        viscosity_laplacian, wall_fraction, wall_fraction_slope, wall_plane, wendland_c2,
                        wendland_c2_gradient, wendland_wall_fraction, wendland_wall_fraction_slope)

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
def volume_fraction(m: float, rho0: float, r2: float, h: float):
    """(m/ρ0) W_poly6(r): a neighbour's share of the volume fraction c(x) = Σ_j (m/ρ0) W_poly6(x - x_j),
    ~1 inside the liquid and 0 outside (the picture, the bubbles' flow, the foam's surroundings)."""
    return m / rho0 * poly6(r2, h)


@ti.func
def density_share(m: float, r2: float, h: float, wendland: ti.template()):
    """m W(r): a neighbour's share of the density, with the solver's kernel: Wendland C2 for WCSPH
    (``wendland``), poly6 for the position-based solvers."""
    w = 0.0
    if ti.static(wendland):
        w = m * wendland_c2(r2, h)
    else:
        w = m * poly6(r2, h)
    return w


# -- WCSPH ------------------------------------------------------------------------------------------
@ti.func
def pressure_over_density2(rho: float, rho0: float, sound_speed: float):
    """q = p/ρ², p = tait_pressure: the per-particle factor of the symmetric pressure force."""
    return tait_pressure(rho, rho0, sound_speed) / rho ** 2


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


# -- position-based fluids (Macklin & Müller 2013) ----------------------------------------------------
@ti.func
def xsph_velocity(c: float, m: float, rho0: float, v_i, v_j, r2: float, h: float):
    """XSPH: Δv_i = c Σ_j (m/ρ0) (v_j - v_i) W_poly6 — a viscosity that stays stable at any step."""
    return c * m / rho0 * (v_j - v_i) * poly6(r2, h)


@ti.func
def pbf_constraint(rho: float, rho0: float):
    """C_i = max(ρ_i/ρ0 - 1, 0): only compression is corrected (a free surface is short of
    neighbours, and pulling it together would clump it)."""
    return ti.max(rho / rho0 - 1.0, 0.0)


@ti.func
def pbf_gradient(r, h: float, gauss_seidel: ti.template()):
    """∇W(r) of the density constraints: poly6's for the Gauss-Seidel sweeps (pbf_gs), spiky's for
    pbf's Jacobi iterations (Macklin & Müller)."""
    g = vec2(0.0, 0.0)
    if ti.static(gauss_seidel):
        g = poly6_gradient(r, h)
    else:
        g = spiky_gradient(r, h)
    return g


@ti.func
def pbf_density_lambda(i, xi, x_pred: ti.template(), nbr: ti.template(), nbr_count: ti.template(), m: float,
                       h: float, rho0: float, relaxation: float, walls: ti.template(), hb: float, slope: float,
                       height: float, gauss_seidel: ti.template()):
    """ρ_i (the glass's share and i's own m W(0) included), λ_i = -C_i / (Σ_k |∇_k C_i|² + ε/h²),
    C_i = max(ρ_i/ρ0 - 1, 0) (Macklin & Müller, eq. 11) over the substep's neighbour list, and
    ∇_i C_i; ∇_j C_i = -(m/ρ0) ∇W(x_i - x_j), the solver's kernel gradient (pbf_gradient)."""
    rho_i, grad_i = wall_density_and_gradient(xi, h, rho0, walls, hb, slope, height, False)
    rho_i += m * poly6(0.0, h)
    grad_i /= rho0
    sum_grad2 = 0.0
    for n in range(ti.min(nbr_count[i], nbr.shape[1])):
        r = xi - x_pred[nbr[i, n]]
        rho_i += m * poly6(r.dot(r), h)
        grad_j = m / rho0 * pbf_gradient(r, h, gauss_seidel)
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


@ti.func
def damped(v, factor: float):
    """v ← f v: the settling substeps' damping (scene.settle)."""
    return factor * v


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


# -- shared by the kernels ---------------------------------------------------------------------------
@ti.func
def raise_to(stats: ti.template(), k: ti.template(), value: float):
    """stats[k] = max(stats[k], value); the atomic only where it raises the maximum, so the threads
    do not fight over one cache line for every particle."""
    if value > stats[k]:
        ti.atomic_max(stats[k], value)
