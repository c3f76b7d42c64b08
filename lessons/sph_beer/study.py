"""Study: density error against run time on the dam break, for each pressure solver over its knobs.

WCSPH buys incompressibility with stiffness (c_s) and pays with a time step ~ h/c_s (the CFL
number λ is the other knob); the position-based solvers buy it with substeps and sweeps. The
error is the compression the solver leaves, averaged over particles, at the end of the run.
"""
from sandbox.study import Case, Study

FRAMES = 15  # half a second: the column has collapsed and hit the far wall


def density_error(scene, case):
    return scene.metrics()["density.mean_rel_error"]


def study(quick=False):
    frames = 4 if quick else FRAMES
    cases = []
    for c in ((15.0, 30.0) if quick else (15.0, 30.0, 60.0)):
        cases.append(Case("wcsph (c_s)", "sound_speed", c, dict(sound_speed=c), frames, "dam_break"))
    for cfl in ((0.4, 0.1) if quick else (0.4, 0.2, 0.1)):
        cases.append(Case("wcsph (cfl)", "cfl", cfl, dict(cfl=cfl), frames, "dam_break"))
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
                       f"the solver's kernel, WCSPH's Wendland C2 or poly6, with the glass's share) after {frames / 30:.2g} s of the dam break."),
        cases=cases,
        error=density_error,
        notes=["WCSPH's error falls as c_s rises (about v²/c_s²) at a cost ~ c_s; the CFL number barely "
               "changes the error once stable. The position-based solvers' error falls with the "
               "substep as g dt² / h; Gauss-Seidel sweeps (pbf_gs) carry a correction through the "
               "column in one sweep, Jacobi iterations (pbf) one neighbour ring per iteration. Double density "
               "relaxation (ddr) sweeps in the same order but is a compressible model, P = k (ρ - ρ0): "
               "its error is set by its stiffness κ as well as by g dt²/h."])
