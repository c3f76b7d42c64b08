"""The grader's checks for the springs lab (see sandbox/grade.py and exercise.py).

Unit checks compare each function with the lesson's own on random inputs, degenerate ones
included (coincident points, a zero rest length, a spring at rest, crushed to 1% or compressed,
sliding sideways), and name the degenerate case or the pattern (the opposite sign, the damping
missing or reversed, twice too large, explicit instead of symplectic Euler, a missing dt) of a
wrong answer. Scene checks run the lesson with the student's functions in place, stepped without
the guard so that a wrong formula is diagnosed rather than just stopped: one spring must ring at
ω = √(2 k_s/m) and decay as exp(-k_d t/m); the chain must keep its energy; a free fall must follow
symplectic Euler's recurrence exactly; the default cloth must hang; implicit Euler must carry
the stiff cloth, and crush the jelly with its springs compressed (CG needs the clamped stiffness).
Energies and strains are measured in NumPy from the positions, never with the student's functions.
"""
import math
import weakref

import numpy as np

from sandbox.exercise import (Check, Exercise, Question, answer_checks, case_seed, compare_rows, map_function,
                              preset_values, rows)
from sandbox.submission import load_with

from . import formulas as lesson

# The lesson's own functions, kept before any submission is installed in their place.
REFERENCE = {name: getattr(lesson, name) for name in
             ("spring_force", "spring_energy", "symplectic_euler_step", "spring_stiffness")}

EXERCISES = [Exercise(name, "lessons.springs.integrators") for name in REFERENCE]


# -- unit checks --------------------------------------------------------------------------------
def _cases(n=64, seed=5):
    """Random arguments, and {row: what is degenerate about it} for the first rows."""
    rng = np.random.default_rng(case_seed(seed))
    d, dv = rng.normal(0, 0.5, (n, 2)), rng.normal(0, 2, (n, 2))
    rest = rng.uniform(0.01, 1.0, n)
    k_s, k_d = rng.uniform(10, 5000, n), rng.uniform(0.1, 10, n)
    d[0] = 0.0                                           # coincident points (a zero-length spring)
    d[1], rest[1] = 0.0, 0.0                             # ... and a zero rest length
    d[2], dv[2] = rest[2] * np.array([0.6, 0.8]), 0.0    # at its rest length, at rest
    k_d[3] = 0.0                                         # no damping
    dv[4] = 0.0                                          # both ends moving together
    rest[5] = 0.0                                        # a zero-rest-length spring
    d[6] = 0.01 * rest[6] * np.array([1.0, 0.0])         # crushed to 1% of its rest length
    d[7] = 0.5 * rest[7] * np.array([0.0, -1.0])         # compressed to half
    dv[8] = np.array([-d[8, 1], d[8, 0]])                # sliding sideways: (v_p - v_q)·d̂ = 0
    spring = {0: "coincident points, d = 0", 1: "coincident points, rest length 0",
              2: "at its rest length and at rest", 3: "k_d = 0", 4: "both ends moving together",
              5: "rest length 0", 6: "crushed to 1% of its rest length", 7: "compressed to half its rest length",
              8: "ends sliding sideways, (v_p - v_q)·d̂ = 0"}

    x, v, a = rng.normal(0, 1, (n, 2)), rng.normal(0, 3, (n, 2)), rng.normal(0, 20, (n, 2))
    dt = rng.uniform(1e-4, 0.05, n)
    a[0] = 0.0                                           # no force
    v[1] = 0.0                                           # at rest
    dt[2] = 0.0                                          # no time passes
    dt[3] = 1e-9                                         # a tiny step
    step = {0: "a = 0", 1: "v = 0: only the new velocity moves the point", 2: "dt = 0: nothing moves",
            3: "dt = 1e-9"}
    return dict(d=d, dv=dv, rest=rest, k_s=k_s, k_d=k_d, x=x, v=v, a=a, dt=dt), dict(
        spring_force=spring, spring_energy=spring, spring_stiffness=spring, symplectic_euler_step=step)


#: Where a spring function gives NaN on coincident points and no pattern names the mistake.
COINCIDENT = "d = 0 has no direction d̂ = d/|d|: give a zero there instead of dividing by 0"


