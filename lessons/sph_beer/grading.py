"""The grader's checks for the sph_beer lab (see sandbox/grade.py and exercise.py).

Unit checks compare each function with the lesson's own on random inputs, degenerate ones included
(r = 0, r = h exactly, r beyond h, ρ = ρ0, a free surface's ρ < ρ0, p = 0 on both sides). Scene
checks run the lesson with the student's functions installed: a lattice at its rest spacing must
sum to ρ0, the still column must settle into hydrostatic pressure without clumping, the pressure
forces must conserve momentum, and the position-based solvers must hold the beer at its rest
density. Where the scene's own metrics would use the student's kernel, the density is recomputed
here with the 2D poly6 in NumPy, so a broken kernel cannot hide its own error.
"""
import math

import numpy as np

import sandbox
from sandbox.exercise import (Check, Exercise, Question, answer_checks, case_seed, compare_function,
                              map_function, preset_values)
from sandbox.submission import load_with

from . import formulas
from .smoothing import TINY

NAMES = ("poly6", "poly6_gradient", "spiky_gradient", "tait_pressure", "pressure_acceleration")
# The lesson's own functions, kept before any submission is installed in their place.
REFERENCE = {name: getattr(formulas, name) for name in NAMES}

# Every kernel of the lesson calls these through formulas.py, as its module globals.
EXERCISES = [Exercise(name, "lessons.sph_beer.formulas") for name in NAMES]

GAMMA = 7.0  # Tait's exponent


def _cases(n=64, seed=11):
    """Random arguments; the first rows are the degenerate ones."""
    rng = np.random.default_rng(case_seed(seed))
    h = rng.uniform(0.01, 2.0, n)
    length = h * rng.uniform(0.0, 1.3, n)
    length[0], length[1], length[2], length[3] = 0.0, h[1], 1.5 * h[2], 1e-14 * h[3]  # r = 0, h, > h, ~0
    angle = rng.uniform(0, 2 * math.pi, n)
    r = length[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    rho0 = rng.uniform(500.0, 2000.0, n)
    rho = rho0 * rng.uniform(0.5, 1.5, n)
    rho[0], rho[1] = rho0[0], 0.8 * rho0[1]  # at rest, a free surface's deficit
    sound_speed = rng.uniform(5.0, 100.0, n)
    m = rng.uniform(0.01, 10.0, n)
    q_i, q_j = rng.uniform(0.0, 50.0, n), rng.uniform(0.0, 50.0, n)
    q_i[4], q_j[4] = 0.0, 0.0  # no pressure on either side
    q_j[5] = 0.0
    return dict(r=r, r2=length ** 2, h=h, rho=rho, rho0=rho0, sound_speed=sound_speed, m=m, q_i=q_i,
                q_j=q_j, length=length)


def _ratio_hint(got, want, h, inside):
    """A hint where got/want is a power law C h^k in h: k = 0 a wrong constant, k = 8 the
    normalisation 1/h⁸ left out, k = -1 a 3D kernel's h⁹."""
    got, want = got.reshape(len(got), -1)[:, 0], want.reshape(len(want), -1)[:, 0]
    ok = inside & (np.abs(want) > 1e-300) & (got * want > 0)
    if ok.sum() < 3:
        return ""
    log_ratio, log_h = np.log(got[ok] / want[ok]), np.log(h[ok])
    k, log_c = np.polyfit(log_h, log_ratio, 1)
    if np.abs(log_c + k * log_h - log_ratio).max() > 1e-6 or abs(k - round(k)) > 1e-6:
        return ""
    k, c = int(round(k)), math.exp(log_c)
    if k == 0:
        return f" — it is {c:.4g}× the 2D kernel everywhere: is the normalisation constant wrong?"
    if k > 0:
        return (f" — it is ({c:.4g} h^{k})× the 2D kernel: is the normalisation missing? In 2D, ∫W dA = 1 "
                "over the disc needs 4/(π h⁸) for poly6")
    return (f" — it is ({c:.4g}/h)× the 2D kernel: a 3D constant (h⁹ in its denominator) in a 2D kernel? "
            "In 2D the disc's area makes it h⁸ (poly6) or h⁵ (spiky)") if k == -1 else ""


def _unit(name, arg_names, out_shape, hint):
    """The unit check of exercise ``name`` on the arguments ``arg_names`` of _cases(); where it
    fails, ``hint(got, want, cases)`` adds what the results say about the mistake (it needs the
    results, which compare_function does not return, so a failing check evaluates both again)."""
    def run(sub):
        c = _cases()
        args = [c[a] for a in arg_names]
        score, text = compare_function(name, getattr(sub, name), REFERENCE[name], args, [out_shape])
        if score < 1:
            got, want = (map_function(f, args, [out_shape])[0] for f in (getattr(sub, name), REFERENCE[name]))
            text += hint(got, want, c)
        return score, text
    return run


def _kernel_hint(got, want, c):
    if not np.all(np.isfinite(got)):
        bad = np.flatnonzero(~np.isfinite(got.reshape(len(got), -1)).all(axis=1))
        if c["length"][bad].min() < 1e-12 * c["h"][bad].max():
            return " — at r = 0 it is NaN: r̂ = r/|r| has no direction there, return 0"
        return ""
    wrong = np.abs(got - want).reshape(len(got), -1).max(axis=1) > 1e-9 * np.abs(want).max()
    if wrong.any() and c["length"][wrong].max() < TINY:
        return " — only where |r| < TINY = 1e-12 m, whose direction is round-off: return 0 there (test r² > TINY²)"
    outside = c["length"] >= c["h"]
    if np.any(got.reshape(len(got), -1)[outside] != 0):
        return " — it is not 0 for r >= h: the kernel's support ends at h"
    return _ratio_hint(got, want, c["h"], ~outside & (c["length"] > 0))


def _tait_hint(got, want, c):
    if (got < 0).any():
        return " — it is negative where ρ < ρ0: clamp p at 0 (a negative pressure clumps the free surface)"
    ok = want > 0
    if ok.any() and np.allclose(got[ok] / want[ok], GAMMA, rtol=1e-6):
        return " — it is 7× too stiff: B = ρ0 c_s²/γ, divide by γ = 7"
    return ""


def _pressure_hint(got, want, c):
    ok = np.abs(want).max(axis=1) > 0
    if ok.any() and np.allclose(got[ok], -want[ok], rtol=1e-9):
        return " — every result has the wrong sign: pressure would pull the particles together, not push them apart"
    return " (it is -m (q_i + q_j) times the lesson's wendland_c2_gradient, WCSPH's kernel)"


# -- scene checks ----------------------------------------------------------------------------------
def _pairs_within(x, h):
    """Every pair (i < j) closer than h, in plain NumPy (the grader imports nothing outside the
    project's dependencies): particles sorted into cells of side h, each particle's candidates the
    particles of the 3 × 3 cells around its own, found by binary search in the sorted cell keys."""
    cell = np.floor(x / h).astype(np.int64)
    cell -= cell.min(axis=0) - 1  # a ring of empty cells around the particles
    width = int(cell[:, 0].max()) + 2
    key = cell[:, 0] + width * cell[:, 1]
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    found = []
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            lo = np.searchsorted(sorted_key, key + dx + width * dy, "left")
            counts = np.searchsorted(sorted_key, key + dx + width * dy, "right") - lo
            i = np.repeat(np.arange(len(x)), counts)
            j = order[np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts - lo, counts)]
            near = (i < j) & (((x[i] - x[j]) ** 2).sum(axis=1) < h * h)
            found.append(np.stack([i[near], j[near]], axis=1))
    return np.concatenate(found)


