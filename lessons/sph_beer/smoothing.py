"""The smoothing kernels of 2D SPH, the equation of state and the glass as a signed distance.

Every particle is a small volume of beer smeared out over a disc of radius h by a kernel W(r, h)
that integrates to 1; the density field is the sum of the smeared masses (Müller, Charypar & Gross
2003, with the 2D constants):

    poly6      W(r) = 4/(π h⁸) (h² - r²)³                          density (smooth, flat top)
    spiky      W(r) = 10/(π h⁵) (h - r)³,  ∇W = -30/(π h⁵) (h - r)² r̂   pressure (sharp gradient)
    viscosity  W(r) = 40/(π h⁵) (h r²/4 - r³/9 - 5h³/36 - h³/6 ln(r/h)),  ∇²W = 40/(π h⁵) (h - r)
    Wendland C2  W(r) = 7/(π h²) (1 - q)⁴ (1 + 4q), q = r/h,  ∇W = -140/(π h⁴) (1 - q)³ r
                                                   WCSPH's density and pressure (no pairing)

Each formula is one ``@ti.func``; ``r`` is the vector x_i - x_j, so gradients are with respect to x_i.
"""
import math

import taichi as ti

import sandbox

vec2 = sandbox.vec2

#: r below this (metres) counts as zero where a direction r̂ is needed (coincident particles).
TINY = 1e-12


@ti.func
def poly6(r2: float, h: float):
    """W_poly6 = 4/(π h⁸) (h² - r²)³ for r < h, else 0 (takes r², no square root)."""
    w = 0.0
    if r2 < h * h:
        w = 4.0 / (math.pi * h ** 8) * (h * h - r2) ** 3
    return w


@ti.func
def poly6_gradient(r, h: float):
    """∇W_poly6 = -24/(π h⁸) (h² - r²)² r  for |r| < h."""
    g = vec2(0.0, 0.0)
    r2 = r.dot(r)
    if r2 < h * h:
        g = -24.0 / (math.pi * h ** 8) * (h * h - r2) ** 2 * r
    return g


@ti.func
def spiky(r2: float, h: float):
    """W_spiky = 10/(π h⁵) (h - r)³ for r < h, else 0."""
    w = 0.0
    if r2 < h * h:
        w = 10.0 / (math.pi * h ** 5) * (h - ti.sqrt(r2)) ** 3
    return w


@ti.func
def spiky_gradient(r, h: float):
    """∇W_spiky = -30/(π h⁵) (h - |r|)² r̂ for 0 < |r| < h; 0 at r = 0 (no direction)."""
    g = vec2(0.0, 0.0)
    r2 = r.dot(r)
    if TINY * TINY < r2 < h * h:
        length = ti.sqrt(r2)
        g = -30.0 / (math.pi * h ** 5) * (h - length) ** 2 / length * r
    return g


@ti.func
def viscosity_kernel(r2: float, h: float):
    """W_visc = 40/(π h⁵) (h r²/4 - r³/9 - 5h³/36 - h³/6 ln(r/h)) for 0 < r < h: the 2D kernel whose
    Laplacian is the 40/(π h⁵)(h - r) of 2D demos (W ~ -ln r is integrable at r = 0)."""
    w = 0.0
    if TINY * TINY < r2 < h * h:
        length = ti.sqrt(r2)
        w = 40.0 / (math.pi * h ** 5) * (h * r2 / 4.0 - length ** 3 / 9.0 - 5.0 * h ** 3 / 36.0
                                         - h ** 3 / 6.0 * ti.log(length / h))
    return w


@ti.func
def viscosity_gradient(r, h: float):
    """∇W_visc = 40/(π h⁵) (h r/2 - r²/3 - h³/(6 r)) r̂ for 0 < |r| < h."""
    g = vec2(0.0, 0.0)
    r2 = r.dot(r)
    if TINY * TINY < r2 < h * h:
        length = ti.sqrt(r2)
        g = 40.0 / (math.pi * h ** 5) * (h * length / 2.0 - r2 / 3.0 - h ** 3 / (6.0 * length)) / length * r
    return g


@ti.func
def viscosity_laplacian(r2: float, h: float):
    """∇²W_visc = 40/(π h⁵) (h - r) for r < h."""
    w = 0.0
    if r2 < h * h:
        w = 40.0 / (math.pi * h ** 5) * (h - ti.sqrt(r2))
    return w


