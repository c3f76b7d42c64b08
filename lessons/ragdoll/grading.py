"""The grader's checks for the ragdoll lab (see sandbox/grade.py and exercise.py).

Unit checks compare each function with the lesson's own on random inputs, degenerate ones
included (coincident points, an immovable point w = 0, a distance already inside [d_min, d_max],
collinear triples, a zero-length arm, no contact), and name the degenerate case or the pattern
(the opposite sign, dt instead of dt², the sequential update) of a wrong answer. Scene checks run
the lesson with the student's functions in place, unguarded where a wrong formula should be
diagnosed rather than just stopped: free fall must follow the parabola exactly, a stretched
ragdoll must come back to its rest lengths, a tumbling one must keep Σ m v, the mirror-symmetric
ragdoll must stay symmetric under the parallel update, friction must stop a sliding pair after
v²/(2 μ g), and the default drop down the stairs must keep its joints and stay out of the surfaces.
"""
import math

import numpy as np
import taichi as ti

import sandbox
from sandbox.errors import InstabilityError
from sandbox.exercise import (Check, Exercise, Question, answer_checks, case_seed, compare_rows, map_function,
                              preset_values, rows)
from sandbox.submission import load_with
from sandbox.tape import observe

from . import model
from . import solver as lesson

# The lesson's own functions, kept before any submission is installed in their place.
REFERENCE = {name: getattr(lesson, name) for name in
             ("verlet_step", "stick_correction", "sticks_in_parallel", "angle_correction", "contact_response")}
SEQUENTIAL = lesson.sticks_in_sequence

EXERCISES = [Exercise(name, "lessons.ragdoll.solver") for name in REFERENCE]


# -- unit checks: random and degenerate inputs ----------------------------------------------------
def perp_ccw_np(u):
    """u rotated by +90°, in NumPy."""
    return np.array([-u[1], u[0]])