def _reference_density(scene):
    """ρ_i = Σ_j m W_poly6 over the fluid alone (no glass's share), in NumPy with the 2D kernel."""
    x, h, m = scene.state()["x"].astype(np.float64), scene.support, scene.mass
    rho = np.full(len(x), m * 4.0 / (math.pi * h ** 2))  # each particle's own share, W(0) = 4/(π h²)
    pairs = _pairs_within(x, h)
    w = m * 4.0 / (math.pi * h ** 8) * (h * h - ((x[pairs[:, 0]] - x[pairs[:, 1]]) ** 2).sum(axis=1)) ** 3
    rho += np.bincount(pairs[:, 0], w, len(x)) + np.bincount(pairs[:, 1], w, len(x))
    return rho


def _rest_lattice_density(sub, spacing_scale):
    """ρ/ρ0 in the interior of a 24 × 24 lattice at the rest spacing Δx, with the student's poly6
    (pbf_gs's density: WCSPH sums it with Wendland C2)."""
    scene = load_with("sph_beer", sub, "still", solver="pbf_gs", walls=False, gravity=0.0, n_particles=24 * 24,
                      glass_bottom=0.3 * spacing_scale, glass_top=0.3 * spacing_scale,
                      glass_height=0.4 * spacing_scale)
    dx = scene.spacing
    k = (np.arange(24) - 11.5) * dx
    x = np.stack(np.meshgrid(k, k), -1).reshape(-1, 2)
    scene.x.from_numpy(x.astype(sandbox.runtime.np_float()))
    scene.state_changed(rebase_energy=False)
    scene.metrics()
    interior = np.abs(x).max(axis=1) < 12 * dx - scene.support
    return float(np.median(scene.rho.to_numpy()[interior] / scene.p.rest_density)), scene.support


