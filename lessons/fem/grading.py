"""The grader's checks for the fem lab (see sandbox/grade.py and exercise.py).

Unit checks compare each function with the lesson's own on random inputs, degenerate ones included
(ν = 0 and ν → 1/2; coincident, collinear and mirrored corners; rotations, reflections, flat and
near-singular F; a zero stress, a zero area). Scene checks run the lesson with the student's
functions installed: the forces against −∂E/∂x of the lesson's own energy, the cantilever against
Euler–Bernoulli theory, the swinging beam's energy, and the crushed block's recovery.
"""
import math

import numpy as np
import taichi as ti

from sandbox.exercise import (Check, Exercise, Question, advance, answer_checks, case_seed, compare,
                              map_function, preset_values)
from sandbox.submission import load_with
from sandbox.tape import observe

from . import elements, materials
from . import scene as lesson
from .study import cantilever, euler_bernoulli_deflection

# The lesson's own functions, kept before any submission is installed in their place.
REFERENCE = {"lame": materials.lame, "deformation_gradient": elements.deformation_gradient,
             "piola_stress": materials.piola_stress, "corner_force": elements.corner_force}

# The module whose global each is: the scene calls lame, the kernels the other three.
EXERCISES = [Exercise(name, "lessons.fem.scene" if name == "lame" else "lessons.fem.kernels") for name in REFERENCE]


def _rotation(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def _deformations(n=64, seed=3):
    """Random F and Lamé parameters; the first rows are the degenerate ones."""
    rng = np.random.default_rng(case_seed(seed))
    F = np.eye(2) + 0.3 * rng.standard_normal((n, 2, 2))
    F[32:48] = rng.standard_normal((16, 2, 2))           # large deformations, about half inverted
    F[0] = np.eye(2)                                     # at rest
    F[1] = _rotation(0.7)                                # a rigid rotation
    F[2] = np.diag([1.0, -1.0])                          # a reflection, J = −1
    F[3] = _rotation(-1.2) @ np.diag([1.0, 1e-9])        # near-singular
    F[4] = 0.0                                           # collapsed to a point
    F[5] = [[1.0, 2.0], [0.5, 1.0]]                      # collapsed onto a line, J = 0
    F[6] = _rotation(0.4) @ np.diag([2.0, 0.1])          # J = J_EXTEND exactly
    F[7] = _rotation(2.0) @ np.diag([-0.5, 1.5])         # inverted
    F[8] = _rotation(0.3) @ np.diag([0.3, 0.5])          # squashed, J < J_EXTEND
    mu, lam = rng.uniform(0.1, 10.0, n), rng.uniform(0.1, 10.0, n)
    lam[9], mu[10] = 0.0, 0.0
    return F, mu, lam


def check_lame(sub):
    rng = np.random.default_rng(case_seed(4))
    youngs = 10 ** rng.uniform(3, 10, 64)
    poisson = rng.uniform(-0.9, 0.49, 64)
    poisson[:4] = 0.0, 0.49, 0.4999, -0.5
    got = observe("lame", lambda: np.array([sub.lame(float(E), float(nu)) for E, nu in zip(youngs, poisson)],
                                           dtype=np.float64), shape=(len(youngs), 2))
    want = np.array([REFERENCE["lame"](E, nu) for E, nu in zip(youngs, poisson)])
    return compare("lame (μ, λ)", got, want, mistakes=[
        (want[:, ::-1], "μ and λ come out swapped: return (mu, lam) in that order"),
        (np.stack([youngs / (1 + poisson), want[:, 1]], axis=1), "μ is twice too large: μ = E / (2 (1 + ν))")])


def check_deformation_gradient(sub):
    rng = np.random.default_rng(case_seed(5))
    n = 64
    X = rng.standard_normal((n, 3, 2))
    X[0] = [[0, 0], [1, 0], [0, 1]]
    X[1] = [[0, 0], [1, 0], [0.5, 1e-3]]                  # a sliver of a rest triangle
    Dm = np.stack([X[:, 1] - X[:, 0], X[:, 2] - X[:, 0]], axis=2)
    flip = np.linalg.det(Dm) < 0
    X[flip] = X[flip][:, [0, 2, 1]]                       # rest triangles counter-clockwise, as the lesson's
    Dm_inv = np.linalg.inv(np.stack([X[:, 1] - X[:, 0], X[:, 2] - X[:, 0]], axis=2))
    x = X @ _rotation(0.5).T + 0.3 * rng.standard_normal((n, 3, 2))
    x[2] = X[2]                                           # at rest: F = I
    x[3, 1] = x[3, 0]                                     # two coincident corners
    x[4, 2] = 2 * x[4, 1] - x[4, 0]                       # collinear corners
    x[5] = x[5, [0, 2, 1]]                                # mirrored
    x[6] = x[6, 0]                                        # all three at one point
    got, = map_function(sub.deformation_gradient, [x[:, 0], x[:, 1], x[:, 2], Dm_inv], [(2, 2)])
    want, = map_function(REFERENCE["deformation_gradient"], [x[:, 0], x[:, 1], x[:, 2], Dm_inv], [(2, 2)])
    Ds = np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]], axis=2)
    return compare("deformation_gradient F", got, want, mistakes=[
        (Ds.transpose(0, 2, 1) @ Dm_inv, "D_s holds the edges as rows: they are its columns, D_s = [x₁ − x₀, x₂ − x₀]"),
        (Dm_inv @ Ds, "the product is the wrong way round: F = D_s D_m⁻¹"),
        (-want, "F has the wrong sign: the edges are x₁ − x₀ and x₂ − x₀"),
        (Ds @ Dm_inv.transpose(0, 2, 1), "D_m⁻¹ is transposed: F = D_s D_m⁻¹")])


