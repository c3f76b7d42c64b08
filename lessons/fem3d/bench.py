"""``sandbox bench fem3d``: throughput of symplectic Euler on tetrahedra, per tetrahedron-substep,
for the jelly cube (neo-Hookean, no SVD) and the cantilever (corotated, one 3×3 SVD per
tetrahedron), and implicit Euler's steps per second at dt = 1/60 s on a jelly of 12³ cells."""
import sandbox
from sandbox.bench import figure, median_seconds, substeps_per_second


def bench(quick=False):
    repeats = 3 if quick else 5
    figures = []
    for label, preset, overrides in (
            ("jelly cube 12³ cells, neo-Hookean", "default", dict(nx=12, ny=12, nz=12, substeps=20)),
            ("cantilever 48×6×6 cells, corotated", "beam", dict(nx=48, ny=6, nz=6, dt=1e-5, substeps=20))):
        scene = sandbox.load("fem3d", preset, **overrides)
        tets = len(scene.tets)
        rate = substeps_per_second(scene, substeps=100 if quick else 400, repeats=repeats)
        figures.append(figure(f"symplectic Euler, {label}", rate * tets / 1e6, "M tet-substeps/s",
                              f"{tets:,} tetrahedra, {rate:.4g} substeps/s; target ≥ 3"))
    for tolerance in (1e-2, 1e-3):
        # The jelly hanging from one face (no contacts: the step is the solve), at the default E.
        scene = sandbox.load("fem3d", "default", nx=12, ny=12, nz=12, ground=False, pin="left",
                             integrator="implicit_euler", dt=1 / 60, substeps=1, tolerance=tolerance)
        scene.run_unchecked(3)  # compile, and let the warm start settle
        iterations = []

        def four_steps():
            for _ in range(4):
                scene.time += scene.advance()
                iterations.append(scene.iterations)

        seconds = median_seconds(four_steps, repeats=repeats) / 4
        figures.append(figure(f"implicit Euler, jelly 12³ cells, dt = 1/60 s, CG tolerance {tolerance:g}",
                              1 / seconds, "steps/s", f"{len(scene.tets):,} tetrahedra, median "
                              f"{sorted(iterations)[len(iterations) // 2]} CG iterations per step; target ≥ 30"))
    return figures