def _unit_cases(n=64, seed=5):
    """Random arguments of each exercise, and {row: what is degenerate about it} for the first rows."""
    rng = np.random.default_rng(case_seed(seed))
    c = {}
    # Verlet
    c["x"] = rng.normal(0, 2, (n, 2))
    c["x_prev"] = c["x"] - rng.normal(0, 0.02, (n, 2))
    c["dt"] = rng.uniform(1e-4, 0.05, n)
    c["gravity"] = rng.uniform(1, 20, n)
    c["damping"] = rng.uniform(0, 5, n)
    c["x_prev"][0] = c["x"][0]                                  # at rest
    c["gravity"][1] = 0.0                                       # no gravity
    c["damping"][2] = 0.0                                       # no damping
    c["dt"][3], c["damping"][3] = 1e-9, 0.0                     # a tiny step
    verlet = {0: "at rest (x* = x)", 1: "g = 0", 2: "damping = 0", 3: "dt = 1e-9"}

    # sticks
    c["x1"], c["x2"] = rng.normal(0, 1, (n, 2)), rng.normal(0, 1, (n, 2))
    c["w1"], c["w2"] = rng.uniform(0.01, 2, n), rng.uniform(0.01, 2, n)
    length = np.linalg.norm(c["x2"] - c["x1"], axis=1)
    scale = rng.uniform(0.3, 1.5, n)
    c["d_min"], c["d_max"] = length * scale, length * scale
    c["x2"][0] = c["x1"][0]                                     # coincident points
    c["w1"][1] = 0.0                                            # x1 immovable: only x2 moves
    c["w1"][2] = c["w2"][2] = 0.0                               # both immovable
    c["d_min"][3], c["d_max"][3] = 0.5 * length[3], 2.0 * length[3]   # inside [d_min, d_max]
    c["d_min"][4], c["d_max"][4] = 0.0, 0.5 * length[4]         # a rope link, stretched
    c["d_min"][5], c["d_max"][5] = 2.0 * length[5], 3.0 * length[5]  # compressed below d_min
    c["d_min"][6] = c["d_max"][6] = 0.0                         # zero rest length
    stick = {0: "coincident points (L = 0)", 1: "w1 = 0 (x1 immovable)", 2: "w1 = w2 = 0 (both immovable)",
             3: "L inside [d_min, d_max]: no correction", 4: "d_min = 0, stretched beyond d_max",
             5: "compressed below d_min", 6: "d_min = d_max = 0"}

    # angles
    c["xi"], c["xj"], c["xk"] = rng.normal(0, 1, (n, 2)), rng.normal(0, 1, (n, 2)), rng.normal(0, 1, (n, 2))
    c["wi"], c["wj"], c["wk"] = rng.uniform(0.01, 2, n), rng.uniform(0.01, 2, n), rng.uniform(0.01, 2, n)
    centre, half = rng.uniform(0.3, 2 * math.pi - 0.3, n), rng.uniform(0.05, 0.8, n)
    c["xk"][0] = 2 * c["xj"][0] - c["xi"][0]                    # collinear, straight (θ = π)
    centre[0], half[0] = 2.0, 0.5                               # ... outside [1.5, 2.5]
    c["xk"][1] = c["xj"][1] + 0.5 * (c["xi"][1] - c["xj"][1])   # collinear, folded (θ = 0)
    c["xi"][2] = c["xj"][2]                                     # zero-length arm u
    c["xk"][3] = c["xj"][3]                                     # zero-length arm w
    centre[4], half[4] = math.pi, math.pi                       # any angle allowed
    c["wi"][5] = c["wj"][5] = c["wk"][5] = 0.0                  # all immovable
    c["wj"][6] = 0.0                                            # the middle point immovable
    c["xk"][7] = 2 * c["xj"][7] - c["xi"][7]                    # straight and allowed (θ = π in range)
    centre[7], half[7] = math.pi, 0.5
    c["theta_min"], c["theta_max"] = centre - half, centre + half
    c["cone"] = np.array([model.angle_cone(a, b) for a, b in zip(c["theta_min"], c["theta_max"])])
    angle = {0: "collinear and straight (θ = π), range [1.5, 2.5]", 1: "collinear, folded onto itself (θ = 0)",
             2: "a zero-length arm (xi = xj)", 3: "a zero-length arm (xk = xj)", 4: "every angle allowed",
             5: "all three immovable (w = 0)", 6: "the middle point immovable", 7: "straight, inside its range"}

    # contacts
    c["p"] = rng.normal(0, 1, (n, 2))
    c["p_prev"] = c["p"] - rng.normal(0, 0.05, (n, 2))
    phi = rng.uniform(0, 2 * math.pi, n)
    c["normal"] = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    c["depth"] = rng.uniform(0.001, 0.05, n)
    c["friction"] = rng.uniform(0, 2, n)
    c["depth"][0] = -0.01                                       # clear of the surface
    c["depth"][1] = 0.0                                         # touching
    c["friction"][2] = 0.0                                      # no friction
    c["p_prev"][3] = c["p"][3]                                  # at rest
    c["p_prev"][4] = c["p"][4] - 1e-4 * perp_ccw_np(c["normal"][4])  # a small slide: static friction holds
    c["friction"][4] = 1.0
    c["p_prev"][5] = c["p"][5] - 0.1 * perp_ccw_np(c["normal"][5])   # a long slide: it slides on
    c["friction"][5], c["depth"][5] = 0.5, 0.01
    contact = {0: "depth < 0 (no contact)", 1: "depth = 0", 2: "friction = 0", 3: "at rest (p* = p)",
               4: "a small tangential move: static friction stops it", 5: "a long slide: kinetic friction"}
    return c, dict(verlet_step=verlet, stick_correction=stick, angle_correction=angle, contact_response=contact)


def _unit(name, arg_names, shapes, patterns=()):
    """A unit check of ``name`` against the lesson's function (see compare_rows), its return values
    side by side in one row per case."""
    def run(sub):
        cases, labels = _unit_cases()
        args = [cases[a] for a in arg_names]
        got = rows(map_function(getattr(sub, name), args, shapes))
        want = rows(map_function(REFERENCE[name], args, shapes))
        return compare_rows(name, got, want, labels[name], patterns, args)
    return run


def _flipped(what):
    return (f"every result has the opposite sign: {what}", lambda args, want: -want)


def _slide_verlet(args, want):
    """The slide's x' = ... + a dt: the lesson's step, with a dt² replaced by a dt."""
    x, x_prev, dt, g, k = args
    return want + (np.stack([np.zeros_like(g), -g], axis=1) * (dt - dt * dt)[:, None])


def _undamped_verlet(args, want):
    x, x_prev, dt, g, k = args
    return 2 * x - x_prev + np.stack([np.zeros_like(g), -g], axis=1) * (dt * dt)[:, None]