def _material(func, material):
    """``func`` with the material fixed: what map_function can evaluate."""
    @ti.func
    def stress(F, mu: float, lam: float):
        return func(F, material, mu, lam)
    return stress


def _check_stress(material, mistakes=lambda F, mu, lam: []):
    """The unit check of piola_stress for one material; ``mistakes`` gives (stress, meaning) pairs
    of typical wrong formulas."""
    def run(sub):
        F, mu, lam = _deformations()
        name = f"piola_stress ({materials.MATERIALS[material]})"
        got, = map_function(_material(sub.piola_stress, material), [F, mu, lam], [(2, 2)])
        want, = map_function(_material(REFERENCE["piola_stress"], material), [F, mu, lam], [(2, 2)])
        swapped, = map_function(_material(REFERENCE["piola_stress"], material), [F, lam, mu], [(2, 2)])
        score, text = compare(name, got, want, mistakes=[
            (-want, "P has the wrong sign: P = +∂Ψ/∂F, which pulls a stretched triangle back"),
            (swapped, "μ and λ are swapped in P")] + mistakes(F, mu, lam))
        above = np.linalg.det(F) >= materials.J_EXTEND
        if score == 0 and material == materials.NEO_HOOKEAN and compare("", got[above], want[above])[0] == 1:
            text += (f" — right for J >= J_EXTEND = {materials.J_EXTEND}, wrong below it (flat, near-singular "
                     "and inverted triangles): write P = μF + h'(J) C(F) with h' from neo_hookean_volume, which "
                     "continues ln J past J = 0")
        return score, text
    return run


def _stvk_mistakes(F, mu, lam):
    E = 0.5 * (F.transpose(0, 2, 1) @ F - np.eye(2))
    S = 2 * mu[:, None, None] * E + lam[:, None, None] * np.trace(E, axis1=1, axis2=2)[:, None, None] * np.eye(2)
    return [(S @ F, "the product is the wrong way round: P = F S with S = 2μE + λ tr(E) I"),
            (S, "that is the second Piola–Kirchhoff stress S: P = F S")]


def _corners(func):
    """The three corner forces of ``func`` at once: what map_function can evaluate."""
    @ti.func
    def forces(P, Dm_inv, W: float):
        return func(P, Dm_inv, W, 0), func(P, Dm_inv, W, 1), func(P, Dm_inv, W, 2)
    return forces