def _unit(name, arg_names, shapes, patterns):
    """A unit check of ``name`` against the lesson's function (see compare_rows), its return values
    side by side in one row per case. patterns: (what the mistake is, (args, want) → the result it
    would give) — the first that matches every row names it."""
    def run(sub):
        cases, labels = _cases()
        args = [cases[a] for a in arg_names]
        got = rows(map_function(getattr(sub, name), args, shapes))
        want = rows(map_function(REFERENCE[name], args, shapes))
        coincident = {k: COINCIDENT for k, label in labels[name].items() if label.startswith("coincident")}
        return compare_rows(name, got, want, labels[name], patterns, args, nan_hints=coincident)
    return run


def _direction(d):
    length = np.linalg.norm(d, axis=1, keepdims=True)
    return np.divide(d, length, out=np.zeros_like(d), where=length > 0), length[:, 0]


def _force(args, elastic=1.0, damping=1.0, along=True):
    """The grader's spring force in NumPy, its elastic and damping parts scaled (a pattern)."""
    d, dv, rest, k_s, k_d = args
    n, length = _direction(d)
    damp = k_d * (dv * n).sum(axis=1)
    f = -(elastic * k_s * (length - rest))[:, None] * n
    return f - damping * (damp[:, None] * n if along else k_d[:, None] * dv)


