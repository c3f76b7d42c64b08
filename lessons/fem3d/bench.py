"""``sandbox bench fem3d``: throughput of symplectic Euler on tetrahedra, per tetrahedron-substep,
for the jelly cube (neo-Hookean, no SVD) and the cantilever (corotated, one 3×3 SVD per
tetrahedron and corner)."""
import sandbox
from sandbox.bench import figure, substeps_per_second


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
    return figures