def check_corner_force(sub):
    rng = np.random.default_rng(case_seed(6))
    n = 64
    P, Dm_inv, W = rng.standard_normal((n, 2, 2)), rng.standard_normal((n, 2, 2)), rng.uniform(1e-3, 2.0, n)
    P[0] = 0.0                                           # no stress
    W[1] = 0.0                                           # no area
    Dm_inv[2] = [[1e3, 0.0], [0.0, 1e-3]]                # a sliver triangle
    Dm_inv[3] = np.eye(2)
    got = np.stack(map_function(_corners(sub.corner_force), [P, Dm_inv, W], [(2,)] * 3), axis=1)
    want = np.stack(map_function(_corners(REFERENCE["corner_force"]), [P, Dm_inv, W], [(2,)] * 3), axis=1)
    H = -W[:, None, None] * P @ Dm_inv                   # without the transpose
    untransposed = np.stack([-H[:, :, 0] - H[:, :, 1], H[:, :, 0], H[:, :, 1]], axis=1)
    return compare("corner_force f₀, f₁, f₂", got, want, mistakes=[
        (untransposed, "D_m⁻¹ is used where H = −W P D_m⁻ᵀ needs its transpose"),
        (-want, "the forces have the wrong sign: H = −W P D_m⁻ᵀ"),
        (np.stack([want[:, 1] + want[:, 2], want[:, 1], want[:, 2]], axis=1),
         "f₀ has the wrong sign: f₀ = −f₁ − f₂, so that the three forces sum to zero")])


# -- scene checks --------------------------------------------------------------------------------
def _elastic_energy(scene, x):
    scene.x.from_numpy(x)
    scene.state_changed(rebase_energy=False)
    return scene.metrics()["energy.elastic"]


def _energy_gradient(scene, x, eps=1e-7):
    """∂E/∂x by central differences of the lesson's own energy Ψ (not an exercise: the student's μ, λ)."""
    grad = np.zeros_like(x)
    for i in np.ndindex(*x.shape):
        up, down = x.copy(), x.copy()
        up[i] += eps
        down[i] -= eps
        grad[i] = (_elastic_energy(scene, up) - _elastic_energy(scene, down)) / (2 * eps)
    return grad


def check_forces(sub):
    """For every material, on a free blob: no force at rest; on a deformed and rotated blob and on
    a flattened one (triangles squashed below J_EXTEND, some inverted) the forces are −∂E/∂x of
    the lesson's energy and sum to zero."""
    rng = np.random.default_rng(case_seed(8))
    passed, notes = 0, []
    for name in materials.MATERIALS:
        scene = load_with("fem", sub, mesh="blob", cell=0.35, pin="none", material=name)
        X = scene.X
        scene.x.from_numpy(X)
        at_rest = np.abs(scene.elastic_forces()).max()
        problem = None
        for shape, x in (("deformed", (X + 0.08 * rng.standard_normal(X.shape)) @ _rotation(0.3).T),
                         ("flattened", X * [1.0, 0.1] + 0.02 * rng.standard_normal(X.shape))):
            scene.x.from_numpy(x)
            forces = scene.elastic_forces()
            scale = np.abs(forces).max()
            if not np.all(np.isfinite(forces)):
                problem = f"{shape}: forces NaN or infinite"
                break
            minus_grad = -_energy_gradient(scene, x)
            tol = 1e-5 * np.abs(minus_grad).max()
            if at_rest > 1e-9 * scale:
                problem = f"forces of {at_rest:.3g} at rest (P(I) must be 0)"
            elif np.allclose(forces, -minus_grad, atol=tol):
                problem = f"{shape}: f = +∂E/∂x, the forces push up the energy hill: a sign flipped in P or H"
            elif not np.allclose(forces, minus_grad, atol=tol):
                worst = np.abs(forces - minus_grad).max() / np.abs(minus_grad).max()
                problem = f"{shape}: the forces are not −∂E/∂x (off by {100 * worst:.3g} % of the largest)"
            elif np.abs(forces.sum(axis=0)).max() > 1e-9 * scale:
                problem = f"{shape}: the forces do not sum to zero"
            if problem:
                break
        if problem:
            notes.append(f"{name}: {problem}")
        else:
            passed += 1
            notes.append(f"{name}: ok")
    return passed / len(materials.MATERIALS), "; ".join(notes)


