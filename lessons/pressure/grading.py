"""The grader's checks for the pressure lab (see sandbox/grade.py and exercise.py).

Unit checks compare each function with the lesson's own on random inputs, degenerate ones
included (a zero-length spring, coincident points, a crushed or inside-out area, collinear
points), and name the degenerate case or the pattern (the opposite sign, twice too large, the
damping missing) of a wrong answer. Scene checks run the lesson with the student's functions in
place: a free balloon, kicked at its equilibrium R_eq, must breathe around A_eq at the frequency
and with the damping theory predicts; free flight must keep Σ m v; the default balloon must land
and bounce. Areas are measured in NumPy from the positions, never with the student's shoelace.
"""
import math
import weakref

import numpy as np

from sandbox.errors import InstabilityError
from sandbox.exercise import (Check, Exercise, Question, answer_checks, case_seed, compare_rows, map_function,
                              preset_values)
from sandbox.submission import load_with

from . import scene as lesson
from . import formulas

# The lesson's own functions, kept before any submission is installed in their place.
REFERENCE = {name: getattr(formulas, name) for name in
             ("spring_force", "shoelace_term", "gas_pressure", "pressure_force")}

EXERCISES = [Exercise(name, "lessons.pressure.kernels") for name in REFERENCE]

FREE = dict(gravity=0.0, ground=False, drop_height=0.0)  # a balloon alone in space, centred at 0


# -- unit checks --------------------------------------------------------------------------------
def _cases(n=64, seed=7):
    """Random arguments, and {row: what is degenerate about it} for the first rows."""
    rng = np.random.default_rng(case_seed(seed))
    xi, xj = rng.normal(0, 0.5, (n, 2)), rng.normal(0, 0.5, (n, 2))
    vi, vj = rng.normal(0, 2, (n, 2)), rng.normal(0, 2, (n, 2))
    rest = rng.uniform(0.01, 1.0, n)
    k_s, k_d = rng.uniform(10, 5000, n), rng.uniform(0.1, 10, n)
    xj[0] = xi[0]                                        # coincident points
    xj[1], rest[1] = xi[1], 0.0                          # ... and a zero rest length
    xj[2] = xi[2] + rest[2] * np.array([0.6, 0.8])       # at its rest length, both at rest
    vi[2] = vj[2] = 0.0
    k_d[3] = 0.0                                         # no damping
    vj[4] = vi[4]                                        # moving together
    rest[5] = 0.0                                        # a zero-rest-length spring
    xj[6] = xi[6] + 0.01 * rest[6] * np.array([1.0, 0.0])  # crushed to 1% of its rest length
    spring_labels = {0: "coincident points (a zero-length spring)", 1: "coincident points, rest length 0",
                     2: "at its rest length and at rest", 3: "k_d = 0", 4: "both ends moving together",
                     5: "rest length 0", 6: "crushed to 1% of its rest length"}

    a, b = rng.normal(0, 1, (n, 2)), rng.normal(0, 1, (n, 2))
    b[0] = a[0]                                          # coincident points
    a[1] = 0.0                                           # a point at the origin
    b[2] = 3.0 * a[2]                                    # collinear with the origin
    a[3], b[3] = (1.0, 0.0), (0.0, 1.0)                  # counter-clockwise: +½
    a[4], b[4] = (0.0, 1.0), (1.0, 0.0)                  # clockwise: -½
    shoelace_labels = {0: "coincident points", 1: "a point at the origin", 2: "collinear with the origin",
                       3: "a = (1, 0), b = (0, 1): counter-clockwise, ½ exactly",
                       4: "a = (0, 1), b = (1, 0): clockwise, -½ exactly"}

    nRT = rng.uniform(0.1, 100, n)
    area_floor = rng.uniform(1e-8, 1e-4, n)
    area = rng.uniform(1e-3, 2.0, n)
    area[0] = 0.0                                        # crushed flat
    area[1] = -0.3                                       # inside out
    area[2] = area_floor[2]                              # on the floor
    nRT[3] = 0.0                                         # no gas
    area[4] = 2.0 * area_floor[4]                        # just above the floor
    gas_labels = {0: "A = 0 (crushed flat)", 1: "A < 0 (turned inside out)", 2: "A on the floor",
                  3: "nRT = 0", 4: "A just above the floor"}

    pressure = rng.uniform(0, 200, n)
    x_prev, x_next = rng.normal(0, 0.5, (n, 2)), rng.normal(0, 0.5, (n, 2))
    x_next[0] = x_prev[0]                                # coincident neighbours
    pressure[1] = 0.0                                    # no gas
    x_prev[2], x_next[2], pressure[2] = (1.0, 0.0), (-1.0, 0.0), 1.0  # the top of a ccw ring: up
    x_prev[3], x_next[3] = (0.0, -1.0), (0.0, 1.0)                    # the right side: to the right
    force_labels = {0: "coincident neighbours", 1: "P = 0",
                    2: "the top of a counter-clockwise ring (x_prev = (1, 0), x_next = (-1, 0), P = 1): f = (0, 1), outwards",
                    3: "the right side of a counter-clockwise ring (x_prev = (0, -1), x_next = (0, 1)): f points to +x"}

    return dict(xi=xi, xj=xj, vi=vi, vj=vj, rest=rest, k_s=k_s, k_d=k_d, a=a, b=b, nRT=nRT, area=area,
                area_floor=area_floor, pressure=pressure, x_prev=x_prev, x_next=x_next), dict(
        spring_force=spring_labels, shoelace_term=shoelace_labels, gas_pressure=gas_labels,
        pressure_force=force_labels)


