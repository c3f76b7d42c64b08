"""sph_beer: kernels, neighbour search, density, hydrostatics, conservation, containment, the guard
at the CFL limit, parameter checks and determinism (f64, from conftest)."""
import math

import numpy as np
import pytest
import taichi as ti

import sandbox
from helpers import numerical_gradient, run_cli, state_digest

from lessons.sph_beer import neighbours
from lessons.sph_beer.smoothing import (poly6, poly6_gradient, spiky, spiky_gradient, viscosity_gradient,
                                        viscosity_kernel, viscosity_laplacian, wall_fraction, wall_fraction_slope,
                                        wendland_c2, wendland_c2_gradient, wendland_wall_fraction,
                                        wendland_wall_fraction_slope)

vec2 = sandbox.vec2

H = 0.1  # support radius of the kernel tests (m)


@ti.kernel
def evaluate_kernels(r: ti.types.ndarray(), h: float, values: ti.types.ndarray(),
                     gradients: ti.types.ndarray()):
    """W and ∇W of poly6, spiky, viscosity and Wendland C2, and Φ, Φ' of the wall for poly6 and
    Wendland C2 (for r[i, 0] as d), at points r (N, 2).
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


def kernel_table(points, h=H):
    points = np.ascontiguousarray(points, dtype=np.float64)
    values = np.zeros((len(points), 7))
    gradients = np.zeros((len(points), 6, 2))
    evaluate_kernels(points, h, values, gradients)
    return values, gradients


# -- kernels -------------------------------------------------------------------------------------
def test_each_kernel_integrates_to_one_over_its_disc():
    # Polar Gauss-Legendre quadrature with r = h s² (dr = 2 h s ds) to tame the viscosity kernel's
    # ln r; the kernels are radial, so one ray suffices: ∫W dA = 2π ∫ W(r) r dr.
    s, w = np.polynomial.legendre.leggauss(400)
    s, w = 0.5 * (s + 1), 0.5 * w
    r = H * s ** 2
    values, _ = kernel_table(np.stack([r, np.zeros_like(r)], axis=1))
    for k, name in ((0, "poly6"), (1, "spiky"), (2, "viscosity"), (5, "wendland_c2")):
        integral = 2 * math.pi * np.sum(w * values[:, k] * r * 2 * H * s)
        assert integral == pytest.approx(1.0, abs=1e-6), name


def test_kernel_gradients_match_central_differences():
    rng = np.random.default_rng(1)
    angle = rng.uniform(0, 2 * math.pi, 40)
    radius = rng.uniform(0.05, 0.95, 40) * H
    points = np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1)
    _, gradients = kernel_table(points)
    for k, value in ((0, 0), (1, 1), (2, 2), (4, 5)):  # (gradient, value) columns; 4, 5: Wendland C2
        for p, g in zip(points, gradients[:, k]):
            numeric = numerical_gradient(lambda q: kernel_table(q[None])[0][0, value], p, eps=1e-7)
            assert np.allclose(g, numeric, rtol=1e-5, atol=1e-6 * np.abs(g).max()), k


def poly6_reference(r2):
    return np.where(r2 < H * H, 4 / (math.pi * H ** 8) * (H * H - r2) ** 3, 0.0)


def wendland_reference(r2):
    q = np.sqrt(np.minimum(r2, H * H)) / H
    return np.where(r2 < H * H, 7 / (math.pi * H ** 2) * (1 - q) ** 4 * (1 + 4 * q), 0.0)


@pytest.mark.parametrize("column, kernel", [(3, poly6_reference), (6, wendland_reference)], ids=["poly6", "wendland_c2"])
def test_wall_fraction_is_the_half_plane_integral_and_its_slope(column, kernel):
    # Φ(d) against a brute-force 2D quadrature of the kernel beyond the wall, Φ' against central
    # differences and against -∫ W along the wall's chord (Gauss-Legendre): the closed forms.
    d = np.array([0.0, 1e-4, 0.1, 0.3, 0.6, 0.9, 0.99, 1.0]) * H
    values, gradients = kernel_table(np.stack([d, np.zeros_like(d)], axis=1))
    n = 600
    y, x = np.meshgrid((np.arange(n) + 0.5) / n * H, (np.arange(2 * n) + 0.5) / n * H - H, indexing="ij")
    for di, phi in zip(d, values[:, column]):
        w = kernel(x ** 2 + (y + di) ** 2)  # points beyond the wall, which lies at distance di
        assert phi == pytest.approx(w.sum() * (H / n) ** 2, abs=1e-4)
    assert values[0, column] == pytest.approx(0.5, abs=1e-12) and values[-1, column] == pytest.approx(0.0, abs=1e-12)
    t, wt = np.polynomial.legendre.leggauss(200)
    slopes = gradients[:, (column - 3) // 3 * 2 + 3, 0]  # column 3 -> gradient 3, column 6 -> gradient 5
    for di, slope in zip(d[1:-1], slopes[1:-1]):
        if di < 0.95 * H:  # nearer h, Φ ~ (1 - d/h)^4.5 is below what a difference resolves
            numeric = numerical_gradient(lambda q: kernel_table([[q[0], 0.0]])[0][0, column], [di], eps=1e-7)[0]
            assert slope == pytest.approx(numeric, rel=1e-5)
        half = math.sqrt(H * H - di * di)
        u = 0.5 * half * (t + 1)  # the half chord [0, half], twice: the integrand is smooth there
        chord = half * np.sum(wt * kernel(di * di + u ** 2))
        assert slope == pytest.approx(-chord, rel=1e-9, abs=1e-12 / H)


# -- neighbour search ------------------------------------------------------------------------------
def grid_neighbours(scene, x):
    scene.x.from_numpy(x)
    scene.rebuild_grid(scene.x)
    out = np.zeros((len(x), 256), np.int32)
    count = np.zeros(len(x), np.int32)
    neighbours.list_neighbours(scene.x, *scene.active(), scene.cell_start, scene.order,
                               scene.grid_origin[0], scene.grid_origin[1], scene.support, scene.nx, scene.ny,
                               out, count)
    assert count.max() <= out.shape[1]
    return [set(out[i, :count[i]].tolist()) for i in range(len(x))]


def test_neighbour_search_equals_brute_force():
    scene = sandbox.load("sph_beer", "still", n_particles=600)
    h, n = scene.support, scene.p.n_particles
    x0, y0 = scene.grid_origin
    x1, y1 = x0 + scene.nx * h, y0 + scene.ny * h
    rng = np.random.default_rng(7)
    x = np.stack([rng.uniform(x0, x1, n), rng.uniform(y0, y1, n)], axis=1)
    # On cell borders, exactly h apart across a border, at the grid's edges, and crowded in one cell.
    x[:60, 0] = x0 + rng.integers(0, scene.nx, 60) * h
    x[60:120, 1] = y0 + rng.integers(0, scene.ny, 60) * h
    x[120:140] = x[100:120] + [h, 0.0]
    x[140:160] = np.stack([np.full(20, x0), rng.uniform(y0, y1, 20)], axis=1)
    x[160:180] = np.stack([rng.uniform(x0, x1, 20), np.full(20, y1)], axis=1)
    x[180:260] = [x0 + 3.5 * h, y0 + 4.5 * h] + rng.uniform(-0.5, 0.5, (80, 2)) * h
    found = grid_neighbours(scene, x)
    d2 = ((x[:, None, :] - x[None, :, :]) ** 2).sum(-1)
    brute = [set(np.flatnonzero((d2[i] < h * h) & (np.arange(n) != i)).tolist()) for i in range(n)]
    assert found == brute
    assert sum(len(s) for s in brute[180:260]) >= 80 * 60  # the crowded cell really is crowded
    order = scene.order.to_numpy()
    assert sorted(order.tolist()) == list(range(n))  # the counting sort is a permutation


# -- density, hydrostatics ----------------------------------------------------------------------------
def test_lattice_at_rest_spacing_has_rest_density_inside():
    scene = sandbox.load("sph_beer", "still", walls=False, gravity=0.0, n_particles=24 * 24)
    dx = scene.spacing
    k = (np.arange(24) - 11.5) * dx
    x = np.stack(np.meshgrid(k, k + 0.2), -1).reshape(-1, 2)
    scene.x.from_numpy(x)
    scene.measure()
    rho = scene.rho.to_numpy() / scene.p.rest_density
    interior = np.abs(x - [0, 0.2]).max(axis=1) < 12 * dx - scene.support
    assert interior.sum() > 100
    assert np.abs(rho[interior] - 1.0).max() < 0.01


def test_shepard_density_averages_out_a_row_to_row_alternation():
    # Even rows packed 3% closer across, odd rows 3% wider: the summed density alternates from row
    # to row. ρ_i / Σ_j V_j W_ij (shepard) is a kernel-weighted harmonic mean of the neighbours'
    # densities, so the alternation shrinks more than tenfold; the mean stays where it was.
    means = {}
    for shepard in (False, True):
        scene = sandbox.load("sph_beer", "still", walls=False, gravity=0.0, n_particles=24 * 24, shepard=shepard)
        dx = scene.spacing
        k = (np.arange(24) - 11.5) * dx
        xs, ys = np.meshgrid(k, k + 0.2)
        row = np.repeat(np.arange(24), 24)
        x = np.stack([xs.reshape(-1) * np.where(row % 2 == 0, 0.97, 1.03), ys.reshape(-1)], axis=1)
        scene.x.from_numpy(x)
        scene.measure()
        rho = scene.rho.to_numpy() / scene.p.rest_density
        inside = (np.abs(x[:, 0]) < 8 * dx) & (np.abs(x[:, 1] - 0.2) < 11 * dx - scene.support)
        means[shepard] = (rho[inside & (row % 2 == 0)].mean(), rho[inside & (row % 2 == 1)].mean())
    (even, odd), (even_s, odd_s) = means[False], means[True]
    assert even - odd > 0.002 and abs(even_s - odd_s) < 0.1 * (even - odd)
    assert 0.5 * (even_s + odd_s) == pytest.approx(0.5 * (even + odd), abs=1e-3)


def hydrostatic_ratio(scene):
    """∫ p dA / (ρ0 g W D²/2): the Tait pressure integrated over the column, Σ V_i p_i with
    V_i = m/ρ_i, against that of p = ρ0 g d over a column of depth D = N m/(ρ0 W) (by its mass,
    so no free-surface position has to be guessed)."""
    p = scene.p
    st = scene.state()
    b = p.rest_density * p.sound_speed ** 2 / 7
    pressure = np.maximum(b * ((st["rho"] / p.rest_density) ** 7 - 1), 0.0)
    width = p.glass_bottom
    depth = len(st["x"]) * scene.mass / (p.rest_density * width)
    return np.sum(scene.mass / st["rho"] * pressure) / (p.rest_density * p.gravity * width * depth ** 2 / 2)


def pressure_at_depths(scene, depths):
    """p(d)/(ρ0 g d) at the given depths d below the free surface, on three vertical lines at
    x = 0 and ±(W/2 - h)/2: the SPH interpolation of the Tait pressure, Shepard-normalised,
    p(x) = Σ_j V_j p_j W(x - x_j) / Σ_j V_j W(x - x_j), V_j = m/ρ_j, W = poly6 (the normalisation
    keeps it consistent where the kernel is short of particles). The surface is the top row of
    particles (the mean height of the W/Δx highest) plus Δx/2, not the depth by mass N m/(ρ0 W):
    the interior is packed at 1/Δx² (within 1%: test_still_column_pressure_row_by_row), but the
    rows at the glass and at the surface are not, so the depth by mass misplaces the surface."""
    p = scene.p
    st = scene.state()
    x, rho = st["x"], st["rho"]
    h, dx = scene.support, scene.spacing
    pressure = np.maximum(p.rest_density * p.sound_speed ** 2 / 7 * ((rho / p.rest_density) ** 7 - 1), 0.0)
    surface = np.sort(x[:, 1])[-int(round(p.glass_bottom / dx)):].mean() + 0.5 * dx
    lines = np.array([-0.5, 0.0, 0.5]) * (0.5 * p.glass_bottom - h)
    probes = np.array([[a, surface - d] for a in lines for d in depths])
    r2 = ((probes[:, None, :] - x[None]) ** 2).sum(-1)
    weight = np.where(r2 < h * h, (h * h - r2) ** 3, 0.0) / rho  # ∝ V_j W, the constant cancels
    estimate = (weight @ pressure / weight.sum(axis=1)).reshape(len(lines), -1).mean(axis=0)
    return estimate / (p.rest_density * p.gravity * depths), surface


def pressure_by_rows(scene):
    """Per row of particles one Δx deep, counted from the surface (as in pressure_at_depths), away
    from the side walls and the bottom by h and from the surface by h: (row, Σ p_i, Σ ρ0 g d_i,
    particles); p_i the Tait pressure of the solver's density, d_i the particle's depth."""
    p = scene.p
    st = scene.state()
    x, rho = st["x"], st["rho"]
    h, dx = scene.support, scene.spacing
    pressure = np.maximum(p.rest_density * p.sound_speed ** 2 / 7 * ((rho / p.rest_density) ** 7 - 1), 0.0)
    surface = np.sort(x[:, 1])[-int(round(p.glass_bottom / dx)):].mean() + 0.5 * dx
    depth = surface - x[:, 1]
    inside = (np.abs(x[:, 0]) < 0.5 * p.glass_bottom - h) & (depth > h) & (x[:, 1] > h)
    row = np.floor(depth / dx).astype(int)
    rows = np.arange(int(np.ceil(h / dx)), int((surface - h) / dx))
    sums = [(pressure[inside & (row == r)].sum(), (p.rest_density * p.gravity * depth)[inside & (row == r)].sum(),
             (inside & (row == r)).sum()) for r in rows]
    return rows, np.array(sums)


#: Samples per frame of the still column: its acoustic period 4 D/c_s (0.032 s) is about one frame,
#: so sampling once a frame aliases the ringing into a slow beat (measured: the integral drifted
#: from 0.86 to 1.04 over 20 frames) instead of averaging it out.
SAMPLES_PER_FRAME = 5


@pytest.fixture(scope="module")
def settled_column():
    k = SAMPLES_PER_FRAME
    scene = sandbox.load("sph_beer", "still", frame_time=1 / (30 * k))
    rec = scene.run(20 * k)  # 20 frames of 1/30 s to settle
    # Probe depths from h below the surface to h above the bottom, Δx/2 apart.
    depths = np.arange(scene.support, 0.9 * scene.p.fill * scene.p.glass_height - scene.support,
                       0.5 * scene.spacing)
    ratios, profiles, row_sums = [], [], 0.0
    for _ in range(10 * k):  # average over 10 frames, ~10 periods of the acoustic ringing
        scene.step()
        ratios.append(hydrostatic_ratio(scene))
        profile, surface = pressure_at_depths(scene, depths)
        profiles.append(np.where(depths < surface - scene.support, profile, np.nan))
        rows, sums = pressure_by_rows(scene)
        row_sums = row_sums + sums[:len(rows) - 1]  # the deepest row comes and goes with the ringing
    scene.rows = rows[:-1], row_sums
    return scene, rec, np.array(ratios), (depths, np.nanmean(profiles, axis=0))


def test_still_column_is_hydrostatic(settled_column):
    scene, _, ratios, _ = settled_column
    assert ratios.mean() == pytest.approx(1.0, abs=0.05)


def test_still_column_pressure_within_5_percent_depth_by_depth(settled_column):
    # Issue 7: p(d) against ρ0 g d probe by probe (pressure_at_depths), averaged over 10 frames,
    # within 5% both ways, and the least-squares line p = a + b d has the slope ρ0 g within 5%.
    # Measured 1.012-1.036 and a slope of 1.011 ρ0 g (Wendland C2 for the density and the force:
    # no pairs; README); a pressure force 10% too weak gives 1.14-1.17 (slope 1.13), one 10% too
    # strong 0.92-0.94 (slope 0.92): both fail.
    scene, _, _, (depths, ratio) = settled_column
    ok = np.isfinite(ratio)
    assert ok.sum() >= 50  # probes over most of the column's ~40 Δx
    assert 0.95 < ratio[ok].min() and ratio[ok].max() < 1.05
    pressure = ratio[ok] * scene.p.rest_density * scene.p.gravity * depths[ok]
    slope, _ = np.polyfit(depths[ok], pressure, 1)
    assert slope / (scene.p.rest_density * scene.p.gravity) == pytest.approx(1.0, abs=0.05)


def test_still_column_pressure_row_by_row(settled_column):
    # Issue 25: p/(ρ0 g d) row by row (rows one Δx deep, h from the glass and the surface, summed
    # over 10 frames), without the smoothing over h of the probes above. The rows alternate, high
    # and low, a frozen mode the symmetric pressure gradient (p_i/ρ_i² + p_j/ρ_j²) ∇W hardly sees,
    # so neither time nor viscosity removes it; it is largest just below the surface. Stated
    # tolerances: every row within 40%; every row deeper than 10 Δx within 10%; the mean of two
    # neighbouring rows deeper than 2h within 5%. (A pair pressure force 10% too weak raises every
    # row by ~15%: the first and the deep rows fail.)
    scene, _, _, _ = settled_column
    rows, sums = scene.rows
    assert len(rows) >= 25 and sums[:, 2].min() >= 50  # most of the column's ~40 rows, each well filled
    ratio = sums[:, 0] / sums[:, 1]
    assert np.abs(ratio - 1.0).max() < 0.4, np.round(ratio, 3)
    assert np.abs(ratio[rows >= 10] - 1.0).max() < 0.1, np.round(ratio, 3)
    deep = ratio[rows >= 2 * scene.p.h]
    assert np.abs(0.5 * (deep[1:] + deep[:-1]) - 1.0).max() < 0.05, np.round(ratio, 3)
    assert np.all(np.diff(np.sign(np.diff(ratio))) != 0)  # high, low, high, ...: the rows alternate
    # The interior is packed at the nominal 1/Δx²: particles per row and sample over the row's width.
    packing = sums[:, 2] / (10 * SAMPLES_PER_FRAME) / ((scene.p.glass_bottom - 2 * scene.support) / scene.spacing)
    assert np.median(packing) == pytest.approx(1.0, abs=0.01)


def test_still_column_has_no_paired_particles(settled_column):
    # poly6's pressure force drew ~99% of the particles into coincident pairs (nearest neighbour
    # < 0.3 Δx); Wendland C2's gradient peaks inside the nearest neighbour and leaves none or a few.
    from scipy.spatial import cKDTree
    scene, _, _, _ = settled_column
    x = scene.state()["x"]
    nearest, _ = cKDTree(x).query(x, 2)
    assert np.mean(nearest[:, 1] < 0.3 * scene.spacing) < 0.01


def test_still_column_settles_with_small_density_error(settled_column):
    scene, rec, _, _ = settled_column
    kinetic = rec["energy.kinetic"]
    k = SAMPLES_PER_FRAME  # records per frame of 1/30 s
    assert kinetic[-3 * k:].max() < 0.5 * kinetic[k:4 * k].max()
    v_max = math.sqrt(2 * scene.p.gravity * scene.p.fill * scene.p.glass_height)
    assert scene.p.sound_speed == pytest.approx(10 * v_max, rel=0.3)  # c_s ≈ 10 v_max
    assert rec["density.mean_rel_error"][-5:].max() <= 0.01
    assert rec["particles.escaped"].max() == 0


# -- conservation ---------------------------------------------------------------------------------------
def test_pressure_forces_conserve_momentum_without_gravity_and_walls():
    scene = sandbox.load("sph_beer", "still", walls=False, gravity=0.0, compression=2.0)
    rng = np.random.default_rng(3)
    v = rng.normal(0.0, 0.1, (scene.p.n_particles, 2))
    scene.v.from_numpy(v - v.mean(axis=0))
    for _ in range(3):  # not run(): the guard's energy scale is M g H, and g = 0 here
        scene.time += scene.advance()
    scene.state_changed(rebase_energy=False)
    v = scene.state()["v"]
    assert scene.metrics()["energy.kinetic"] > 10 * 0.5 * scene.mass * 0.01 * len(v)  # it did push
    momentum = scene.mass * v.sum(axis=0)
    assert np.abs(momentum).max() <= 1e-12 * scene.mass * np.linalg.norm(v, axis=1).sum()


def test_particle_count_and_mass_are_conserved_and_nothing_leaks_when_shaken():
    scene = sandbox.load("sph_beer", "shake", n_particles=1500, bubbles=10)
    n = scene.p.n_particles
    rec = scene.run(15)
    assert scene.state()["x"].shape == (n, 2)
    assert sorted(scene.order.to_numpy().tolist()) == list(range(n))
    assert rec["particles.escaped"].max() == 0
    assert np.isfinite(scene.state()["x"]).all()


def test_compressed_relaxes_with_the_guard_silent():
    scene = sandbox.load("sph_beer", "compressed", n_particles=600)
    first = scene.metrics()["density.mean_rel_error"]
    rec = scene.run(4)  # the guard runs every frame
    assert first > 1.5  # it does start at about 3 ρ0
    assert rec["density.mean_rel_error"][-1] < 0.02
    # A few particles squeezed together may stay paired (WCSPH's Wendland C2 gradient, like poly6's,
    # vanishes at r = 0, README): under 3%.
    rho = scene.state()["rho"] / scene.p.rest_density
    assert np.count_nonzero(rho > 1.1) < 0.03 * len(rho)
    assert rec["particles.escaped"].max() == 0


def test_pour_fills_the_glass_without_leaks():
    scene = sandbox.load("sph_beer", "pour", n_particles=800, bubbles=0)
    rec = scene.run(12)
    assert rec["particles.escaped"].max() == 0
    born = np.count_nonzero(scene.initial_conditions()[3] <= scene.time)
    rate = scene.p.tap_width * scene.p.pour_speed / scene.spacing  # rows of tap_width, Δx apart
    assert abs(born - rate * scene.time) <= scene.p.tap_width
    assert scene.active_count() == born


@pytest.mark.parametrize("solver", ["pbf", "pbf_gs", "ddr"])
def test_position_based_solvers_are_stable_at_frame_sized_steps(solver):
    # One substep of 1/30 s per frame, in the violent shake: the guard stays silent and nothing
    # leaks. The Gauss-Seidel sweeps also keep the beer from being crushed (mean compression < 1);
    # the Jacobi iterations, one neighbour ring each, do not (the study shows it).
    scene = sandbox.load("sph_beer", "shake", solver=solver, substeps=1, n_particles=1500, bubbles=0)
    assert scene.p.frame_time / scene.p.substeps == pytest.approx(1 / 30)
    rec = scene.run(20)
    assert rec["particles.escaped"].max() == 0
    assert np.isfinite(scene.state()["v"]).all()
    if solver == "pbf_gs":
        assert rec["density.mean_rel_error"][-5:].mean() < 1.0


def test_double_density_relaxation_holds_the_shaken_beer():
    # Clavet's relaxation at the glass's 6 substeps x 1 sweep: the guard stays silent, nothing
    # leaks, and the beer is compressed by a few per cent (a softer fluid than pbf_gs's).
    scene = sandbox.load("sph_beer", "shake", solver="ddr", n_particles=1500, bubbles=0)
    rec = scene.run(20)
    assert rec["particles.escaped"].max() == 0
    assert rec["density.mean_rel_error"][-5:].mean() < 0.1


def test_the_foam_head_stays_on_the_beer_while_sloshed():
    # Foam is lighter than beer, not lighter than air: thrown up by the slosh it falls back onto the
    # beer. Measured: at most 1.3% of the foam is ever farther than 3 h from the beer; with foam
    # falling at w g in the air (the old g_foam = (w - c) g) a third of it drifted above the beer.
    from scipy.spatial import cKDTree
    scene = sandbox.load("sph_beer", "default", n_particles=1500, bubbles=0, foam_life=1e6)
    adrift = []
    for frame in range(60):
        scene.step()
        x, kind = scene.state()["x"], scene.state()["kind"]
        distance, _ = cKDTree(x[kind == 0]).query(x[kind == 1])
        adrift.append(np.mean(distance > 3 * scene.support))
        if frame == 29:
            gx, gy = scene.gravity_vector(scene.time)
            height = x @ -np.array([gx, gy]) / scene.p.gravity  # along -g: "up" in the tilted glass
            foam, beer = height[kind == 1], height[kind == 0]
            assert foam.size and np.median(foam) > np.quantile(beer, 0.9)  # a head, on top
    assert max(adrift) < 0.05


#: The default glass's mean compression at rest (6 substeps x 1 sweep): 0.113 after 300 damped
#: substeps with the slosh off; the settled start's first 30 frames, sloshed, 0.105-0.117 (measured).
SETTLED_COMPRESSION = 0.11


def stays_settled(compression):
    """Every frame's mean compression within 20% of the settled value."""
    return bool(np.all(np.abs(np.asarray(compression) / SETTLED_COMPRESSION - 1.0) <= 0.2))