def _unweighted_stick(args, want):
    """Both ends moved by half the stretch each, whatever their masses."""
    x1, x2, w1, w2, d_min, d_max = args
    d = x2 - x1
    length = np.linalg.norm(d, axis=1)
    target = np.clip(length, d_min, d_max)
    with np.errstate(invalid="ignore", divide="ignore"):
        diff = np.where(length > 0, (length - target) / np.where(length > 0, length, 1.0), 0.0)[:, None] * d
    return np.concatenate([0.5 * diff, -0.5 * diff], axis=1)


def _no_friction(args, want):
    p, p_prev, normal, depth, mu = args
    return p + np.where(depth > 0, depth, 0.0)[:, None] * normal


VERLET_PATTERNS = [
    ("it matches the slide's x' = 2x - x* + a dt: position Verlet needs a dt² (dt squared)", _slide_verlet),
    ("it matches Verlet without damping: the velocity damping c = damping·dt is missing", _undamped_verlet),
    ("the gravity term has the wrong sign: a = (0, -g) points down",
     lambda args, want: want + 2 * np.stack([np.zeros_like(args[3]), args[3]], axis=1) * (args[2] ** 2)[:, None]),
]
STICK_PATTERNS = [
    _flipped("the stick pushes its ends further apart when stretched (diff d must go to x1, -diff d to x2, "
             "with d = x2 - x1)"),
    ("it matches the correction that moves both ends equally: weight them by their inverse masses w1, w2",
     _unweighted_stick),
]
ANGLE_PATTERNS = [
    _flipped("the chain bends further out of its range: Δx_p = -λ w_p g_p"),
]
CONTACT_PATTERNS = [
    ("it matches the projection without friction: the tangential move must shrink by μ·depth",
     _no_friction),
]


# -- unit check of the Jacobi sweep, on a ragdoll's sticks -----------------------------------------
def _sweep_kernel(func):
    """A kernel that runs ``func`` (a sweep: sticks_in_parallel, or the sequential one) over one
    body, serially (the outer loop of one iteration keeps the sweep's own loops serial)."""
    parallel = func is not SEQUENTIAL

    @ti.kernel
    def sweep(x: ti.types.ndarray(), w: ti.types.ndarray(), sticks: ti.types.ndarray(),
              limits: ti.types.ndarray(), inc_start: ti.types.ndarray(), inc: ti.types.ndarray(),
              delta: ti.types.ndarray(), active: ti.types.ndarray(), share: ti.types.ndarray(),
              drag_index: int):
        for _ in range(1):
            if ti.static(parallel):
                func(x, w, sticks, limits, 0, sticks.shape[0], 0, x.shape[0], inc_start, inc, delta, active,
                     share, drag_index)
            else:
                func(x, w, sticks, limits, 0, sticks.shape[0], drag_index)
    return sweep


def _sweep_setups():
    """Two stretched ragdolls: (rigid sticks, all free) and (min/max distances, the shoulder
    pinned, a hand held by the mouse, the knee on top of its foot). Returns (what, arrays, drag
    index, masses) for each."""
    body = sandbox.load("ragdoll", "limp", tilt=0.3).bodies
    rng = np.random.default_rng(case_seed(3))
    out = []
    for what, stretch, drag in (("rigid sticks", (1.0, 1.0), -1),
                                ("min/max distances, a pinned shoulder, a held hand, a knee on its foot",
                                 (0.9, 1.1), 1)):
        x = body.x + rng.normal(0, 0.05, body.x.shape)
        w = body.inv_mass.copy()
        if drag >= 0:
            w[3] = 0.0
            x[7] = x[9]
        start, entries = model.incidence(len(x), body.sticks)
        arrays = dict(x=(x, "vec2"), w=(w, "float"), sticks=(body.sticks, "int"),
                      limits=(body.rest[:, None] * np.array(stretch), "float"), inc_start=(start, "int"),
                      inc=(entries, "int"), delta=(np.zeros((len(body.sticks), 2, 2)), "vec2"),
                      active=(np.zeros(len(body.sticks)), "int"), share=(np.zeros(len(x)), "int"))
        out.append((what, arrays, drag, body.mass))
    return out


def _run_sweep(func, arrays, drag):
    nd = {}
    for name, (values, kind) in arrays.items():
        shape = values.shape[:-1] if kind == "vec2" else values.shape
        a = ti.ndarray(sandbox.vec2 if kind == "vec2" else (ti.i32 if kind == "int" else float), shape)
        a.from_numpy(values.astype(np.int32 if kind == "int" else sandbox.runtime.np_float()))
        nd[name] = a
    _sweep_kernel(func)(nd["x"], nd["w"], nd["sticks"], nd["limits"], nd["inc_start"], nd["inc"], nd["delta"],
                        nd["active"], nd["share"], drag)
    return nd["x"].to_numpy().astype(np.float64)


