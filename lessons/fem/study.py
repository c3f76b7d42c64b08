"""Study: what accuracy the finite element method buys with how much run time.

1. Mesh resolution × material: the static tip deflection of a slender cantilever (L = 10 H, ν = 0,
   deflection 0.1 % of its length) against Euler–Bernoulli theory, δ = q L⁴ / (8 E I) with
   q = ρ g H and I = H³/12 per unit depth. Solved quasi-statically by implicit Euler with a huge
   time step (dt = 10 s ≫ the beam's period): the mass term vanishes beside the stiffness and one
   Newton step lands on the static solution. Linear triangles are too stiff in bending (shear
   locking), so the error falls as cells across the height are added — about 4× per refinement.
2. Integrator × dt: the energy drift of the default cantilever swinging under gravity for 2 s.
"""

from sandbox.study import Case, Study

from .materials import MATERIALS

LENGTH, HEIGHT, YOUNGS, DENSITY, GRAVITY = 2.0, 0.2, 3e9, 1000.0, 9.81
DRIFT_SECONDS = 2.0


def euler_bernoulli_deflection(length=LENGTH, height=HEIGHT, youngs=YOUNGS, density=DENSITY, gravity=GRAVITY):
    """δ = q L⁴ / (8 E I),  q = ρ g H (weight per length),  I = H³/12 (per unit depth)."""
    return density * gravity * height * length ** 4 / (8 * youngs * height ** 3 / 12)


def cantilever(cells_across, material):
    """Parameters of the study's cantilever with ``cells_across`` cells over its height."""
    return dict(nx=10 * cells_across, ny=cells_across, length=LENGTH, height=HEIGHT, youngs=YOUNGS,
                poisson=0.0, density=DENSITY, gravity=GRAVITY, material=material,
                integrator="implicit_euler", dt=10.0, substeps=1, tolerance=1e-9, iterations=50_000)


def deflection_error(scene):
    """|δ_FEM − δ_EB| / δ_EB of a finished cantilever run."""
    exact = euler_bernoulli_deflection(scene.p.length, scene.p.height, scene.p.youngs, scene.p.density, scene.p.gravity)
    return abs(scene.metrics()["tip.deflection"] - exact) / exact


def energy_drift(scene):
    """|E(T) − E(0)| / (M g L): the change of the total energy in units of the beam's weight times its length."""
    weight_length = scene.mass_np.sum() * scene.p.gravity * scene.p.length
    return abs(scene.metrics()["energy.total"] - scene.reference_energy) / weight_length


def error(scene, case):
    return deflection_error(scene) if case.knob == "cells_across" else energy_drift(scene)


def study(quick=False):
    resolutions = [1, 2, 4, 8] if quick else [1, 2, 4, 8, 16]
    materials = ("linear", "neo_hookean") if quick else MATERIALS
    cases = [Case(material, "cells_across", k, cantilever(k, material), frames=2, preset="beam")
             for material in materials for k in resolutions]
    frame = 1 / 60
    frames = int(round(DRIFT_SECONDS / frame))
    substeps = {"symplectic_euler": [10, 20, 40] if quick else [10, 20, 40, 80, 160],
                "implicit_euler": [1, 2, 4] if quick else [1, 2, 4, 8, 16]}
    for integrator, counts in substeps.items():
        cases += [Case(integrator, "dt", frame / n, dict(integrator=integrator, dt=frame / n, substeps=n,
                                                          tolerance=1e-8, iterations=1000),
                       frames=frames, preset="beam") for n in counts]
    return Study(
        lesson="fem",
        title="fem: deflection error and energy drift against run time",
        error_measure=("for knob cells_across: |δ − δ_EB| / δ_EB, the relative error of the static tip deflection of a "
                       f"{LENGTH} m × {HEIGHT} m cantilever (ν = 0, E = {YOUNGS:g} Pa) against δ_EB = q L⁴/(8 E I); "
                       f"for knob dt: |E(T) − E(0)| / (M g L) of the default cantilever after T = {DRIFT_SECONDS} s."),
        cases=cases,
        error=error,
        notes=["The cantilever cases take two quasi-static steps of dt = 10 s: their run time per simulated second "
               "is that of a static solve spread over 20 s, comparable between meshes only.",
               "Linear triangles lock in bending: 1 cell across the height gives 75 % error, 16 cells 0.4 %; "
               "every material agrees at this small deflection (they all linearise to linear elasticity).",
               "Symplectic Euler's energy error stays bounded and falls with dt; implicit Euler loses energy "
               "(numerical damping), less with smaller dt."])