def check_cantilever(sub):
    """The quasi-static cantilever (the lesson's study) with 4 and 8 cells across its height lands
    within the lesson's own bounds of Euler–Bernoulli: linear triangles lock in bending, so too
    stiff, by less than 5 % at 8 cells and about 4× less than at 4."""
    exact = euler_bernoulli_deflection()
    sags = []
    for cells in (4, 8):
        # The lesson converges in < 400 CG iterations; a wrong stiffness must not take minutes.
        scene = load_with("fem", sub, "beam", **dict(cantilever(cells, "corotated"), iterations=2000))
        for _ in range(2):
            m = advance(scene)
        sags.append(m["tip.deflection"])
    errors = [abs(s - exact) / exact for s in sags]
    said = f"tip sags {sags[0]:.4g} m and {sags[1]:.4g} m with 4 and 8 cells across; Euler–Bernoulli {exact:.4g} m"
    if not np.all(np.isfinite(sags)):
        return 0.0, f"the cantilever's tip became NaN ({said})"
    if errors[1] < 0.05 and sags[1] <= exact * 1.001 and errors[1] < errors[0] / 2:
        return 1.0, f"{said}: {100 * errors[1]:.2g} % off, converging"
    ratio = sags[1] / exact
    hint = ""
    if ratio > 2:
        hint = (" — far too soft: with ν = 0 this beam has λ = 0 and μ = E/2; are μ and λ swapped?"
                if ratio > 20 else " — too soft: check μ = E/(2(1 + ν)) and the force's transpose")
    elif ratio < 0:
        hint = " — the tip rises: a force with the wrong sign"
    elif ratio < 0.5:
        hint = " — far too stiff: the corner forces need the transpose, H = −W P D_m⁻ᵀ"
    return 0.0, f"{said}, {ratio:.3g}× the theory{hint}"


def check_swinging_beam(sub):
    """The default cantilever released from rest (StVK, symplectic Euler below its limit): the
    total energy stays within 1 % of the energy that sloshes between its kinds."""
    scene = load_with("fem", sub, "beam", nx=8, ny=2, material="stvk")
    first = scene.metrics()
    totals, elastic = [first["energy.total"]], [first["energy.elastic"]]
    for _ in range(90):
        m = advance(scene)
        totals.append(m["energy.total"])
        elastic.append(m["energy.elastic"])
    totals = np.array(totals)
    swing = max(elastic)
    if not np.all(np.isfinite(totals)):
        return 0.0, ("the beam blew up (energy NaN): forces that are not −∂E/∂x (a missing transpose, a flipped "
                     "sign) do work of their own")
    drift = np.abs(totals - totals[0]).max() / swing
    if swing <= 0:
        return 0.0, "the beam stores no elastic energy as it swings"
    if drift < 0.01:
        return 1.0, f"90 frames, energy within {100 * drift:.2g} % of the elastic swing"
    return 0.0, (f"the total energy moved by {drift:.3g}× the elastic swing in 90 frames: the forces are not "
                 "−∂E/∂x (a missing transpose, a sign), so they do work of their own")