def check_sweep(sub):
    """The student's sticks_in_parallel (with the lesson's stick_correction, so that a wrong stick
    is charged to exercise 2 only) against the lesson's, on two stretched ragdolls."""
    own = getattr(sub, "stick_correction", None)
    if own is not None:
        sub.stick_correction = REFERENCE["stick_correction"]
    try:
        notes, score = [], 1.0
        for what, arrays, drag, mass in _sweep_setups():
            got = observe("sticks_in_parallel", lambda: _run_sweep(sub.sticks_in_parallel, arrays, drag),
                          shape=arrays["x"][0].shape)
            want = _run_sweep(REFERENCE["sticks_in_parallel"], arrays, drag)
            err = np.abs(got - want).max() if np.isfinite(got).all() else math.inf
            if err <= 1e-12:
                notes.append(f"{what}: matches (largest error {err:.1e} m)")
                continue
            score = 0.0
            x0 = arrays["x"][0]
            if np.isfinite(got).all() and np.abs(got - _run_sweep(SEQUENTIAL, arrays, drag)).max() <= 1e-12:
                notes.append(f"{what}: it matches the SEQUENTIAL update (Gauss–Seidel), off the parallel one by "
                             f"{err:.3g} m — every stick must propose its candidates from the same old positions "
                             "(write delta, not x) and each point then moves to their mean")
                continue
            moved = np.abs(mass @ (got - x0)).max() if np.isfinite(got).all() else math.inf
            text = f"{what}: off the lesson's sweep by {err:.3g} m"
            if moved > 1e-12:
                text += (f", and Σ m x moved by {moved:.3g} kg m: the mean of the candidates keeps Σ m x only "
                         "with the split inverse masses K_i w_i (split_inverse_mass)")
            notes.append(text)
        return score, "sticks_in_parallel: " + "; ".join(notes)
    finally:
        if own is not None:
            sub.stick_correction = own


# -- scene checks ---------------------------------------------------------------------------------
FREE = dict(gravity=0.0, ground=False, walls=False, stairs=0, obstacles="")


def _advance(scene, frames):
    """Unguarded frames (a wrong formula should be diagnosed, not just stopped); False if the
    positions became NaN or infinite."""
    for _ in range(frames):
        scene.step(checked=False)
    return bool(np.isfinite(scene.x.to_numpy()).all())


def check_free_fall(sub):
    """A slack rope thrown in free space: nothing constrains it, so each point follows
    x0 + v0 t + a t²/2 exactly (Verlet is exact for constant acceleration)."""
    scene = load_with("ragdoll", sub, "rope", links=4, max_stretch=2.0, pin=False, speed=3.0, launch_angle=1.0,
                      ground=False, walls=False, obstacles="", start_y=0.0)
    x0, v0, g = scene.bodies.x, scene.bodies.v, scene.p.gravity
    finite = _advance(scene, 15)
    t = scene.time
    exact = x0 + v0 * t + 0.5 * np.array([0.0, -g]) * t * t
    fall = 0.5 * g * t * t
    if not finite:
        return 0.0, "the free rope's positions became NaN or infinite"
    x = scene.state()["x"]
    err = float(np.abs(x - exact).max())
    if err <= 1e-9:
        return 1.0, f"the thrown rope follows x0 + v0 t + a t²/2 to {err:.1e} m after {t:.2f} s"
    ratio = float(exact[:, 1].mean() - x[:, 1].mean()) / fall + 1  # how many times the true fall it fell
    text = f"the thrown rope is off the parabola by {err:.3g} m after {t:.2f} s (it fell {ratio:.3g}× as far)"
    if ratio > 5:
        text += (f" — it falls about 1/dt = {1 / scene.p.dt:.0f} times too far: is the acceleration multiplied "
                 "by dt instead of dt²?")
    elif ratio < 0:
        text += " — it falls upwards: check the sign of gravity"
    return 0.0, text


def _stretched(sub, angles):
    """The ragdoll in free space with its joints stretched by noise, at rest, under Jacobi."""
    scene = load_with("ragdoll", sub, "standing", solver="jacobi", angle_constraints=angles, tilt=0.0, **FREE)
    x = scene.bodies.x + np.random.default_rng(case_seed(4)).normal(0.0, 0.02, scene.bodies.x.shape)
    return scene, x


