"""Study: density error against run time on the dam break, for each pressure solver over its knobs;
and WCSPH's row-to-row pressure noise in the still column, plain and Shepard-normalised.

WCSPH buys incompressibility with stiffness (c_s) and pays with a time step ~ h/c_s (the CFL
number λ is the other knob); the position-based solvers buy it with substeps and sweeps. The
error is the compression the solver leaves, averaged over particles, at the end of the run.
For the still column it is the worst row of p/(ρ0 g d) (rows one Δx deep, h from the glass and
the surface, averaged over AVERAGE_FRAMES more frames after the timed ones): the plain scheme's
rows alternate, a mode the symmetric pressure gradient hardly sees; `shepard` averages it out.
"""
import numpy as np

from sandbox.study import Case, Study

FRAMES = 15  # half a second: the column has collapsed and hit the far wall
STILL_FRAMES = 20  # the still column settles (timed) ...
AVERAGE_FRAMES = 10  # ... then its rows are averaged over ten more,
SAMPLES = 5  # five times a frame: the column's acoustic period is about one frame


def density_error(scene, case):
    if case.preset == "still":
        return row_pressure_error(scene)
    return scene.metrics()["density.mean_rel_error"]


def pressure_rows(scene):
    """Σ p_i and Σ ρ0 g d_i per row one Δx deep below the surface (the top row's mean height plus
    Δx/2), over the particles h from the side walls, the bottom and the surface."""
    p, st = scene.p, scene.state()
    x, rho = st["x"].astype(np.float64), st["rho"].astype(np.float64)
    h, dx = scene.support, scene.spacing
    pressure = np.maximum(p.rest_density * p.sound_speed ** 2 / 7 * ((rho / p.rest_density) ** 7 - 1), 0.0)
    surface = np.sort(x[:, 1])[-int(round(p.glass_bottom / dx)):].mean() + 0.5 * dx
    depth = surface - x[:, 1]
    inside = (np.abs(x[:, 0]) < 0.5 * p.glass_bottom - h) & (depth > h) & (x[:, 1] > h)
    row = np.floor(depth / dx).astype(int)
    rows = range(int(np.ceil(h / dx)), int((surface - h) / dx) - 1)
    return np.array([[pressure[inside & (row == r)].sum(), (p.rest_density * p.gravity * depth)[inside & (row == r)].sum()]
                     for r in rows])


def row_pressure_error(scene):
    """max over rows |p/(ρ0 g d) - 1|, the rows' sums taken over AVERAGE_FRAMES frames of 1/30 s,
    SAMPLES a frame."""
    sums = None
    for _ in range(AVERAGE_FRAMES * SAMPLES):
        scene.step(checked=False)
        rows = pressure_rows(scene)
        sums = rows if sums is None else sums[:len(rows)] + rows[:len(sums)]
    return float(np.abs(sums[:, 0] / sums[:, 1] - 1.0).max())


def study(quick=False):
    frames = 4 if quick else FRAMES
    cases = []
    for c in ((15.0, 30.0) if quick else (15.0, 30.0, 60.0)):
        cases.append(Case("wcsph (c_s)", "sound_speed", c, dict(sound_speed=c), frames, "dam_break"))
    for cfl in ((0.4, 0.1) if quick else (0.4, 0.2, 0.1)):
        cases.append(Case("wcsph (cfl)", "cfl", cfl, dict(cfl=cfl), frames, "dam_break"))
    for shepard in (False, True):
        for c in ((25.0,) if quick else (25.0, 50.0)):
            cases.append(Case(f"wcsph still, {'shepard' if shepard else 'plain'} (c_s)", "sound_speed", c,
                              dict(sound_speed=c, shepard=shepard, frame_time=1 / (30 * SAMPLES)),
                              SAMPLES * (2 if quick else STILL_FRAMES), "still"))
    for solver in ("pbf", "pbf_gs", "ddr"):
        for substeps in ((4, 16) if quick else (4, 8, 16, 32)):
            dt = 1 / 30 / substeps
            cases.append(Case(f"{solver} (dt)", "dt", dt, dict(solver=solver, substeps=substeps), frames,
                              "dam_break"))
        for iterations in ((1, 4) if quick else (1, 2, 4, 8)):
            cases.append(Case(f"{solver} (iterations)", "iterations", iterations,
                              dict(solver=solver, substeps=8, iterations=iterations), frames, "dam_break"))
    return Study(
        lesson="sph_beer",
        title="sph_beer: density error against run time (dam break)",
        error_measure=("density.mean_rel_error, the mean over particles of max(ρ/ρ0 - 1, 0) (ρ summed with "
                       f"the solver's kernel, WCSPH's Wendland C2 or poly6, with the glass's share) after {frames / 30:.2g} s of the dam break; "
                       "for the still column, the worst row's |p/(ρ0 g d) - 1| over the "
                       f"{AVERAGE_FRAMES} frames after its {STILL_FRAMES}."),
        cases=cases,
        error=density_error,
        notes=["WCSPH's error falls as c_s rises (about v²/c_s²) at a cost ~ c_s; the CFL number barely "
               "changes the error once stable. The position-based solvers' error falls with the "
               "substep as g dt² / h; Gauss-Seidel sweeps (pbf_gs) carry a correction through the "
               "column in one sweep, Jacobi iterations (pbf) one neighbour ring per iteration. Double density "
               "relaxation (ddr) sweeps in the same order but is a compressible model, P = k (ρ - ρ0): "
               "its error is set by its stiffness κ as well as by g dt²/h.",
               "The still column's rows: the plain scheme's pressure alternates from one particle row to "
               "the next (a mode (p_i/ρ_i² + p_j/ρ_j²) ∇W hardly sees, so time does not remove it); the "
               "Shepard-normalised density ρ_i / Σ_j V_j W_ij (shepard) averages it out for one more pass "
               "over the pairs a substep."])