def _stiffness(args, clamp=True, transverse=True):
    """The grader's S = k_s [d̂d̂ᵀ + max(0, 1 - r/|d|) (I - d̂d̂ᵀ)] in NumPy, flattened (a pattern)."""
    d, rest, k_s = args
    n, length = _direction(d)
    nn = n[:, :, None] * n[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = 1.0 - rest / length
    ratio = np.where(length > 0, np.maximum(ratio, 0.0) if clamp else ratio, 0.0) * transverse
    s = k_s[:, None, None] * (nn + ratio[:, None, None] * (np.eye(2) - nn))
    return np.where((length > 0)[:, None, None], s, 0.0).reshape(len(d), 4)


FORCE_PATTERNS = [
    ("every result has the opposite sign: a stretched spring must pull p towards q, f = -(...) d̂ with d = p - q",
     lambda args, want: -want),
    ("it matches the spring without damping: the term k_d (v_p - v_q)·d̂ is missing",
     lambda args, want: _force(args, damping=0.0)),
    ("it matches the spring whose damping has the opposite sign: damping must oppose (v_p - v_q)·d̂",
     lambda args, want: _force(args, damping=-1.0)),
    ("it damps the whole relative velocity, k_d (v_p - v_q): damp only its part along the spring, "
     "k_d ((v_p - v_q)·d̂) d̂", lambda args, want: _force(args, along=False)),
]
ENERGY_PATTERNS = [
    ("every result is twice too large: the ½ of E = k_s (|d| - r)²/2 is missing", lambda args, want: 2 * want),
    ("every result has the opposite sign: a spring's energy is never negative", lambda args, want: -want),
]
STEP_PATTERNS = [
    ("it matches explicit Euler, x' = x + dt v: the position must move with the NEW velocity v' = v + dt a",
     lambda args, want: np.concatenate([args[0] + args[3][:, None] * args[1],
                                        args[1] + args[3][:, None] * args[2]], axis=1)),
    ("x' = x + v' is missing its dt: the point moves 1/dt times too far",
     lambda args, want: np.concatenate([args[0] + want[:, 2:], want[:, 2:]], axis=1)),
    ("v' = v + a is missing its dt (and so x' its dt²)",
     lambda args, want: np.concatenate([args[0] + args[3][:, None] * (args[1] + args[2]), args[1] + args[2]], axis=1)),
]
STIFFNESS_PATTERNS = [
    ("it matches the Jacobian without the clamp: under compression 1 - r/|d| < 0 makes S indefinite and the "
     "implicit system no longer positive definite — use max(0, 1 - r/|d|)",
     lambda args, want: _stiffness(args, clamp=False)),
    ("every result has the opposite sign: S = -∂f/∂p is positive semi-definite (a stretched spring pulls back)",
     lambda args, want: -want),
    ("it matches k_s d̂d̂ᵀ alone: the transverse term max(0, 1 - r/|d|) (I - d̂d̂ᵀ) is missing (a stretched "
     "spring also resists turning)", lambda args, want: _stiffness(args, transverse=False)),
]


# -- scene checks -------------------------------------------------------------------------------
def _energy(scene):
    """Kinetic + gravitational + elastic energy from the state, in NumPy (J)."""
    s, p, net = scene.state(), scene.p, scene.network
    x, v = s["x"].astype(np.float64), s["v"].astype(np.float64)
    a, b = net.springs.T
    stretch = np.linalg.norm(x[a] - x[b], axis=1) - net.rest
    return 0.5 * p.mass * (v * v).sum() + p.mass * p.gravity * x[:, 1].sum() + 0.5 * p.k_s * (stretch ** 2).sum()


def _max_strain(scene):
    x, net = scene.state()["x"].astype(np.float64), scene.network
    a, b = net.springs.T
    with np.errstate(all="ignore"):
        return float(np.nan_to_num(np.abs(np.linalg.norm(x[a] - x[b], axis=1) / net.rest - 1), nan=np.inf).max())


def _spring_direction(sub):
    """What the student's spring does on two probes: a stretched spring at rest, and one at its rest
    length whose ends separate. Returns feedback on what is wrong, or ""."""
    d, dv = np.array([[1.0, 0.0], [1.0, 0.0]]), np.array([[0.0, 0.0], [1.0, 0.0]])
    f, = map_function(sub.spring_force, [d, dv, np.array([0.5, 1.0]), np.array([1.0, 1.0]),
                                         np.array([0.0, 1.0])], [(2,)])
    if not np.isfinite(f).all():
        return " — its spring force gives NaN on a plain stretched spring"
    if f[0, 0] > 0:
        return (" — the springs push instead of pull: a stretched spring's force on p points away from q "
                "(f = -(...) d̂ with d = p - q)")
    if f[1, 0] > 0:
        return " — the damping feeds energy in: ends that separate are pushed further apart (check its sign)"
    return ""


_one_spring_runs = weakref.WeakKeyDictionary()  # per submission object: while grading, one per check


def _one_spring(sub, seconds=1.0):
    """Two free points joined by one damped spring (the chain preset with nx = 2), stretched in its
    normal mode and stepped by velocity Verlet — the lesson's, so only the force is the student's —
    without the guard; one sample of the extension |d| - r per substep. Cached per submission: two
    checks read it."""
    if sub in _one_spring_runs:
        return _one_spring_runs[sub]
    # a 3.5% stretch: even reversed damping (× e² in 1 s) keeps it small and the spring linear
    scene = load_with("springs", sub, "chain", nx=2, pin="none", k_d=0.02, amplitude=0.0025, substeps=1)
    p = scene.p
    t, s = [0.0], [float(np.linalg.norm(np.subtract(*scene.state()["x"]))) - p.spacing]
    for _ in range(round(seconds / p.dt)):
        scene.step(checked=False)
        x = scene.state()["x"].astype(np.float64)
        if not np.all(np.isfinite(x)) or abs(s[-1]) > 1e3 * p.spacing:
            break
        t.append(scene.time)
        s.append(float(np.linalg.norm(x[0] - x[1])) - p.spacing)
    run = dict(scene=scene, t=np.array(t), s=np.array(s), finite=len(t) > round(seconds / p.dt),
               omega=math.sqrt(2 * p.k_s / p.mass), gamma=p.k_d / p.mass)
    _one_spring_runs[sub] = run
    return run


def _flew_apart(run, sub):
    s, rest = run["s"], run["scene"].p.spacing
    if run["finite"] and np.abs(s).max() < 10 * rest:  # (reversed damping grows it, but slowly)
        return None
    k = int(np.argmax(np.abs(s) >= 10 * rest)) if np.abs(s).max() >= 10 * rest else len(s) - 1
    return (f"the spring flies apart: it stretched to {abs(s[k]) / rest + 1:.3g}× its rest length after "
            f"{run['t'][k]:.3f} s" + _spring_direction(sub))


def check_frequency(sub):
    """The spring rings at ω = √(2 k_s/m) (two equal masses; with the damping, √(ω² - γ²))."""
    run = _one_spring(sub)
    broken = _flew_apart(run, sub)
    if broken:
        return 0.0, broken
    s, t = run["s"], run["t"]
    k = np.flatnonzero(np.sign(s[:-1]) * np.sign(s[1:]) < 0)
    if len(k) < 3:
        return 0.0, f"the spring does not oscillate: its extension changes sign {len(k)} times in {t[-1]:.1f} s"
    crossings = t[k] - s[k] * (t[k + 1] - t[k]) / (s[k + 1] - s[k])
    measured = math.pi * (len(crossings) - 1) / (crossings[-1] - crossings[0])
    omega = math.sqrt(run["omega"] ** 2 - run["gamma"] ** 2)
    text = f"one spring rings at ω = {measured:.2f} rad/s, theory √(2 k_s/m - γ²) = {omega:.2f} rad/s"
    ratio = measured / omega
    if abs(ratio - 1) < 0.01:
        return 1.0, text
    for factor, name in ((2.0, "doubled"), (0.5, "halved"), (4.0, "four times too large")):
        if abs(ratio / math.sqrt(factor) - 1) < 0.02:
            return 0.0, f"{text}: {ratio:.3f}× — is k_s {name} (ω ∝ √k_s)?"
    return 0.0, f"{text}: {ratio:.3f}× off — check the elastic term k_s (|d| - r)"


def check_damping(sub):
    """The damping takes the amplitude down as exp(-γt), γ = k_d/m (the relative velocity of two
    equal masses is damped by 2 k_d/m)."""
    run = _one_spring(sub)
    broken = _flew_apart(run, sub)
    if broken:
        return 0.0, broken
    s, t, p = np.abs(run["s"]), run["t"], run["scene"].p
    period = round(2 * math.pi / run["omega"] / p.dt)  # samples in one period
    first, last = int(np.argmax(s[:period])), len(s) - period + int(np.argmax(s[-period:]))
    measured = math.log(s[first] / s[last]) / (t[last] - t[first])
    text = f"the oscillation decays at γ = {measured:.3f} 1/s, theory k_d/m = {run['gamma']:.3f} 1/s"
    if abs(measured / run["gamma"] - 1) < 0.05:
        return 1.0, text
    if measured < -0.1 * run["gamma"]:
        return 0.0, (f"{text} — the oscillation GROWS ({s[last] / s[first]:.2f}× in {t[last] - t[first]:.2f} s): "
                     "damping with the wrong sign feeds energy in; it must oppose (v_p - v_q)·d̂")
    if abs(measured) <= 0.1 * run["gamma"]:
        return 0.0, f"{text} — the spring keeps its energy: is the damping term k_d (v_p - v_q)·d̂ missing?"
    return 0.0, (f"{text} — {measured / run['gamma']:.2f}× too strong or weak: damp (v_p - v_q)·d̂ along d̂, "
                 "with k_d")


def check_chain_energy(sub):
    """The undamped chain (preset ``chain``: Verlet, 16 points, its lowest mode) keeps its
    energy.total — measured with the student's spring_energy — to 10⁻³, and that energy is the
    grader's k_s (|d| - r)²/2."""
    scene = load_with("springs", sub, "chain")
    measured, true = [scene.metrics()["energy.total"]], [_energy(scene)]
    for _ in range(30):  # 0.3 s, about one period of the mode
        scene.step(checked=False)
        measured.append(scene.metrics()["energy.total"])
        true.append(_energy(scene))
    measured, true = np.array(measured), np.array(true)
    if not np.all(np.isfinite(true)) or _max_strain(scene) > 1.0:
        return 0.0, (f"the chain flies apart in {scene.time:.2f} s (largest strain {_max_strain(scene):.3g})"
                     + _spring_direction(sub))
    if not np.all(np.isfinite(measured)):
        return 0.0, "the chain's energy.total (your spring_energy) is NaN or infinite"
    swing = float((measured.max() - measured.min()) / abs(measured[0]))
    true_swing = float((true.max() - true.min()) / abs(true[0]))
    if swing < 1e-3 and np.allclose(measured, true, rtol=1e-9):
        return 1.0, f"the chain's energy.total stays within {100 * swing:.3f}% of its start over {scene.time:.2f} s"
    if true_swing > 1e-3:
        return 0.0, (f"the chain's true energy swings by {100 * true_swing:.2g}% in {scene.time:.2f} s: the force is "
                     "not the gradient of k_s (|d| - r)²/2" + _spring_direction(sub))
    ratio = measured[0] / true[0]
    text = (f"the chain's energy.total (your spring_energy) swings by {100 * swing:.2g}% while the true energy "
            f"stays within {100 * true_swing:.2g}%: it is {ratio:.3g}× the true energy at the start")
    if abs(ratio - 2) < 1e-6:
        text += " — twice the elastic energy: is the ½ missing?"
    return 0.0, text


def check_free_fall(sub):
    """Springs off (k_s = k_d = 0), air drag on, random velocities: every point follows symplectic
    Euler's recurrence v' = v + dt ((0, -g) - c v), x' = x + dt v' to 10⁻⁹."""
    scene = load_with("springs", sub, "chain", nx=4, pin="none", integrator="symplectic_euler", k_s=0.0, mode=0,
                      gravity=9.81, drag=0.3)
    p = scene.p
    rng = np.random.default_rng(case_seed(3))
    x0, v0 = scene.network.points.copy(), rng.normal(0, 1, (4, 2))
    scene.set_state(x0, v0)
    frames = 10
    for _ in range(frames):
        scene.step(checked=False)
    got = scene.state()["x"].astype(np.float64)
    n = frames * p.substeps

    def recurrence(symplectic=True, dt_x=p.dt, dt_v=p.dt):
        x, v = x0.copy(), v0.copy()
        for _ in range(n):
            a = np.array([0.0, -p.gravity]) - p.drag * v
            if symplectic:
                v = v + dt_v * a
                x = x + dt_x * v
            else:
                x, v = x + dt_x * v, v + dt_v * a
        return x

    want = recurrence()
    err = float(np.abs(got - want).max()) if np.all(np.isfinite(got)) else math.inf
    text = f"after {n} substeps ({scene.time:.2f} s) the points are {err:.3g} m off symplectic Euler's recurrence"
    if err <= 1e-9:
        return 1.0, text
    for mistake, x in (("it follows explicit Euler: x' = x + dt v moves with the OLD velocity",
                        recurrence(symplectic=False)),
                       ("it follows x' = x + v': the position update is missing its dt", recurrence(dt_x=1.0)),
                       ("it follows v' = v + a: the velocity update is missing its dt", recurrence(dt_v=1.0))):
        if np.all(np.isfinite(got)) and np.allclose(got, x, rtol=1e-9, atol=1e-9):
            return 0.0, f"{text} — {mistake}"
    return 0.0, text


def check_default_cloth(sub):
    """The default cloth hangs from its corners for 0.5 s: finite, strain below 50%, its energy
    (kinetic + gravitational + elastic, from the state) never above its start, and it sags: its
    weight does more than 10⁻³ of weight·height of work (a motionless cloth does none)."""
    scene = load_with("springs", sub)
    start, scale = _energy(scene), scene.energy_scale()
    height = scene.state()["x"][:, 1].astype(np.float64)
    for frame in range(1, 31):
        scene.step(checked=False)
        energy, strain = _energy(scene), _max_strain(scene)
        if not (math.isfinite(energy) and strain < 0.5 and energy < start + 0.05 * scale):
            what = (f"its springs stretched to {strain + 1:.3g}× their rest length" if strain >= 0.5 else
                    f"its energy grew by {(energy - start) / scale:.3g}× the weight times the height")
            hint = _spring_direction(sub) or (" — the springs pull as they should: check the integrator step "
                                              "(the free-fall check)")
            return 0.0, f"the cloth explodes: after {frame} frames ({scene.time:.3f} s) {what}{hint}"
    # held at two corners, it must sag: its weight does work (a motionless cloth does nothing)
    sag = scene.p.mass * scene.p.gravity * float((height - scene.state()["x"][:, 1]).sum()) / scale
    if not sag > 1e-3:
        return 0.0, (f"the cloth does not sag: in {scene.time:.1f} s its weight did {sag:.2g} × weight·height of "
                     "work (a cloth held at two corners must fall until its springs carry it) — do the forces "
                     "and the step move the points at all?")
    return 1.0, (f"the cloth hangs for {scene.time:.1f} s, largest strain {100 * _max_strain(scene):.1f}%, "
                 f"sagging by {sag:.2g} × weight·height, energy {(_energy(scene) - start) / scale:+.3f} × "
                 "weight·height from its start")


def check_implicit_stiff(sub):
    """Implicit Euler (Baraff–Witkin, with the student's force and stiffness) carries the stiff cloth
    at 16 × 16 points (the preset's k_s and m: dt·ω ≈ 10) for 5 frames: CG converges, the strain stays
    below 1%, the energy falls."""
    scene = load_with("springs", sub, "stiff", integrator="implicit_euler", nx=16, ny=16, spacing=1 / 15)
    start, tolerance = _energy(scene), scene.p.cg_tolerance
    worst = 0.0
    for frame in range(1, 6):
        scene.step(checked=False)
        residual = scene.metrics()["cg.residual"]
        worst = max(worst, residual if math.isfinite(residual) else math.inf)
        energy, strain = _energy(scene), _max_strain(scene)
        if not (math.isfinite(energy) and strain < 0.01 and energy <= start):
            # a NaN state is no evidence against spring_stiffness: the unit checks below say which failed
            hint = _spring_direction(sub) or ("" if not math.isfinite(energy) else
                                              " — check the force and spring_stiffness (is it -∂f/∂p?)"
                                              if worst <= tolerance else "")
            return 0.0, (f"implicit Euler fails on the stiff cloth (dt·ω = {scene.dt_omega():.3g}): after {frame} "
                         f"frames the largest strain is {100 * strain:.3g}%, the energy {energy - start:+.3g} J from "
                         f"its start, CG's largest relative residual {worst:.2g}{hint}")
    if worst > tolerance:
        return 0.0, (f"conjugate gradients did not converge (relative residual {worst:.2g} > {tolerance:g} after "
                     f"{scene.p.cg_max_iterations} iterations): the implicit matrix M + dt D + dt² S must be "
                     "positive definite — is spring_stiffness S = -∂f/∂p, with the clamp?")
    return 1.0, (f"implicit Euler carries the stiff cloth at dt·ω = {scene.dt_omega():.3g}: largest strain "
                 f"{100 * _max_strain(scene):.2f}%, CG residual ≤ {worst:.1e}, energy falls by "
                 f"{start - _energy(scene):.3g} J")


def check_implicit_crush(sub):
    """Implicit Euler crushes the jelly under the disc (preset ``inversion``, k_s 10× larger, dt·ω ≈ 12):
    with the springs compressed, CG converges only if S stays positive semi-definite (the clamp), and
    the springs carry the disc (the jelly stays above a third of its rest height; without them it is
    flattened)."""
    scene = load_with("springs", sub, "inversion", integrator="implicit_euler", k_s=20_000.0, dt=1 / 600,
                      substeps=10)
    tolerance, worst = scene.p.cg_tolerance, 0.0
    rest_height = float(np.ptp(scene.state()["x"][:, 1]))
    for frame in range(1, 41):
        scene.step(checked=False)
        residual = scene.metrics()["cg.residual"]
        worst = max(worst, residual if math.isfinite(residual) else math.inf)
        strain = _max_strain(scene)
        if worst > tolerance or not strain < 5.0:
            what = (f"conjugate gradients did not converge (relative residual {worst:.3g} > {tolerance:g})"
                    if worst > tolerance else f"the springs stretched to {strain + 1:.3g}× their rest length")
            return 0.0, (f"implicit Euler fails on the crushed jelly (dt·ω = {scene.dt_omega():.3g}): after {frame} "
                         f"frames {what}" + (_spring_direction(sub) or
                                             " — is spring_stiffness clamped, max(0, 1 - r/|d|)? Without the clamp "
                                             "a compressed spring makes the matrix indefinite"))
    height = float(np.ptp(scene.state()["x"][:, 1])) / rest_height
    if not height > 1 / 3:  # without springs that push back, the disc flattens it
        return 0.0, (f"the jelly does not carry the disc: after {scene.time:.2f} s it is {100 * height:.0f}% of its "
                     "rest height (its springs must push back and keep it above a third) — does the spring force "
                     "act, and spring_stiffness give -∂f/∂p?")
    return 1.0, (f"implicit Euler crushes the jelly at dt·ω = {scene.dt_omega():.3g} for {scene.time:.2f} s, its "
                 f"springs carrying the disc at {100 * height:.0f}% of its rest height: CG "
                 f"residual ≤ {worst:.1e}, largest strain {100 * _max_strain(scene):.0f}%")



def _one_spring_omega(**overrides):
    p = preset_values("springs", "chain", nx=2, pin="none", **overrides)
    return math.sqrt(2 * p.k_s / p.mass)


def _damped_energy(rate=2.0):
    p = preset_values("springs", "chain", nx=2, pin="none", k_d=0.02)
    return math.exp(-rate * p.k_d * 0.6 / p.mass)


#: The feedback in Swedish (sandbox grade --lang sv): each English phrase of the checks below with
#: its translation, placeholders as in sandbox/feedback.py.
SWEDISH = {
    "check the elastic term k_s (|d| - r)": "kontrollera den elastiska termen k_s (|d| - r)",
    "check the force and spring_stiffness (is it -∂f/∂p?)": "kontrollera kraften och spring_stiffness (är den -∂f/∂p?)",
    "conjugate gradients did not converge (relative residual {res} > {tol} after {n} iterations): the implicit "
    "matrix M + dt D + dt² S must be positive definite":
        "konjugerade gradienter konvergerade inte (relativ residual {res} > {tol} efter {n} iterationer): den "
        "implicita matrisen M + dt D + dt² S måste vara positivt definit",
    "do the forces and the step move the points at all?": "flyttar krafterna och steget punkterna över huvud taget?",
    "does the spring force act, and spring_stiffness give -∂f/∂p?":
        "verkar fjäderkraften, och ger spring_stiffness -∂f/∂p?",
    "implicit Euler carries the stiff cloth at dt·ω = {w}: largest strain {strain}%, CG residual ≤ {res}, energy "
    "falls by {drop} J": "implicit Euler bär det styva tyget vid dt·ω = {w}: största töjning {strain} %, "
                         "CG-residual ≤ {res}, energin faller med {drop} J",
    "implicit Euler crushes the jelly at dt·ω = {w} for {t} s, its springs carrying the disc at {h}% of its rest "
    "height: CG residual ≤ {res}, largest strain {strain}%":
        "implicit Euler klämmer ihop skumgummit vid dt·ω = {w} i {t} s, dess fjädrar bär skivan vid {h} % av "
        "vilohöjden: CG-residual ≤ {res}, största töjning {strain} %",
    "implicit Euler fails on the crushed jelly (dt·ω = {w}): after {n} frames {what}":
        "implicit Euler misslyckas med det hopklämda skumgummit (dt·ω = {w}): efter {n} bildrutor {what}",
    "implicit Euler fails on the stiff cloth (dt·ω = {w}): after {n} frames the largest strain is {strain}%, the "
    "energy {e} J from its start, CG's largest relative residual {res}":
        "implicit Euler misslyckas med det styva tyget (dt·ω = {w}): efter {n} bildrutor är den största töjningen "
        "{strain} %, energin {e} J från starten, CG:s största relativa residual {res}",
    "is k_s {how} (ω ∝ √k_s)?": "är k_s {how} (ω ∝ √k_s)?",
    "is spring_stiffness S = -∂f/∂p, with the clamp?": "är spring_stiffness S = -∂f/∂p, med avklippningen?",
    "is spring_stiffness clamped, max(0, 1 - r/|d|)? Without the clamp a compressed spring makes the matrix "
    "indefinite": "är spring_stiffness avklippt, max(0, 1 - r/|d|)? Utan avklippningen gör en hoptryckt fjäder "
                  "matrisen indefinit",
    "it must oppose (v_p - v_q)·d̂": "den måste motverka (v_p - v_q)·d̂",
    "the chain flies apart in {t} s (largest strain {strain})":
        "kedjan flyger isär på {t} s (största töjning {strain})",
    "the chain's energy.total (your spring_energy) is NaN or infinite":
        "kedjans energy.total (din spring_energy) är NaN eller oändlig",
    "the chain's energy.total stays within {err}% of its start over {t} s":
        "kedjans energy.total håller sig inom {err} % av starten under {t} s",
    "the chain's true energy swings by {err}% in {t} s: the force is not the gradient of k_s (|d| - r)²/2":
        "kedjans sanna energi svänger med {err} % på {t} s: kraften är inte gradienten av k_s (|d| - r)²/2",
    "the cloth does not sag: in {t} s its weight did {w} × weight·height of work (a cloth held at two corners must "
    "fall until its springs carry it)": "tyget hänger inte ner: på {t} s uträttade dess tyngd {w} × tyngd·höjd i "
                                        "arbete (ett tyg som hålls i två hörn måste falla tills fjädrarna bär det)",
    "the cloth explodes: after {n} frames ({t} s) {what}": "tyget exploderar: efter {n} bildrutor ({t} s) {what}",
    "the cloth hangs for {t} s, largest strain {strain}%, sagging by {sag} × weight·height, energy {e} × "
    "weight·height from its start": "tyget hänger i {t} s, största töjning {strain} %, sjunker {sag} × "
                                    "tyngd·höjd, energin {e} × tyngd·höjd från starten",
    "the jelly does not carry the disc: after {t} s it is {h}% of its rest height (its springs must push back and "
    "keep it above a third)": "skumgummit bär inte skivan: efter {t} s är det {h} % av vilohöjden (dess fjädrar "
                              "måste trycka tillbaka och hålla det över en tredjedel)",
    "the oscillation GROWS ({ratio}× in {t} s): damping with the wrong sign feeds energy in":
        "svängningen VÄXER ({ratio}× på {t} s): dämpning med fel tecken matar in energi",
    "the spring does not oscillate: its extension changes sign {n} times in {t} s":
        "fjädern svänger inte: dess förlängning byter tecken {n} gånger på {t} s",
    "the spring keeps its energy: is the damping term k_d (v_p - v_q)·d̂ missing?":
        "fjädern behåller sin energi: saknas dämpningstermen k_d (v_p - v_q)·d̂?",
    "the springs pull as they should: check the integrator step (the free-fall check)":
        "fjädrarna drar som de ska: kontrollera integrationssteget (kontrollen av det fria fallet)",
    "{what}: {ratio}×": "{what}: {ratio}×",
    "{what}: {ratio}× off": "{what}: {ratio}× fel",
    "{ratio}× too strong or weak: damp (v_p - v_q)·d̂ along d̂, with k_d":
        "{ratio}× för stark eller svag: dämpa (v_p - v_q)·d̂ längs d̂, med k_d",
}


def _stiff_bound():
    p = preset_values("springs", "stiff")
    return p.dt * math.sqrt(24 * p.k_s / p.mass)


#: The lab's numeric questions (LAB.md), answered in the exercise file's ANSWERS.
QUESTIONS = [
    Question("one_spring_period", "the period of one free spring, task 1 question 1 (s)",
             "perioden för en fri fjäder, uppgift 1 fråga 1 (s)", lambda: 2 * math.pi / _one_spring_omega(), unit="s",
             mistakes=((lambda: 2 * math.pi / _one_spring_omega() * math.sqrt(2),
                        "that is √(k_s/m): both ends move, so ω = √(2 k_s/m)",
                        "det är √(k_s/m): båda ändarna rör sig, så ω = √(2 k_s/m)"),)),
    Question("damped_energy_ratio", "the damped spring's energy after 0.6 s over its start, task 2",
             "den dämpade fjäderns energi efter 0,6 s delad med den vid start, uppgift 2", _damped_energy,
             mistakes=((lambda: _damped_energy(1.0), "that is the amplitude's factor: the energy goes as its square",
                        "det är amplitudens faktor: energin går som dess kvadrat"),)),
    Question("stiff_dt_omega_bound", "the bound's dt·ω for the stiff cloth, task 4 question 6",
             "gränsens dt·ω för den styva duken, uppgift 4 fråga 6", _stiff_bound),
]


def checks():
    return [
        Check("spring_force: f = -(k_s (|d| - r) + k_d (v_p - v_q)·d̂) d̂", 1,
              _unit("spring_force", ["d", "dv", "rest", "k_s", "k_d"], [(2,)], FORCE_PATTERNS),
              exercises=["spring_force"]),
        Check("spring_energy: E = k_s (|d| - r)²/2", 1,
              _unit("spring_energy", ["d", "rest", "k_s"], [()], ENERGY_PATTERNS), exercises=["spring_energy"]),
        Check("symplectic_euler_step: v' = v + dt a, x' = x + dt v'", 1,
              _unit("symplectic_euler_step", ["x", "v", "a", "dt"], [(2,), (2,)], STEP_PATTERNS),
              exercises=["symplectic_euler_step"]),
        Check("spring_stiffness: S = k_s [d̂d̂ᵀ + max(0, 1 - r/|d|) (I - d̂d̂ᵀ)]", 1,
              _unit("spring_stiffness", ["d", "rest", "k_s"], [(2, 2)], STIFFNESS_PATTERNS),
              exercises=["spring_stiffness"]),
        Check("scene: one spring rings at √(2 k_s/m)", 1, check_frequency, "scene"),
        Check("scene: one spring's damping decays as exp(-k_d t/m)", 1, check_damping, "scene"),
        Check("scene: the chain keeps its energy", 1, check_chain_energy, "scene"),
        Check("scene: free fall follows symplectic Euler", 1, check_free_fall, "scene"),
        Check("scene: the default cloth hangs", 2, check_default_cloth, "scene"),
        Check("scene: implicit Euler carries the stiff cloth", 1, check_implicit_stiff, "scene"),
        Check("scene: implicit Euler crushes the jelly", 1, check_implicit_crush, "scene"),
    ] + answer_checks(QUESTIONS)