def check_rest_density(sub):
    """Particles on a square lattice at the rest spacing Δx (mass m = ρ0 Δx²) sum to ρ = ρ0."""
    ratio, h = _rest_lattice_density(sub, 1.0)
    if not math.isfinite(ratio):
        return 0.0, "the density of a lattice at rest is NaN or infinite"
    if abs(ratio - 1.0) <= 0.01:
        return 1.0, f"a lattice at rest spacing sums to {ratio:.4f} ρ0"
    text = f"density is {ratio:.3g}× ρ0 at rest: is the kernel's normalisation missing?"
    ratio2, h2 = _rest_lattice_density(sub, 2.0)
    if abs(ratio2 / ratio - h / h2) < 0.02 * h / h2:
        text += (f" It goes as 1/h ({ratio2:.3g}× ρ0 at twice the h): a 3D constant 315/(64π h⁹) in a 2D "
                 "kernel? In 2D, ∫W dA = 1 over a disc needs 4/(π h⁸)")
    return 0.0, text


def _density_at_rest(scene):
    """None if the scene's initial density (by the student's kernel) is near ρ0, else feedback."""
    ratio = float(np.median(scene.rho.to_numpy())) / scene.p.rest_density
    if 0.8 < ratio < 1.2:
        return None
    return f"density is {ratio:.3g}× ρ0 at rest: is the kernel's normalisation missing?"


def check_hydrostatic(sub):
    """The still column (WCSPH, fixed dt = 0.3 h/c_s) settles: ∫ p dA is ρ0 g W D²/2 within 5%,
    averaged over frames 12-24 sampled five times a frame (its acoustic period 4 D/c_s is about a
    frame: once a frame would alias the ringing), and nothing clumps (the reference density of 95%
    of the particles stays below 1.05 ρ0)."""
    probe = load_with("sph_beer", sub, "still", shepard=False)  # the plain scheme the lab builds
    dt = 0.3 * probe.support / probe.p.sound_speed
    wrong = _density_at_rest(probe)
    if wrong:
        return 0.0, wrong
    samples = 5
    scene = load_with("sph_beer", sub, "still", shepard=False, adaptive=False, dt=dt,
                      frame_time=probe.p.frame_time / samples)
    ratios = []
    for step in range(24 * samples):
        # Unguarded (a wrong formula is diagnosed, not just stopped), and not sandbox's advance():
        # its metrics() would overwrite scene.rho, the solver's densities that the ratio uses.
        scene.step(checked=False)
        st = scene.state()
        frame = step // samples
        if not np.isfinite(st["x"]).all():
            return 0.0, f"the column's positions became NaN or infinite after {frame + 1} frames"
        if step % samples == samples - 1:
            rho = _reference_density(scene) / scene.p.rest_density
            clumped = float(np.mean(rho > 1.05))
            if clumped > 0.05:  # decided: a clumping column costs ever more neighbours a step
                return 0.0, (f"the fluid clumps: {100 * clumped:.0f}% of the column is packed above 1.05 ρ0 — "
                             "does the pressure force pull the particles together (its sign)?")
        if frame >= 12:  # past the first sloshes of the start
            ratios.append(_hydrostatic_ratio(scene, st["rho"]))
    ratio = float(np.mean(ratios))
    if abs(ratio - 1.0) > 0.05:
        return 0.0, (f"the column's pressure is {ratio:.3g}× the hydrostatic ρ0 g d: check the equation of state "
                     "and the pressure force")
    return 1.0, f"the column is hydrostatic: ∫p dA = {ratio:.3f}× ρ0 g W D²/2, nothing clumps"


def _hydrostatic_ratio(scene, rho):
    """∫ p dA / (ρ0 g W D²/2), p by the lesson's Tait formula from the scene's densities, D the
    column's depth by its mass."""
    p = scene.p
    b = p.rest_density * p.sound_speed ** 2 / GAMMA
    pressure = np.maximum(b * ((rho / p.rest_density) ** GAMMA - 1), 0.0)
    depth = len(rho) * scene.mass / (p.rest_density * p.glass_bottom)
    return float(np.sum(scene.mass / rho * pressure)
                 / (p.rest_density * p.gravity * p.glass_bottom * depth ** 2 / 2))