def check_restores(sub):
    """The stretched ragdoll, released at rest in free space: one frame (20 substeps × 8 parallel
    sweeps) takes the joints' error down more than a thousandfold (the lesson's: about 7000-fold)."""
    scene, x = _stretched(sub, angles=False)
    scene.load_state(x)
    before = scene.metrics()["constraint.max_rel_error"]
    finite = _advance(scene, 1)
    after = scene.metrics()["constraint.max_rel_error"] if finite else math.inf
    if after <= 1e-3 * before:
        return 1.0, f"the stretched ragdoll's joints came back from {before:.3g} to {after:.1e} of their rest lengths"
    if after > before:
        return 0.0, (f"the stretched ragdoll's joints stretch further instead of coming back: their error grew from "
                     f"{before:.3g} to {after:.3g} of the rest length in one frame — is the stick correction's sign "
                     "flipped (x1 += w1 diff d, x2 -= w2 diff d with d = x2 - x1)?")
    return 0.0, (f"the stretched ragdoll's joints came back only from {before:.3g} to {after:.3g} of their rest "
                 "lengths in 160 sweeps (the lesson's fall below 1/1000 of it): does each projection reach "
                 "|d| = L* exactly?")


def check_momentum(sub):
    """A ragdoll tumbling in free space, its joints and angles constrained, for 30 frames: every
    projection and the mean with split masses keep Σ m x, so Σ m v stays."""
    scene, x = _stretched(sub, angles=True)
    scene.load_state(scene.bodies.x, scene.bodies.x - np.random.default_rng(case_seed(2)).normal(0.0, 0.01, x.shape))
    before = np.array([scene.metrics()[f"momentum.{a}"] for a in "xy"])
    if not _advance(scene, 30):
        return 0.0, "the tumbling ragdoll's positions became NaN or infinite: it blew apart"
    drift = float(np.abs(np.array([scene.metrics()[f"momentum.{a}"] for a in "xy"]) - before).max())
    if drift <= 1e-10:
        return 1.0, f"the tumbling ragdoll kept Σ m v to {drift:.1e} kg m/s over {scene.time:.1f} s"
    return 0.0, (f"the tumbling ragdoll's Σ m v drifted by {drift:.3g} kg m/s in {scene.time:.1f} s of free flight: "
                 "every projection must keep Σ m Δx = 0 (the stick's w1, -w2; the angle's g_j = -(g_i + g_k)), and "
                 "the mean of the candidates needs the split masses K_i w_i")


def check_symmetry(sub):
    """The mirror-symmetric ragdoll, dropped upright without angle constraints, stays symmetric
    under the parallel (Jacobi) update: every constraint sees the same old positions; and it falls
    (a quarter of the way it would fall freely, at least)."""
    partner = model.mirror_partner()
    scene = load_with("ragdoll", sub, "limp", solver="jacobi", tilt=0.0, walls=False, start_y=1.0)
    start, worst = scene.state()["x"][:, 1].mean(), 0.0
    for _ in range(30):
        if not _advance(scene, 1):
            return 0.0, "the dropped ragdoll's positions became NaN or infinite"
        x = scene.state()["x"]
        worst = max(worst, float(max(np.abs(x[:, 0] + x[partner, 0]).max(), np.abs(x[:, 1] - x[partner, 1]).max())))
    # it must fall (a ragdoll that does not move is symmetric too): at least a quarter of the way
    # it would fall freely, or to the ground, whichever is nearer
    fall, free = float(start - x[:, 1].mean()), min(1.0, 0.5 * scene.p.gravity * scene.time ** 2)
    if not fall > 0.25 * free:
        return 0.0, (f"the dropped ragdoll fell {fall:.3g} m in {scene.time:.1f} s, under a quarter of the {free:.2f} m "
                     "it falls freely or to the ground: does verlet_step move the points?")
    if worst <= 1e-9:
        return 1.0, (f"the mirror-symmetric ragdoll fell {fall:.2f} m and stayed symmetric to {worst:.1e} m for "
                     f"{scene.time:.1f} s")
    return 0.0, (f"the mirror-symmetric ragdoll lost its symmetry: a point ended {worst:.3g} m from its mirror image "
                 f"within {scene.time:.1f} s — are the sticks corrected one after the other (each seeing the ones "
                 "before, as Gauss–Seidel) instead of all from the same old positions, averaged?")