def _unit(name, arg_names, shape, patterns):
    """A unit check of ``name`` against the lesson's function (see compare_rows). patterns: (what
    the mistake is, (args, want) → the result it would give) — the first that matches every row
    names the mistake."""
    def run(sub):
        cases, labels = _cases()
        args = [cases[a] for a in arg_names]
        got, = map_function(getattr(sub, name), args, [shape])
        want, = map_function(REFERENCE[name], args, [shape])
        return compare_rows(name, got, want, labels[name], patterns, args)
    return run


def _undamped(args, want):
    """The lesson's spring force with k_d (its last argument) = 0."""
    args = list(args)
    args[-1] = np.zeros_like(args[-1])
    return map_function(REFERENCE["spring_force"], args, [(2,)])[0]


def _pattern_flipped(what):
    return (f"every result has the opposite sign: {what}", lambda args, want: -want)


SPRING_PATTERNS = [
    ("it matches the spring without damping: the term k_d (v_i - v_j)·d̂ is missing", _undamped),
    _pattern_flipped("the force must pull i towards j when the spring is stretched, f = -(...) d̂ with d = x_i - x_j"),
    ("it matches the spring whose damping has the opposite sign: damping must oppose (v_i - v_j)·d̂",
     lambda args, want: 2 * _undamped(args, want) - want),
]
SHOELACE_PATTERNS = [
    ("every result is twice too large: the ½ of A = ½ Σ (x_i y_{i+1} - x_{i+1} y_i) is missing",
     lambda args, want: 2 * want),
    _pattern_flipped("the wrong orientation (b_x a_y - a_x b_y): a counter-clockwise ring must have A > 0"),
    ("every result is minus twice the right one: the ½ is missing and the orientation is wrong",
     lambda args, want: -2 * want),
]
GAS_PATTERNS = [
    ("it matches nRT / A without the floor: a crushed (A = 0) or inside-out (A < 0) shell needs max(A, A_floor)",
     lambda args, want: np.divide(args[0], args[1], out=np.full_like(want, np.inf), where=args[1] != 0)),
]
FORCE_PATTERNS = [
    _pattern_flipped("the gas pulls inwards: perp_clockwise(x_{i+1} - x_{i-1}) points out of a counter-clockwise ring"),
    ("every result is twice too large: each point gets half of its two edges' forces, ½ P perp_clockwise(...)",
     lambda args, want: 2 * want),
]


# -- scene checks -------------------------------------------------------------------------------
def ring_area(x):
    """The shoelace area of the ring x (N, 2), in NumPy: the grader's own, not the student's."""
    y = np.roll(x, -1, axis=0)
    return 0.5 * float((x[:, 0] * y[:, 1] - y[:, 0] * x[:, 1]).sum())