def check_momentum(sub):
    """In free space without gravity, a compressed block pushed apart by its pressure keeps
    Σ m v = 0 to round-off: a_ij = -a_ji."""
    scene = load_with("sph_beer", sub, "still", shepard=False, walls=False, gravity=0.0, compression=2.0,
                      n_particles=400)
    rng = np.random.default_rng(case_seed(3))
    v = rng.normal(0.0, 0.1, (scene.p.n_particles, 2))
    scene.v.from_numpy((v - v.mean(axis=0)).astype(sandbox.runtime.np_float()))
    for _ in range(40):  # substeps at the CFL step, which follows the densest particle
        scene.wcsph_substep(scene.wcsph_limit())
    v = scene.state()["v"].astype(np.float64)
    if not np.isfinite(v).all():
        return 0.0, "the velocities became NaN or infinite"
    kinetic, start = 0.5 * scene.mass * (v ** 2).sum(), 0.5 * scene.mass * 0.01 * len(v)
    if kinetic < 10 * start:
        return 0.0, f"the compressed block barely moved (kinetic energy {kinetic / start:.2g}× its start): the pressure does not push"
    momentum = scene.mass * np.abs(v.sum(axis=0)).max()
    scale = scene.mass * np.linalg.norm(v, axis=1).sum()
    if momentum > 1e-12 * scale:
        return 0.0, (f"Σ m v drifted to {momentum / scale:.2g} of Σ m |v|: the pressure forces are not "
                     "equal and opposite — use q_i + q_j, symmetric in i and j")
    return 1.0, f"Σ m v stays 0 to {momentum / scale:.1e} of Σ m |v| while the pressure pushes the block apart"


def check_position_based(sub):
    """Both position-based solvers (pbf: your poly6 and spiky gradient; pbf_gs: poly6 and its
    gradient) hold the still column near ρ0 (at 16 and 8 substeps of 4 iterations: the study's
    errors of about 2%): the reference density of 95% of the particles stays below 1.06 ρ0 after
    20 frames, nothing escapes, the guard stays silent."""
    notes = []
    score = 0.0
    for solver, substeps in (("pbf", 16), ("pbf_gs", 8)):
        scene = load_with("sph_beer", sub, "still", solver=solver, iterations=4, substeps=substeps,
                          n_particles=1200, h=2.5)  # their resolution, not the WCSPH preset's
        wrong = _density_at_rest(scene)
        if wrong:
            return 0.0, wrong
        try:
            rec = scene.run(20)
        except sandbox.InstabilityError as e:
            if "nan" not in str(e):
                raise
            return 0.0, (f"{solver}: the column became NaN at frame {e.frame} — one NaN spreads to every "
                         "neighbour: does a kernel gradient divide by |r| = 0?")
        rho = _reference_density(scene) / scene.p.rest_density
        dense = float(np.quantile(rho, 0.95))
        if rec["particles.escaped"].max() > 0:
            notes.append(f"{solver}: particles escaped the glass")
        elif dense > 1.06:
            notes.append(f"{solver}: the column is crushed, 5% of it above {dense:.2f} ρ0 — the constraint "
                         "ρ/ρ0 - 1 does not see the compression: check the kernel (and its gradient)")
        else:
            score += 0.5
            notes.append(f"{solver}: 95% of the column below {dense:.3f} ρ0, nothing escaped")
    return score, "; ".join(notes)



def _still_density_error():
    p = preset_values("sph_beer", "still")
    return p.gravity * 0.2 / p.sound_speed ** 2