def check_friction(sub):
    """A pair of particles sliding on the ground at 3 m/s stops after the Coulomb distance
    v²/(2 μ g) (μ = 0.5), and rests on the ground, not in it."""
    mu, v = 0.5, 3.0
    scene = load_with("ragdoll", sub, "rope", links=1, pin=False, speed=v, launch_angle=0.0, start_x=-2.0,
                      start_y=0.02, obstacles="", friction=mu, walls=False)
    x0 = scene.state()["x"].copy()
    if not _advance(scene, 45):
        return 0.0, "the sliding pair's positions became NaN or infinite"
    x = scene.state()["x"]
    slid, want = float(np.mean(x[:, 0] - x0[:, 0])), v * v / (2 * mu * scene.p.gravity)
    depth = float(scene.metrics()["penetration.max"])
    if depth > 1e-9:
        return 0.0, (f"the sliding pair ends {depth:.3g} m inside the ground: the projection p += depth n must move it "
                     "out along the outward normal")
    if abs(slid / want - 1) <= 1e-3 and scene.metrics()["energy.kinetic"] == 0.0:
        return 1.0, f"the sliding pair stopped after {slid:.4f} m, Coulomb's v²/(2 μ g) = {want:.4f} m"
    text = f"the sliding pair slid {slid:.4g} m, Coulomb's v²/(2 μ g) says {want:.4f} m"
    if slid > 2 * want:
        text += " — friction hardly slows it: the tangential move must shrink by μ·depth each contact"
    elif slid < 0.5 * want:
        text += (" — it stops far too soon: either friction takes more than μ·depth of the tangential move, or "
                 "gravity presses it down far too hard (see the free-fall check)")
    elif scene.metrics()["energy.kinetic"] > 0.0:
        text += " — and it still moves: when |t| <= μ depth, static friction takes all of t away"
    return 0.0, text


def check_default_drop(sub):
    """The default drop down the stairs for 40 frames, guarded: joints within 5% at impacts and
    within 0.1% at the end, nothing inside a surface, angles within 0.05 rad (3°) of their range
    (the lesson's: 0.0035, 0, 0.0074 rad), and it drops (its mean height falls by over 0.1 m)."""
    scene = load_with("ragdoll", sub)
    start = scene.state()["x"][:, 1].mean()
    try:
        rec = scene.run(40)
    except InstabilityError as e:
        return 0.0, (f"the default drop became unstable at frame {e.frame} (the guard stopped it): {e} — the other "
                     "checks show which formula")
    worst = {k: float(rec[k].max()) for k in ("constraint.max_rel_error", "penetration.max", "angle.max_violation")}
    last = float(rec["constraint.max_rel_error"][-1])
    problems = []
    if worst["constraint.max_rel_error"] > 0.05 or last > 1e-3:
        problems.append(f"its joints stretched by up to {worst['constraint.max_rel_error']:.3g} of their rest length "
                        f"({last:.3g} at the end)")
    if worst["penetration.max"] > 1e-9:
        problems.append(f"a particle went {worst['penetration.max']:.3g} m into the stairs or the obstacle")
    if worst["angle.max_violation"] > 0.05:
        problems.append(f"a chain bent {worst['angle.max_violation']:.3g} rad beyond its range")
    fall = float(start - scene.state()["x"][:, 1].mean())
    if not fall > 0.1:  # a ragdoll that does not move keeps its joints too
        problems.append(f"it did not drop: its points are on average {fall:.3g} m lower after {scene.time:.2f} s "
                        "(a dropped ragdoll falls well over 0.1 m)")
    if problems:
        listed = "; ".join(problems)
        return 0.0, f"the default drop: {listed}"
    return 1.0, (f"the default drop: joints within {worst['constraint.max_rel_error']:.2g} of their rest length, "
                 f"nothing inside a surface, angles within {worst['angle.max_violation']:.1e} rad of their range")


#: What every scene check relies on: each steps the ragdoll (verlet_step) and projects its sticks.
STEPPED = ["verlet_step", "stick_correction", "sticks_in_parallel"]



def _slide_factor():
    return 1.0 / preset_values("ragdoll").dt