def check_crush(sub):
    """The crush preset (neo-Hookean): the plate inverts triangles, and once it lifts every one
    of them turns back, with the area within 10 % of its rest value."""
    scene = load_with("fem", sub, "crush")
    inverted, area = [], []
    for frame in range(60):
        m = advance(scene)
        if not all(np.isfinite(list(m.values()))):
            if area and min(area) < -0.5:  # it went through itself first: the stress pulls, not pushes
                return 0.0, (f"the block collapsed through itself (area {1 + min(area):.3g}× its rest value), then "
                             f"blew up (NaN at frame {frame + 1}): the stress pulls it together instead of pushing "
                             "back — is the sign of P flipped?")
            return 0.0, (f"NaN at frame {frame + 1} with {int(max(inverted, default=0))} triangles inverted: "
                         "ln J or F⁻ᵀ at J <= 0? Use the extension below J_EXTEND")
        inverted.append(m["elements.inverted"])
        area.append(m["area.rel_error"])
    if max(inverted) == 0:
        return 0.0, "the plate never inverted a triangle: the block is far too stiff"
    if m["area.rel_error"] > 1:
        return 0.0, (f"the block blew up (area {m['area.rel_error'] + 1:.3g}× its rest value): its forces are "
                     "not −∂E/∂x and do work of their own")
    if m["area.rel_error"] < -0.5:
        return 0.0, (f"the block collapsed to {100 * (1 + m['area.rel_error']):.0f} % of its area and stays so: "
                     "the stress pulls it together instead of pushing back — is the sign of P flipped?")
    if inverted[-1] > 0 or abs(m["area.rel_error"]) > 0.1:
        return 0.0, (f"after the plate lifted {int(inverted[-1])} triangles stay inverted and the area is "
                     f"{100 * m['area.rel_error']:+.0f} % off its rest value: the stress does not push inverted "
                     "triangles back (sign of P? the volume term below J_EXTEND?)")
    return 1.0, f"up to {int(max(inverted))} triangles inverted, all recovered, area {100 * m['area.rel_error']:+.1f} %"



def _omega_growth():
    return math.sqrt(preset_values("fem", "stiff").youngs / preset_values("fem").youngs)


#: The feedback in Swedish (sandbox grade --lang sv): each English phrase of the checks below with
#: its translation, placeholders as in sandbox/feedback.py.
SWEDISH = {
    "90 frames, energy within {err} % of the elastic swing":
        "90 bildrutor, energin inom {err} % av den elastiska svängningen",
    "NaN at frame {frame} with {n} triangles inverted: ln J or F⁻ᵀ at J <= 0? Use the extension below J_EXTEND":
        "NaN i bildruta {frame} med {n} trianglar inverterade: ln J eller F⁻ᵀ vid J <= 0? Använd förlängningen "
        "under J_EXTEND",
    "after the plate lifted {n} triangles stay inverted and the area is {err} % off its rest value: the stress does "
    "not push inverted triangles back (sign of P? the volume term below J_EXTEND?)":
        "efter att plattan lyfts förblir {n} trianglar inverterade och arean avviker {err} % från sitt vilovärde: "
        "spänningen trycker inte tillbaka inverterade trianglar (tecknet på P? volymtermen under J_EXTEND?)",
    "are μ and λ swapped?": "är μ och λ omkastade?",
    "far too soft: with ν = 0 this beam has λ = 0 and μ = E/2":
        "alldeles för mjuk: med ν = 0 har balken λ = 0 och μ = E/2",
    "far too stiff: the corner forces need the transpose, H = −W P D_m⁻ᵀ":
        "alldeles för styv: hörnkrafterna behöver transponatet, H = −W P D_m⁻ᵀ",
    "is the sign of P flipped?": "är tecknet på P omvänt?",
    "the block collapsed through itself (area {ratio}× its rest value), then blew up (NaN at frame {frame}): the "
    "stress pulls it together instead of pushing back":
        "blocket kollapsade genom sig självt (arean {ratio}× sitt vilovärde) och exploderade sedan (NaN i bildruta "
        "{frame}): spänningen drar ihop det i stället för att trycka tillbaka",
    "the beam blew up (energy NaN): forces that are not −∂E/∂x (a missing transpose, a flipped sign) do work of "
    "their own": "balken exploderade (energin NaN): krafter som inte är −∂E/∂x (ett saknat transponat, ett "
                 "omvänt tecken) uträttar eget arbete",
    "the beam stores no elastic energy as it swings": "balken lagrar ingen elastisk energi när den svänger",
    "the block blew up (area {ratio}× its rest value): its forces are not −∂E/∂x and do work of their own":
        "blocket exploderade (arean {ratio}× sitt vilovärde): dess krafter är inte −∂E/∂x och uträttar eget arbete",
    "the block collapsed to {share} % of its area and stays so: the stress pulls it together instead of pushing "
    "back": "blocket föll ihop till {share} % av sin area och förblir så: spänningen drar ihop det i stället för "
            "att trycka tillbaka",
    "the cantilever's tip became NaN ({what})": "konsolbalkens spets blev NaN ({what})",
    "the plate never inverted a triangle: the block is far too stiff":
        "plattan inverterade aldrig en triangel: blocket är alldeles för styvt",
    "the tip rises: a force with the wrong sign": "spetsen stiger: en kraft med fel tecken",
    "the total energy moved by {ratio}× the elastic swing in 90 frames: the forces are not −∂E/∂x (a missing "
    "transpose, a sign), so they do work of their own": "den totala energin ändrades med {ratio}× den elastiska "
                                                       "svängningen på 90 bildrutor: krafterna är inte −∂E/∂x (ett "
                                                       "saknat transponat, ett tecken), så de uträttar eget arbete",
    "too soft: check μ = E/(2(1 + ν)) and the force's transpose": "för mjuk: kontrollera μ = E/(2(1 + ν)) och "
                                                                  "kraftens transponat",
    "up to {n} triangles inverted, all recovered, area {err} %":
        "upp till {n} trianglar inverterade, alla återhämtade, area {err} %",
    "{what}, {ratio}× the theory": "{what}, {ratio}× teorin",
    "{what}: ok": "{what}: ok",
    "{what}: {why}": "{what}: {why}",
    "{what}: {err} % off, converging": "{what}: {err} % fel, konvergerar",
}