#: The feedback in Swedish (sandbox grade --lang sv): each English phrase of the checks below with
#: its translation, placeholders as in sandbox/feedback.py.
SWEDISH = {
    "a lattice at rest spacing sums to {ratio} ρ0": "ett gitter med vileavstånd summerar till {ratio} ρ0",
    "does the pressure force pull the particles together (its sign)?":
        "drar tryckkraften ihop partiklarna (dess tecken)?",
    "one NaN spreads to every neighbour: does a kernel gradient divide by |r| = 0?":
        "ett NaN sprider sig till varje granne: delar en kärngradient med |r| = 0?",
    "the column is hydrostatic: ∫p dA = {ratio}× ρ0 g W D²/2, nothing clumps":
        "pelaren är hydrostatisk: ∫p dA = {ratio}× ρ0 g W D²/2, inget klumpar ihop sig",
    "the column's positions became NaN or infinite after {n} frames":
        "pelarens positioner blev NaN eller oändliga efter {n} bildrutor",
    "the column's pressure is {ratio}× the hydrostatic ρ0 g d: check the equation of state and the pressure force":
        "pelarens tryck är {ratio}× det hydrostatiska ρ0 g d: kontrollera tillståndsekvationen och tryckkraften",
    "the compressed block barely moved (kinetic energy {ratio}× its start): the pressure does not push":
        "det hoptryckta blocket rörde sig knappt (kinetisk energi {ratio}× den vid start): trycket trycker inte",
    "the constraint ρ/ρ0 - 1 does not see the compression: check the kernel (and its gradient)":
        "villkoret ρ/ρ0 - 1 ser inte hoptryckningen: kontrollera kärnan (och dess gradient)",
    "the density of a lattice at rest is NaN or infinite": "densiteten för ett gitter i vila är NaN eller oändlig",
    "the fluid clumps: {share}% of the column is packed above 1.05 ρ0":
        "vätskan klumpar ihop sig: {share} % av pelaren är packad över 1,05 ρ0",
    "the velocities became NaN or infinite": "hastigheterna blev NaN eller oändliga",
    "use q_i + q_j, symmetric in i and j": "använd q_i + q_j, symmetriskt i i och j",
    "{solver}: 95% of the column below {dense} ρ0, nothing escaped":
        "{solver}: 95 % av pelaren under {dense} ρ0, inget rymde",
    "{solver}: particles escaped the glass": "{solver}: partiklar lämnade glaset",
    "{solver}: the column became NaN at frame {frame}": "{solver}: pelaren blev NaN i bildruta {frame}",
    "{solver}: the column is crushed, 5% of it above {dense} ρ0":
        "{solver}: pelaren är hoptryckt, 5 % av den över {dense} ρ0",
    "Σ m v drifted to {drift} of Σ m |v|: the pressure forces are not equal and opposite":
        "Σ m v drev till {drift} av Σ m |v|: tryckkrafterna är inte lika stora och motsatta",
    "Σ m v stays 0 to {drift} of Σ m |v| while the pressure pushes the block apart":
        "Σ m v förblir 0 inom {drift} av Σ m |v| medan trycket trycker isär blocket",
}


def _cfl_dt_limit():
    from sandbox.registry import scene_class
    p = preset_values("sph_beer", "dam_break", n_particles=400, adaptive=False)
    return p.cfl * p.h * scene_class("sph_beer").spacing_for(p) / p.sound_speed


#: The lab's numeric questions (LAB.md), answered in the exercise file's ANSWERS.
QUESTIONS = [
    Question("still_density_error", "the density error δ at the bottom of the still column, task 3",
             "densitetsfelet δ vid botten av den stilla pelaren, uppgift 3", _still_density_error),
    Question("cfl_dt_limit", "the CFL limit 0.4 h/c_s of the 400-particle dam break, task 5 (s)",
             "CFL-gränsen 0,4 h/c_s för dammbrottet med 400 partiklar, uppgift 5 (s)", _cfl_dt_limit, unit="s",
             mistakes=((lambda: _cfl_dt_limit() / 0.4, "that is h/c_s: the CFL number 0.4 is missing",
                        "det är h/c_s: CFL-talet 0,4 saknas"),)),
]


def checks():
    return [
        Check("poly6: W = 4/(π h⁸) (h² - r²)³", 1, _unit("poly6", ["r2", "h"], (), _kernel_hint),
              exercises=["poly6"]),
        Check("poly6_gradient: ∇W = -24/(π h⁸) (h² - r²)² r", 1,
              _unit("poly6_gradient", ["r", "h"], (2,), _kernel_hint), exercises=["poly6_gradient"]),
        Check("spiky_gradient: ∇W = -30/(π h⁵) (h - r)² r̂", 1,
              _unit("spiky_gradient", ["r", "h"], (2,), _kernel_hint), exercises=["spiky_gradient"]),
        Check("tait_pressure: p = B ((ρ/ρ0)^7 - 1)", 1,
              _unit("tait_pressure", ["rho", "rho0", "sound_speed"], (), _tait_hint),
              exercises=["tait_pressure"]),
        Check("pressure_acceleration: a = -m (q_i + q_j) ∇W", 1,
              _unit("pressure_acceleration", ["m", "q_i", "q_j", "r", "h"], (2,), _pressure_hint),
              exercises=["pressure_acceleration"]),
        Check("scene: a lattice at rest sums to ρ0", 1, check_rest_density, "scene"),
        # (WCSPH's density kernel, Wendland C2, is given: the column needs only these two)
        Check("scene: the still column is hydrostatic (WCSPH)", 2, check_hydrostatic, "scene",
              exercises=["tait_pressure", "pressure_acceleration"]),
        Check("scene: the pressure forces conserve momentum", 1, check_momentum, "scene"),
        Check("scene: pbf and pbf_gs hold the column at ρ0", 2, check_position_based, "scene"),
    ] + answer_checks(QUESTIONS)