#: The feedback in Swedish (sandbox grade --lang sv): each English phrase of the checks below with
#: its translation, placeholders as in sandbox/feedback.py.
SWEDISH = {
    "a chain bent {angle} rad beyond its range": "en kedja böjdes {angle} rad utanför sitt intervall",
    "a particle went {depth} m into the stairs or the obstacle":
        "en partikel gick {depth} m in i trappan eller hindret",
    "are the sticks corrected one after the other (each seeing the ones before, as Gauss–Seidel) instead of all "
    "from the same old positions, averaged?": "korrigeras stängerna en efter en (var och en ser de föregående, som "
                                              "Gauss–Seidel) i stället för alla från samma gamla positioner, "
                                              "medelvärdesbildade?",
    "every stick must propose its candidates from the same old positions (write delta, not x) and each point then "
    "moves to their mean": "varje stång måste föreslå sina kandidater från samma gamla positioner (skriv delta, "
                           "inte x) och varje punkt flyttas sedan till deras medelvärde",
    "is the stick correction's sign flipped (x1 += w1 diff d, x2 -= w2 diff d with d = x2 - x1)?":
        "är stångkorrigeringens tecken omvänt (x1 += w1 diff d, x2 -= w2 diff d med d = x2 - x1)?",
    "it did not drop: its points are on average {fall} m lower after {t} s (a dropped ragdoll falls well over "
    "0.1 m)": "den föll inte: dess punkter är i medel {fall} m lägre efter {t} s (en tappad trasdocka faller "
              "långt över 0,1 m)",
    "its joints stretched by up to {err} of their rest length ({last} at the end)":
        "dess leder töjdes upp till {err} av sin vilolängd ({last} vid slutet)",
    "the angle's g_j = -(g_i + g_k)), and the mean of the candidates needs the split masses K_i w_i":
        "vinkelns g_j = -(g_i + g_k)), och kandidaternas medelvärde behöver de delade massorna K_i w_i",
    "the default drop became unstable at frame {frame} (the guard stopped it): {why}":
        "standardfallet blev instabilt i bildruta {frame} (vakten stoppade det): {why}",
    "the default drop: {problems}": "standardfallet: {problems}",
    "the default drop: joints within {err} of their rest length, nothing inside a surface, angles within {angle} "
    "rad of their range": "standardfallet: lederna inom {err} av sin vilolängd, inget inne i en yta, vinklarna "
                          "inom {angle} rad från sitt intervall",
    "the dropped ragdoll fell {fall} m in {t} s, under a quarter of the {free} m it falls freely or to the ground: "
    "does verlet_step move the points?": "den tappade trasdockan föll {fall} m på {t} s, under en fjärdedel av de "
                                         "{free} m den faller fritt eller till marken: flyttar verlet_step punkterna?",
    "the dropped ragdoll's positions became NaN or infinite":
        "den tappade trasdockans positioner blev NaN eller oändliga",
    "the free rope's positions became NaN or infinite": "det fria repets positioner blev NaN eller oändliga",
    "the mirror-symmetric ragdoll fell {fall} m and stayed symmetric to {err} m for {t} s":
        "den spegelsymmetriska trasdockan föll {fall} m och förblev symmetrisk inom {err} m i {t} s",
    "the mirror-symmetric ragdoll lost its symmetry: a point ended {err} m from its mirror image within {t} s":
        "den spegelsymmetriska trasdockan förlorade sin symmetri: en punkt hamnade {err} m från sin spegelbild "
        "inom {t} s",
    "the other checks show which formula": "de andra kontrollerna visar vilken formel",
    "the sliding pair ends {depth} m inside the ground: the projection p += depth n must move it out along the "
    "outward normal": "det glidande paret slutar {depth} m inne i marken: projektionen p += depth n måste flytta "
                      "ut det längs den utåtriktade normalen",
    "the sliding pair stopped after {got} m, Coulomb's v²/(2 μ g) = {want} m":
        "det glidande paret stannade efter {got} m, Coulombs v²/(2 μ g) = {want} m",
    "the sliding pair's positions became NaN or infinite": "det glidande parets positioner blev NaN eller oändliga",
    "the stretched ragdoll's joints came back from {before} to {after} of their rest lengths":
        "den sträckta trasdockans leder kom tillbaka från {before} till {after} av sina vilolängder",
    "the stretched ragdoll's joints came back only from {before} to {after} of their rest lengths in 160 sweeps "
    "(the lesson's fall below 1/1000 of it): does each projection reach |d| = L* exactly?":
        "den sträckta trasdockans leder kom bara tillbaka från {before} till {after} av sina vilolängder på 160 "
        "svep (lektionens faller under 1/1000 av det): når varje projektion |d| = L* exakt?",
    "the stretched ragdoll's joints stretch further instead of coming back: their error grew from {before} to "
    "{after} of the rest length in one frame": "den sträckta trasdockans leder töjs längre i stället för att komma "
                                               "tillbaka: deras fel växte från {before} till {after} av vilolängden "
                                               "på en bildruta",
    "the thrown rope follows x0 + v0 t + a t²/2 to {err} m after {t} s":
        "det kastade repet följer x0 + v0 t + a t²/2 inom {err} m efter {t} s",
    "the tumbling ragdoll kept Σ m v to {drift} kg m/s over {t} s":
        "den tumlande trasdockan höll Σ m v inom {drift} kg m/s under {t} s",
    "the tumbling ragdoll's positions became NaN or infinite: it blew apart":
        "den tumlande trasdockans positioner blev NaN eller oändliga: den sprängdes",
    "the tumbling ragdoll's Σ m v drifted by {drift} kg m/s in {t} s of free flight: every projection must keep "
    "Σ m Δx = 0 (the stick's w1, -w2": "den tumlande trasdockans Σ m v drev {drift} kg m/s på {t} s fri flykt: "
                                      "varje projektion måste hålla Σ m Δx = 0 (stångens w1, -w2",
    "{name}: it matches the SEQUENTIAL update (Gauss–Seidel), off the parallel one by {err} m":
        "{name}: det stämmer med den SEKVENTIELLA uppdateringen (Gauss–Seidel), avviker från den parallella med "
        "{err} m",
    "{name}: matches (largest error {err} m)": "{name}: stämmer (största fel {err} m)",
}