def _lambda_over_mu():
    nu = preset_values("fem", "incompressible").poisson
    youngs = 1.0  # λ/μ does not depend on E
    mu, lam = youngs / (2 * (1 + nu)), youngs * nu / ((1 + nu) * (1 - 2 * nu))
    return lam / mu


#: The lab's numeric questions (LAB.md), answered in the exercise file's ANSWERS.
QUESTIONS = [
    Question("lambda_over_mu", "λ/μ of the incompressible preset's material, task 1",
             "λ/μ för materialet i förinställningen incompressible, uppgift 1", _lambda_over_mu),
    Question("omega_growth", "the factor by which ω_max grew from the default beam to the stiff one, task 5",
             "faktorn som ω_max växte med från standardbalken till den styva, uppgift 5", _omega_growth,
             mistakes=((lambda: _omega_growth() ** 2, "that is E's factor: ω_max grows as √E",
                        "det är faktorn för E: ω_max växer som √E"),)),
]


def checks():
    return [
        Check("lame: μ = E/(2(1+ν)), λ = Eν/((1+ν)(1−2ν))", 1, check_lame, exercises=["lame"]),
        Check("deformation_gradient: F = D_s D_m⁻¹", 1, check_deformation_gradient,
              exercises=["deformation_gradient"]),
        Check("piola_stress, stvk: P = F(2μE + λ tr(E) I)", 1,
              _check_stress(materials.STVK, _stvk_mistakes), exercises=["piola_stress"]),
        Check("piola_stress, neo_hookean: P = μ(F − F⁻ᵀ) + λ ln(J) F⁻ᵀ, extended", 1,
              _check_stress(materials.NEO_HOOKEAN), exercises=["piola_stress"]),
        Check("corner_force: H = −W P D_m⁻ᵀ", 1, check_corner_force, exercises=["corner_force"]),
        Check("scene: forces are −∂E/∂x, zero at rest", 2, check_forces, "scene"),
        Check("scene: the cantilever sags as Euler–Bernoulli says", 2, check_cantilever, "scene"),
        Check("scene: the swinging beam keeps its energy", 1, check_swinging_beam, "scene"),
        Check("scene: crush: triangles invert and recover", 2, check_crush, "scene"),
    ] + answer_checks(QUESTIONS)