_breathing_runs = weakref.WeakKeyDictionary()  # per submission object: while grading, one per check


def _breathing(sub, seconds=1.5, kick=0.05):
    """A free balloon started at its equilibrium radius R_eq with every point kicked outwards at
    ``kick`` m/s, stepped (unguarded: a wrong formula should be diagnosed, not just stopped)
    for ``seconds``; one sample per substep. Returns a dict of the run (cached per submission:
    three checks read it)."""
    if sub in _breathing_runs:
        return _breathing_runs[sub]
    scene = load_with("pressure", sub, substeps=1, **FREE)
    p = scene.p
    x0, _ = scene.initial_conditions()
    scene.v.from_numpy(kick * x0 / np.linalg.norm(x0, axis=1, keepdims=True))
    scene.state_changed()
    seen_area = float(scene.area.to_numpy()[0])  # the student's shoelace, on the regular N-gon
    t, radius, spread, area = [0.0], [float(np.linalg.norm(x0, axis=1).mean())], [0.0], [ring_area(x0)]
    for _ in range(round(seconds / p.dt)):
        scene.step(checked=False)
        x = scene.x.to_numpy().astype(np.float64)
        if not np.all(np.isfinite(x)):
            break
        t.append(scene.time)
        with np.errstate(over="ignore", invalid="ignore"):  # a balloon blowing up, before it is NaN
            distance = np.linalg.norm(x - x.mean(axis=0), axis=1)
            radius.append(float(distance.mean()))
            spread.append(float(distance.std() / distance.mean()))
            area.append(ring_area(x))
    r_eq = lesson.equilibrium_radius(p.nRT, p.radius, p.n_points, p.k_s)
    run = dict(scene=scene, t=np.array(t), r=np.array(radius), spread=np.array(spread), area=np.array(area),
               finite=len(t) > round(seconds / p.dt), r_eq=r_eq, a_eq=lesson.regular_polygon_area(r_eq, p.n_points),
               seen_ratio=seen_area / ring_area(x0), s1=math.sin(math.pi / p.n_points))
    _breathing_runs[sub] = run
    return run


def _broken_breathing(run):
    """Feedback when the breathing balloon did not breathe: it collapsed, flew apart or blew up."""
    a = run["area"] / run["a_eq"]
    a = a[np.isfinite(a)]
    ended = "" if run["finite"] else f", and its positions became NaN or infinite after {run['t'][-1]:.3f} s"
    if run["seen_ratio"] < 0 and (a.max() > 2.0 or not run["finite"]):
        return (f"the gas sees a negative area ({run['seen_ratio']:.3g}× the true one) for the counter-clockwise "
                f"ring, so P = nRT / A_floor blows the balloon apart{ended} — is the shoelace area's orientation wrong?")
    if a.min() < 0.5:
        k = int(np.argmax(run["area"] < 0.5 * run["a_eq"]))
        if run["spread"][k] < 0.1:  # still round: shrinking as a whole
            return (f"the balloon collapses inwards: its area fell below A_eq / 2 after {run['t'][k]:.3f} s{ended} — "
                    "the gas must push outwards (is the pressure force's sign flipped?)")
        return (f"the shell crumples: its area fell below A_eq / 2 after {run['t'][k]:.3f} s, its points' distances "
                f"from the centre spread by {100 * run['spread'][k]:.0f}%{ended} — neighbouring points zig-zag "
                "apart: does the spring pull stretched points together, and its damping oppose (v_i - v_j)·d̂?")
    if a.max() > 2.0:
        return (f"the balloon flies apart: its area grew to {a.max():.3g} A_eq{ended} — do the springs pull "
                "stretched points together?")
    if not run["finite"]:
        return f"the free balloon's positions became NaN or infinite after {run['t'][-1]:.3f} s"
    return None