@ti.func
def wendland_c2(r2: float, h: float):
    """W_C2 = 7/(π h²) (1 - q)⁴ (1 + 4q), q = r/h < 1, else 0 (Wendland's C2 function in 2D, support
    h; Dehnen & Aly 2012). WCSPH's density: its gradient peaks at q = 1/4, inside the nearest
    neighbour, so pressure does not draw particles into pairs (poly6's peaks at q = 1/√5)."""
    w = 0.0
    if r2 < h * h:
        q = ti.sqrt(r2) / h
        w = 7.0 / (math.pi * h * h) * (1.0 - q) ** 4 * (1.0 + 4.0 * q)
    return w


@ti.func
def wendland_c2_gradient(r, h: float):
    """∇W_C2 = -140/(π h⁴) (1 - q)³ r for |r| < h (dW/dr = -140/(π h³) q (1 - q)³): smooth, no r̂
    needed, 0 at r = 0 and at r = h. WCSPH's pressure force."""
    g = vec2(0.0, 0.0)
    r2 = r.dot(r)
    if r2 < h * h:
        q = ti.sqrt(r2) / h
        g = -140.0 / (math.pi * h ** 4) * (1.0 - q) ** 3 * r
    return g


# -- the glass wall as a continuum of kernel mass ------------------------------------------------
@ti.func
def wall_fraction(d: float, h: float):
    """Φ(d) = ∫ W_poly6 over the half-plane beyond a flat wall at distance d from the particle:
    the share of a particle's kernel that the glass fills. With y = h sin φ,
    Φ(d) = 128/(35π) [F(π/2) - F(asin(d/h))],  F(φ) = ∫cos⁸ = 35φ/128 + 7 sin2φ/32 + 7 sin4φ/128
    + sin6φ/96 + sin8φ/1024;  Φ(0) = 1/2, Φ(h) = 0. The wall adds ρ0 Φ(d) to the density (a wall made
    of beer at rest), so particles at the glass are not short of neighbours."""
    phi = ti.asin(ti.math.clamp(d / h, 0.0, 1.0))
    f = (35.0 * phi / 128.0 + 7.0 * ti.sin(2.0 * phi) / 32.0 + 7.0 * ti.sin(4.0 * phi) / 128.0
         + ti.sin(6.0 * phi) / 96.0 + ti.sin(8.0 * phi) / 1024.0)
    return 128.0 / (35.0 * math.pi) * (35.0 * math.pi / 256.0 - f)


@ti.func
def wall_fraction_slope(d: float, h: float):
    """dΦ/dd = -128/(35π h⁸) (h² - d²)^(7/2) for 0 <= d < h (the kernel mass on the wall's line)."""
    s = 0.0
    if d < h:
        dd = ti.max(d, 0.0)
        s = -128.0 / (35.0 * math.pi * h ** 8) * (h * h - dd * dd) ** 3.5
    return s


@ti.func
def wendland_wall_fraction(d: float, h: float):
    """Φ(d) = ∫ W_C2 over the half-plane beyond a flat wall at distance d = u h (0 <= u <= 1):
    Φ = ∫_d^h 2 r acos(d/r) W(r) dr, in closed form
    Φ(u) = 1/π [acos u + ℓ (97u⁵/6 + 10u³ - 11u/3) - A (5u⁷/2 + 21u⁵)],
    ℓ = sqrt(1 - u²), A = acosh(1/u) = ln((1 + ℓ)/u);  Φ(0) = 1/2, Φ(h) = 0. WCSPH's share of
    the glass (wall_fraction is poly6's, for the position-based solvers)."""
    u = ti.math.clamp(d / h, 0.0, 1.0)
    ell = ti.sqrt(1.0 - u * u)
    a = ti.log((1.0 + ell) / ti.max(u, 1e-6))  # u⁵ A -> 0 as u -> 0: the clamp changes nothing
    u2 = u * u
    return (ti.acos(u) + ell * u * (97.0 * u2 * u2 / 6.0 + 10.0 * u2 - 11.0 / 3.0)
            - a * u2 * u2 * u * (2.5 * u2 + 21.0)) / math.pi


@ti.func
def wendland_wall_fraction_slope(d: float, h: float):
    """dΦ/dd = -∫ W_C2 along the wall's chord at distance d = u h, for 0 <= u < 1:
    -7/(π h) [ℓ (2/3 - 14u²/3 - 27u⁴/2) + A (15u⁴ + 5u⁶/2)] (ℓ, A as in wendland_wall_fraction)."""
    s = 0.0
    if d < h:
        u = ti.max(d / h, 0.0)
        ell = ti.sqrt(1.0 - u * u)
        a = ti.log((1.0 + ell) / ti.max(u, 1e-6))
        u2 = u * u
        s = -7.0 / (math.pi * h) * (ell * (2.0 / 3.0 - 14.0 * u2 / 3.0 - 13.5 * u2 * u2)
                                          + a * u2 * u2 * (15.0 + 2.5 * u2))
    return s


