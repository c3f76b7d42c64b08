"""Bench: substeps per second of the crowd (1,000 ragdolls: 11,000 particles, 10,000 sticks and
8,000 angle constraints, 8 Jacobi iterations, contacts between the ragdolls), of the same crowd
without the contacts (one launch per frame instead of one per substep), and of the single
ragdoll, in the runtime's precision (``sandbox bench`` runs f32)."""
import sandbox
from sandbox.bench import figure, substeps_per_second


def bench(quick=False):
    repeats = 3 if quick else 7
    figures = []
    for solver in ("jacobi", "gauss_seidel"):
        crowd = sandbox.load("ragdoll", "crowd", solver=solver)
        rate = substeps_per_second(crowd, substeps=100 if quick else 200, repeats=repeats)
        n = len(crowd.bodies.x)
        figures.append(figure(f"crowd, {solver}, 8 iterations: substeps/s", rate, "1/s",
                              "target >= 200 (jacobi)" if solver == "jacobi" else ""))
        figures.append(figure(f"crowd, {solver}: particle-substeps/s", rate * n, "1/s", f"{n} particles"))
    apart = sandbox.load("ragdoll", "crowd", body_contacts=False)
    figures.append(figure("crowd, jacobi, body_contacts=false: substeps/s",
                          substeps_per_second(apart, substeps=100 if quick else 200, repeats=repeats), "1/s",
                          "the ragdolls pass through each other: one kernel launch per frame"))
    single = sandbox.load("ragdoll", "default")
    figures.append(figure("default (one ragdoll): substeps/s",
                          substeps_per_second(single, substeps=2000, repeats=repeats), "1/s",
                          "one kernel launch per frame of 20 substeps"))
    return figures