def check_equilibrium(sub):
    """The free balloon breathes around the equilibrium area A_eq of its gas and springs."""
    run = _breathing(sub)
    broken = _broken_breathing(run)
    if broken:
        return 0.0, broken
    mean = run["area"].mean() / run["a_eq"]
    if abs(mean - 1) < 2e-3:
        return 1.0, f"the free balloon breathes around {mean:.4f} A_eq (A_eq = {run['a_eq']:.4f} m²)"
    text = f"the free balloon breathes around {mean:.4f} A_eq, not A_eq = {run['a_eq']:.4f} m²"
    p = run["scene"].p
    if abs(run["seen_ratio"] - 1) > 1e-6:
        half = lesson.regular_polygon_area(lesson.equilibrium_radius(p.nRT / run["seen_ratio"], p.radius, p.n_points,
                                                                     p.k_s), p.n_points) / run["a_eq"]
        text += (f": the gas sees {run['seen_ratio']:.3g}× the shell's true area (its equilibrium with "
                 f"nRT / {run['seen_ratio']:.3g} would be {half:.4f} A_eq)"
                 + (" — is the shoelace area missing its ½?" if abs(run["seen_ratio"] - 2) < 1e-6 else ""))
    return 0.0, text


def check_frequency(sub):
    """The breathing rings at ω² = (4 k_s sin²(π/N) + 2 nRT / (N R_eq²)) / m (E''(R) over the
    mode's mass; README: "The free balloon")."""
    run = _breathing(sub)
    broken = _broken_breathing(run)
    if broken:
        return 0.0, broken
    p = run["scene"].p
    omega = math.sqrt((4 * p.k_s * run["s1"] ** 2 + 2 * p.nRT / (p.n_points * run["r_eq"] ** 2)) / p.mass)
    s = run["r"] - run["r"].mean()
    k = np.nonzero(np.sign(s[:-1]) * np.sign(s[1:]) < 0)[0]
    if len(k) < 3:
        return 0.0, f"the free balloon does not breathe: its radius crosses its mean {len(k)} times in {run['t'][-1]:.1f} s"
    crossings = run["t"][k] - s[k] * (run["t"][k + 1] - run["t"][k]) / (s[k + 1] - s[k])
    measured = math.pi * (len(crossings) - 1) / (crossings[-1] - crossings[0])
    text = f"the breathing rings at ω = {measured:.2f} rad/s, theory {omega:.2f} rad/s"
    if abs(measured / omega - 1) < 5e-3:
        return 1.0, text
    hint = (" — the gas is too soft: does it see the right area (the ½ of the shoelace)?" if measured < omega
            else " — too stiff: check k_s and the ½ of the pressure force")
    return 0.0, text + hint


def check_damping(sub):
    """The spring damping takes the breathing's amplitude down as exp(-γt/2), γ = 4 k_d sin²(π/N)/m
    (each point has two springs, each stretching at 2 sin(π/N) Ṙ, damped along itself)."""
    run = _breathing(sub)
    broken = _broken_breathing(run)
    if broken:
        return 0.0, broken
    p = run["scene"].p
    gamma = 4 * p.k_d * run["s1"] ** 2 / p.mass
    omega = math.sqrt(4 * p.k_s * run["s1"] ** 2 / p.mass)
    period = round(2 * math.pi / omega / p.dt)  # samples in about one period
    s = np.abs(run["r"] - run["r"][-3 * period:].mean())
    first, last = int(np.argmax(s[:period])), len(s) - period + int(np.argmax(s[-period:]))
    measured = 2 * math.log(s[first] / s[last]) / (run["t"][last] - run["t"][first])
    text = (f"the breathing's amplitude decays at γ = {measured:.3f} 1/s, theory 4 k_d sin²(π/N)/m = {gamma:.3f} 1/s")
    if abs(measured / gamma - 1) < 0.1:
        return 1.0, text
    if abs(measured) < 0.1 * gamma:
        return 0.0, text + " — the breathing keeps its energy: is the damping term k_d (v_i - v_j)·d̂ missing?"
    if measured < 0:
        return 0.0, text + " — the breathing grows: the damping must oppose (v_i - v_j)·d̂, check its sign"
    return 0.0, text + f" — {measured / gamma:.2f}× too strong or weak: damp only along the spring, with k_d"