# -- the equation of state (WCSPH, Becker & Teschner 2007) --------------------------------------
@ti.func
def tait_pressure(rho: float, rho0: float, sound_speed: float):
    """p = B ((ρ/ρ0)^7 - 1), B = ρ0 c_s²/7, clamped at 0: the free surface's kernel deficiency
    (ρ < ρ0) would otherwise pull particles into clumps."""
    b = rho0 * sound_speed ** 2 / 7.0
    return ti.max(b * ((rho / rho0) ** 7 - 1.0), 0.0)


@ti.func
def tait_energy(rho: float, rho0: float, sound_speed: float):
    """Internal energy per unit mass e(ρ) with de/dρ = p/ρ²:
    e = B/ρ0 ((ρ/ρ0)⁶/6 + ρ0/ρ - 7/6) for ρ >= ρ0, 0 below (where p = 0)."""
    b = rho0 * sound_speed ** 2 / 7.0
    e = 0.0
    if rho > rho0:
        e = b / rho0 * ((rho / rho0) ** 6 / 6.0 + rho0 / rho - 7.0 / 6.0)
    return e


# -- the glass: a tapered cup, closed at the rim ---------------------------------------------------
@ti.func
def wall_plane(k: ti.template(), half_bottom: float, slope: float, height: float):
    """Wall k of the glass as a half-plane n·x >= c (n the unit inward normal): 0 bottom y >= 0,
    1 the rim y <= H (the phone's screen edge: nothing leaves), 2 and 3 the sides
    |x| <= w/2 + s y (a glass tapering out by s = (w_top - w_bottom)/(2H))."""
    n = vec2(0.0, 1.0)
    c = 0.0
    if ti.static(k == 1):
        n, c = vec2(0.0, -1.0), -height
    elif ti.static(k == 2):
        norm = ti.sqrt(1.0 + slope * slope)
        n, c = vec2(-1.0, slope) / norm, -half_bottom / norm
    elif ti.static(k == 3):
        norm = ti.sqrt(1.0 + slope * slope)
        n, c = vec2(1.0, slope) / norm, -half_bottom / norm
    return n, c


@ti.func
def glass_distance(x, half_bottom: float, slope: float, height: float):
    """Signed distance of x into the glass, min_k (n_k·x - c_k): positive inside (exact inside the
    convex cup), negative outside."""
    d = 1e30
    for k in ti.static(range(4)):
        n, c = wall_plane(k, half_bottom, slope, height)
        d = ti.min(d, n.dot(x) - c)
    return d


@ti.func
def glass_planes(half_bottom: float, slope: float, height: float):
    """The four walls (wall_plane) at once: unit inward normals as the rows of a 4 x 2 matrix and
    the offsets c_k, for loops that keep many points in the glass (computed once, not per point)."""
    normals = ti.Matrix.zero(float, 4, 2)
    offsets = ti.Vector([0.0, 0.0, 0.0, 0.0], dt=float)
    for k in ti.static(range(4)):
        n, c = wall_plane(k, half_bottom, slope, height)
        normals[k, 0], normals[k, 1], offsets[k] = n[0], n[1], c
    return normals, offsets


@ti.func
def keep_in_planes(x, v, margin: float, normals, offsets):
    """Project x onto the glass shrunk by ``margin`` (cyclic projection onto the four half-planes
    n_k·x >= c_k + margin, twice for the corners; the cup is convex, so it converges) and drop the
    velocity into the wall: v -= min(v·n, 0) n (an inelastic, frictionless contact). One test
    first, min_k (n_k·x - c_k) < margin, passes a point away from the glass straight through."""
    if (normals @ x - offsets).min() < margin:
        for _ in ti.static(range(2)):
            for k in ti.static(range(4)):
                n = vec2(normals[k, 0], normals[k, 1])
                d = n.dot(x) - offsets[k] - margin
                if d < 0.0:
                    x -= d * n
                    v -= ti.min(v.dot(n), 0.0) * n
    return x, v


@ti.func
def keep_in_glass(x, v, margin: float, half_bottom: float, slope: float, height: float):
    """keep_in_planes for the glass of wall_plane."""
    normals, offsets = glass_planes(half_bottom, slope, height)
    return keep_in_planes(x, v, margin, normals, offsets)