@pytest.fixture(scope="module")
def settled_glass():
    scene = sandbox.load("sph_beer", "default")
    start = scene.state()
    return scene, start, scene.metrics()


def test_the_settled_glass_starts_at_rest_in_the_glass_with_the_foam_on_top(settled_glass):
    scene, start, first = settled_glass
    assert scene.p.settle > 0 and first["energy.kinetic"] == 0.0 and first["particles.escaped"] == 0
    x, kind = start["x"], start["kind"]
    foam, beer = x[kind == 1], x[kind == 0]
    assert len(foam) == np.count_nonzero(sandbox.load("sph_beer", "default", settle=0).state()["kind"] == 1)
    # Above the beer column by column: no beer particle within Δx sideways lies higher than a foam one.
    beer_above = [beer[np.abs(beer[:, 0] - f[0]) < scene.spacing, 1].max(initial=-np.inf) for f in foam]
    assert np.all(np.array(beer_above) < foam[:, 1])
    assert start["bubble_x"][:, 1].max() < beer[:, 1].max()  # the bubbles start in the beer


def test_the_settled_glass_stays_near_its_settled_compression_and_the_rest_lattice_does_not(settled_glass):
    # From the square lattice at the rest spacing the beer falls into the solver's compression and
    # bounces: 0.0001 at frame 0, 0.32 at frame 12, 0.005 at frame 21 (measured); settled, 0.105-0.117.
    scene, start, _ = settled_glass
    settled = scene.run(30)["density.mean_rel_error"]  # frames 0-30
    assert stays_settled(settled), settled
    lattice = sandbox.load("sph_beer", "default", settle=0).run(30)["density.mean_rel_error"]
    assert not stays_settled(lattice) and max(lattice) > 2 * SETTLED_COMPRESSION
    scene.reset()  # the window's r key: the same settled start
    assert all(np.array_equal(value, start[key]) for key, value in scene.state().items())