def check_momentum(sub):
    """A free balloon, its points jostled and thrown in random directions, for 0.1 s: the springs
    (pairwise opposite forces) and the gas (Σ_i perp_clockwise(x_{i+1} - x_{i-1}) = 0 round any ring) keep
    Σ m v."""
    scene = load_with("pressure", sub, **FREE)
    x, v = scene.initial_conditions()
    rng = np.random.default_rng(case_seed(11))
    scene.x.from_numpy(x + rng.normal(0, 0.005, x.shape))
    scene.v.from_numpy(v + rng.normal(0, 0.3, v.shape) + [0.4, -0.2])
    scene.state_changed()
    p0 = scene.p.mass * scene.v.to_numpy().sum(axis=0)
    for _ in range(6):
        scene.step(checked=False)
    v_end = scene.v.to_numpy()
    if not np.all(np.isfinite(v_end)) or not np.abs(scene.x.to_numpy()).max() < 100:
        return 0.0, ("the jostled free balloon blew up within 0.1 s (positions NaN or beyond 100 m), so its momentum "
                     "cannot be judged: the breathing checks show why")
    drift = float(np.abs(scene.p.mass * v_end.sum(axis=0) - p0).max())
    if drift <= 1e-12:
        return 1.0, f"Σ m v kept to {drift:.1e} kg m/s over {scene.time:.2f} s of free flight"
    return 0.0, (f"Σ m v drifted by {drift:.3g} kg m/s in {scene.time:.2f} s of free flight: the forces of a "
                 "spring on its two ends must be opposite, and the gas's ½ P perp_clockwise(x_{i+1} - x_{i-1}) sums to 0")


def check_default_drop(sub):
    """The default water balloon falls, lands and bounces for 1.5 s: no instability, no fold,
    and it keeps more than half its equilibrium area."""
    scene = load_with("pressure", sub)
    a_eq = lesson.regular_polygon_area(scene.start_radius(scene.p), scene.p.n_points)
    try:
        rec = scene.run(90)
    except InstabilityError as e:
        area = ring_area(scene.x.to_numpy().astype(np.float64)) / a_eq
        shape = ("it blew apart" if not abs(area) < 2 else
                 "it collapsed: does the gas push outwards?" if area < 0.5 else f"its area {area:.2f} A_eq")
        return 0.0, f"the default balloon became unstable at frame {e.frame} ({shape}): {e}"
    x = scene.x.to_numpy().astype(np.float64)
    area = ring_area(x) / a_eq
    folds = rec["shell.self_intersections"].max()
    if area < 0.5 or folds > 0:
        return 0.0, (f"the default balloon ends at {area:.2f} A_eq with {folds:g} crossing edges: it collapsed "
                     "on landing (does the gas push outwards?)")
    if x[:, 1].min() < -0.05:
        return 0.0, f"the default balloon sank {-x[:, 1].min():.2f} m into the ground"
    return 1.0, (f"the default balloon landed and bounced for {scene.time:.1f} s with no energy growth; it ends "
                 f"at {area:.2f} A_eq with no fold")