def _velocity_factor():
    dt = preset_values("ragdoll").dt
    return (1.0 - 0.5 * dt) ** (1.0 / dt)


#: The lab's numeric questions (LAB.md), answered in the exercise file's ANSWERS.
QUESTIONS = [
    Question("slide_gravity_factor", "how many times too strong the slide's gravity is at the default dt, task 1",
             "hur många gånger för stark bildens tyngdkraft är vid standard-dt, uppgift 1", _slide_factor),
    Question("velocity_factor_per_second", "the factor on the velocity per second with damping = 0.5, task 1",
             "faktorn på hastigheten per sekund med damping = 0,5, uppgift 1", _velocity_factor,
             mistakes=((lambda: _velocity_factor() ** 2, "that is the energy's factor, not the velocity's",
                        "det är energins faktor, inte hastighetens"),)),
]


def checks():
    return [
        Check("verlet_step: x' = (2 - c)x - (1 - c)x* + a dt²", 1,
              _unit("verlet_step", ["x", "x_prev", "dt", "gravity", "damping"], [(2,)], VERLET_PATTERNS),
              exercises=["verlet_step"]),
        Check("stick_correction: Δx1 = w1 diff d, Δx2 = -w2 diff d", 1,
              _unit("stick_correction", ["x1", "x2", "w1", "w2", "d_min", "d_max"], [(2,), (2,)], STICK_PATTERNS),
              exercises=["stick_correction"]),
        Check("sticks_in_parallel: each point to the mean of its candidates", 1, check_sweep,
              exercises=["sticks_in_parallel"]),
        Check("angle_correction: Δx_p = -λ w_p g_p", 1,
              _unit("angle_correction", ["xi", "xj", "xk", "wi", "wj", "wk", "theta_min", "theta_max", "cone"],
                    [(2,), (2,), (2,)], ANGLE_PATTERNS), exercises=["angle_correction"]),
        Check("contact_response: projection and Coulomb friction", 1,
              _unit("contact_response", ["p", "p_prev", "normal", "depth", "friction"], [(2,)], CONTACT_PATTERNS),
              exercises=["contact_response"]),
        Check("scene: free fall follows the parabola", 1, check_free_fall, "scene", exercises=STEPPED),
        Check("scene: a stretched ragdoll comes back to its rest lengths", 1, check_restores, "scene", exercises=STEPPED),
        Check("scene: a tumbling ragdoll keeps Σ m v", 1, check_momentum, "scene", exercises=STEPPED),
        Check("scene: the mirror-symmetric ragdoll stays symmetric", 1, check_symmetry, "scene", exercises=STEPPED),
        Check("scene: friction stops a slide after v²/(2 μ g)", 1, check_friction, "scene", exercises=STEPPED),
        Check("scene: the default drop keeps its joints and stays out of the surfaces", 2, check_default_drop,
              "scene", exercises=STEPPED + ["angle_correction", "contact_response"]),
    ] + answer_checks(QUESTIONS)