#: Kinetic energy (J/m) between the sloshed glass's and a ringing one's: over frames 10-60 the
#: default glass at its 6 substeps x 1 sweep has a median of 57 (max 93); at the solvers' 4 x 2 the
#: column bounces on top of the slosh, median 796 (max 1357), compression 0.12-0.16 (measured).
RINGING_ENERGY = 200.0


def test_the_sloshed_glass_at_its_steps_is_calm_where_four_by_two_sweeps_ring():
    calm = sandbox.load("sph_beer", "default").run(60)
    ringing = sandbox.load("sph_beer", "default", substeps=4, iterations=2).run(60)
    assert np.median(calm["energy.kinetic"][10:]) < RINGING_ENERGY < np.median(ringing["energy.kinetic"][10:])
    assert stays_settled(calm["density.mean_rel_error"]) and calm["particles.escaped"].max() == 0


# -- the guard at the CFL limit ---------------------------------------------------------------------------
def test_wcsph_beyond_the_cfl_limit_is_stopped_by_the_guard():
    stable_dt = 0.4 * sandbox.load("sph_beer", "dam_break", n_particles=400).support / 30.0
    scene = sandbox.load("sph_beer", "dam_break", n_particles=400, adaptive=False, dt=8 * stable_dt)
    with pytest.raises(sandbox.InstabilityError) as err:
        scene.run(30)
    assert "CFL" in str(err.value) and ">" in str(err.value)