#: The feedback in Swedish (sandbox grade --lang sv): each English phrase of the checks below with
#: its translation, placeholders as in sandbox/feedback.py.
SWEDISH = {
    "it ends at {area} A_eq with no fold": "den slutar vid {area} A_eq utan veck",
    "the breathing grows: the damping must oppose (v_i - v_j)·d̂, check its sign":
        "andningen växer: dämpningen måste motverka (v_i - v_j)·d̂, kontrollera dess tecken",
    "the breathing keeps its energy: is the damping term k_d (v_i - v_j)·d̂ missing?":
        "andningen behåller sin energi: saknas dämpningstermen k_d (v_i - v_j)·d̂?",
    "the default balloon became unstable at frame {frame} ({shape}): {why}":
        "standardballongen blev instabil i bildruta {frame} ({shape}): {why}",
    "the default balloon ends at {area} A_eq with {n} crossing edges: it collapsed on landing (does the gas push "
    "outwards?)": "standardballongen slutar vid {area} A_eq med {n} korsande kanter: den föll ihop vid landningen "
                  "(trycker gasen utåt?)",
    "the default balloon landed and bounced for {t} s with no energy growth":
        "standardballongen landade och studsade i {t} s utan att energin växte",
    "the default balloon sank {depth} m into the ground": "standardballongen sjönk {depth} m ner i marken",
    "the free balloon breathes around {area} A_eq (A_eq = {a_eq} m²)":
        "den fria ballongen andas kring {area} A_eq (A_eq = {a_eq} m²)",
    "the free balloon does not breathe: its radius crosses its mean {n} times in {t} s":
        "den fria ballongen andas inte: dess radie korsar sitt medelvärde {n} gånger på {t} s",
    "the gas is too soft: does it see the right area (the ½ of the shoelace)?":
        "gasen är för mjuk: ser den rätt area (½ i skosnöresformeln)?",
    "the jostled free balloon blew up within 0.1 s (positions NaN or beyond 100 m), so its momentum cannot be "
    "judged: the breathing checks show why": "den knuffade fria ballongen exploderade inom 0,1 s (positioner NaN "
                                             "eller bortom 100 m), så dess rörelsemängd kan inte bedömas: "
                                             "andningskontrollerna visar varför",
    "too stiff: check k_s and the ½ of the pressure force": "för styv: kontrollera k_s och ½ i tryckkraften",
    "{ratio}× too strong or weak: damp only along the spring, with k_d":
        "{ratio}× för stark eller svag: dämpa bara längs fjädern, med k_d",
    "Σ m v drifted by {drift} kg m/s in {t} s of free flight: the forces of a spring on its two ends must be "
    "opposite, and the gas's ½ P perp_clockwise(x_{a} - x_{b}) sums to 0":
        "Σ m v drev {drift} kg m/s på {t} s fri flykt: en fjäders krafter på dess två ändar måste vara motsatta, "
        "och gasens ½ P perp_clockwise(x_{a} - x_{b}) summerar till 0",
    "Σ m v kept to {drift} kg m/s over {t} s of free flight": "Σ m v hölls inom {drift} kg m/s under {t} s fri flykt",
}


def _breathing_gamma():
    p = preset_values("pressure")
    return 4 * p.k_d * math.sin(math.pi / p.n_points) ** 2 / p.mass


#: The lab's numeric questions (LAB.md), answered in the exercise file's ANSWERS.
QUESTIONS = [
    Question("breathing_gamma", "the breathing's damping rate γ of the default shell, task 1 (1/s)",
             "andningens dämpningstakt γ för standardskalet, uppgift 1 (1/s)", _breathing_gamma, unit="1/s",
             mistakes=((lambda: _breathing_gamma() / 2, "that is γ/2, the amplitude's rate: γ is the energy's",
                        "det är γ/2, amplitudens takt: γ är energins"),)),
]


def checks():
    return [
        Check("spring_force: f = -(k_s (|d| - r) + k_d (v_i - v_j)·d̂) d̂", 1,
              _unit("spring_force", ["xi", "xj", "vi", "vj", "rest", "k_s", "k_d"], (2,), SPRING_PATTERNS),
              exercises=["spring_force"]),
        Check("shoelace_term: ½ (a_x b_y - b_x a_y)", 1,
              _unit("shoelace_term", ["a", "b"], (), SHOELACE_PATTERNS), exercises=["shoelace_term"]),
        Check("gas_pressure: P = nRT / max(A, A_floor)", 1,
              _unit("gas_pressure", ["nRT", "area", "area_floor"], (), GAS_PATTERNS), exercises=["gas_pressure"]),
        Check("pressure_force: ½ P perp_clockwise(x_{i+1} - x_{i-1})", 1,
              _unit("pressure_force", ["pressure", "x_prev", "x_next"], (2,), FORCE_PATTERNS),
              exercises=["pressure_force"]),
        Check("scene: the free balloon breathes around A_eq", 2, check_equilibrium, "scene"),
        Check("scene: the breathing's frequency", 1, check_frequency, "scene"),
        Check("scene: the damping's decay rate", 1, check_damping, "scene"),
        Check("scene: free flight keeps Σ m v", 1, check_momentum, "scene"),
        Check("scene: the default balloon lands and bounces", 1, check_default_drop, "scene"),
    ] + answer_checks(QUESTIONS)