# -- parameters -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("overrides", [dict(h=0.0), dict(h=-1.0), dict(rest_density=0.0),
                                       dict(rest_density=-5.0), dict(viscosity=-0.1),
                                       dict(glass_bottom=0.002, glass_top=0.002, n_particles=50),
                                       dict(glass_height=0.01, n_particles=40),
                                       dict(glass_top=0.01)])
def test_bad_parameters_are_refused(overrides):
    with pytest.raises(sandbox.ParamError):
        sandbox.load("sph_beer", "still", **overrides)


# -- determinism ------------------------------------------------------------------------------------------
def test_deterministic_across_runs_and_threads():
    overrides = dict(n_particles=500, bubbles=8)
    one = state_digest("sph_beer", "default", overrides, frames=3, threads=1)
    two = state_digest("sph_beer", "default", overrides, frames=3, threads=2)
    again = state_digest("sph_beer", "default", overrides, frames=3, threads=2)
    assert one == two == again


def test_arrow_keys_tilt_the_glass_within_its_range():
    scene = sandbox.load("sph_beer", "still", n_particles=400)
    assert scene.key("left") and scene.p.tilt == pytest.approx(-math.radians(5))
    gx, _ = scene.gravity_vector(scene.time)
    assert gx < 0  # ← sends the beer left
    assert scene.key("right") and scene.key("right") and scene.p.tilt == pytest.approx(math.radians(5))
    for _ in range(40):
        scene.key("right")
    assert scene.p.tilt == 1.6  # the tilt's upper bound
    assert not scene.key("x")
    scene.run(1)  # the guard measures from the new tilt: no false alarm


def test_render_smoke(tmp_path):
    out = run_cli("render", "sph_beer", "--scene", "default", "--frames", "2", "--size", "96",
                  "--set", "n_particles=800", "--out", str(tmp_path / "beer.gif"))
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "beer.gif").stat().st_size > 0


def test_numpy_reference_of_the_bench_takes_the_same_wcsph_substep():
    # The bench's vectorised NumPy substep (cKDTree pairs, bincount sums) against the kernels.
    from lessons.sph_beer.bench import numpy_wcsph_substep
    scene = sandbox.load("sph_beer", "dam_break", n_particles=500, tilt=0.3)
    scene.run(2)
    x, v = scene.state()["x"], scene.state()["v"]
    dt = scene.wcsph_limit()
    x_ref, v_ref = numpy_wcsph_substep(x, v, dt, scene)
    scene.wcsph_substep(dt)
    assert np.allclose(scene.state()["x"], x_ref, rtol=0, atol=1e-12)
    assert np.allclose(scene.state()["v"], v_ref, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("solver", ["wcsph", "pbf_gs"])
def test_a_neighbour_list_too_short_takes_the_same_step_and_grows(solver):
    # WCSPH gathers from the cells where a particle's list is full, PBF lists again with more room:
    # either way the step is the one a long enough list takes, and the list is longer afterwards.
    steps = []
    for room in (None, 2):
        scene = sandbox.load("sph_beer", "dam_break", n_particles=400, solver=solver)
        if room:
            scene.grow_neighbour_list(room // 2)
        assert scene.neighbour_list.shape[1] == (room or scene.neighbour_list.shape[1])
        scene.run(2)
        steps.append(scene.state()["x"])
        most = scene.neighbour_count.to_numpy().max()
        assert most > 2 and scene.neighbour_list.shape[1] >= most
    # to round-off: the two loops compile to different fused multiply-adds
    assert np.abs(steps[0] - steps[1]).max() <= 1e-12
