"""The grader's checks for the shape_matching lab (see sandbox/grade.py and exercise.py).

Unit checks compare each function with the lesson's own on random inputs, degenerate ones included
(a one-point cluster, coincident and collinear points, a mass ratio of 10⁶, points shared by
several clusters; A_pq = 0, of rank one or mirrored; T = 0, α = 0 and 1, dt from 10⁻⁴ to 1 s).
Scene checks run the lesson with all the student's functions installed: one step from rest goes
exactly the fraction α of the way to the goals; free bodies keep their linear and angular
momentum; a mirrored body turns back with R a rotation throughout; the squashed box recovers.
"""
import numpy as np
import taichi as ti

from sandbox.exercise import (Check, Exercise, Question, advance, answer_checks, case_seed, compare,
                              map_function, preset_values)
from sandbox.submission import load_with
from sandbox.tape import observe

from . import matching as lesson

# The lesson's own functions, kept before any submission is installed in their place.
REFERENCE = {name: getattr(lesson, name) for name in
             ("centre_of_mass", "moment_matrix", "optimal_rotation", "goal_position", "goal_pull_velocity")}

EXERCISES = [Exercise(name, "lessons.shape_matching.matching") for name in REFERENCE]

#: No gravity, boundaries, contacts or damping: the shape-matching update alone.
FREE = dict(gravity=0.0, ground=False, walls=False, collisions=False, damping=0.0, body_size=0.3,
            preserve_area=False)


def _rotation(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


# -- clusters: centre_of_mass and moment_matrix ----------------------------------------------------
def _clusters(seed=3):
    """Random clusters over a shared cloud of points; the first ones are the degenerate cases."""
    rng = np.random.default_rng(case_seed(seed))
    n = 120
    x = rng.uniform(-2.0, 2.0, (n, 2))
    x0 = rng.uniform(-1.0, 1.0, (n, 2))
    m = 10 ** rng.uniform(-2, 1, n)
    groups = [[0],                                  # one point
              list(range(1, 6)),                    # coincident points
              list(range(6, 12)),                   # collinear points
              list(range(12, 16)),                  # a mass ratio of 10⁶
              list(range(16, 26))]                  # mirrored: det A_pq < 0
    x[1:6] = x[1]
    x[6:12] = x[6] + np.outer(rng.uniform(-1, 1, 6), [0.6, -0.8])
    m[12] *= 1e6
    x[16:26] = x0[16:26] * [-1.0, 1.0] @ _rotation(0.7).T + [3.0, -1.0]
    x[0] = [1e3, -1e3]
    while len(groups) < 40:                         # overlapping clusters: shares up to 5 or so
        groups.append(list(rng.choice(np.arange(26, n), rng.integers(3, 15), replace=False)))
    members = np.concatenate(groups)
    shares = np.bincount(members, minlength=n)
    shares[shares == 0] = 1
    first = np.concatenate([[0], np.cumsum([len(g) for g in groups])[:-1]])
    count = np.array([len(g) for g in groups])
    return dict(x=x, x0=x0, m=m, shares=shares, members=members, first=first, count=count, groups=groups)


def _field(builder, values, dtype=float):
    """A field holding ``values`` (one value or vector per row), placed by ``builder``; filled by
    :func:`_fill` once the builder's tree is finalized."""
    values = np.asarray(values)
    f = ti.field(dtype) if values.ndim == 1 else ti.Vector.field(values.shape[1], dtype)
    builder.dense(ti.i, len(values)).place(f)
    return f, values


def _fill(field, values):
    field.from_numpy(values.astype(np.int32 if field.dtype == ti.i32 else np.float64 if _f64() else np.float32))
    return field


def _f64():
    return ti.lang.impl.current_cfg().default_fp == ti.f64


def _per_cluster(func, d, out_shape, centres=None):
    """Evaluate a cluster function (centre_of_mass or moment_matrix) on every cluster of ``d``;
    ``centres`` = (x_cm, rest_cm) per cluster for moment_matrix. The fields live in an SNode tree
    of their own, destroyed afterwards (a process has room for a few hundred trees)."""
    nc = len(d["first"])
    with_centres = centres is not None
    builder = ti.FieldsBuilder()
    made = [_field(builder, d["first"], ti.i32), _field(builder, d["count"], ti.i32),
            _field(builder, d["members"], ti.i32), _field(builder, d["shares"], ti.i32),
            _field(builder, d["m"]), _field(builder, d["x"]), _field(builder, d["x0"])]
    if with_centres:
        made += [_field(builder, centres[0]), _field(builder, centres[1])]
    out = ti.Vector.field(2, float) if out_shape == (2,) else ti.Matrix.field(2, 2, float)
    builder.dense(ti.i, nc).place(out)
    tree = builder.finalize()
    try:
        fields = [_fill(f, values) for f, values in made]
        first, count, members, shares, m, x, x0 = fields[:7]
        x_cm, rest_cm = (fields[7], fields[8]) if with_centres else (x, x0)

        @ti.kernel
        def evaluate():
            for c in range(nc):
                if ti.static(with_centres):
                    out[c] = func(first[c], count[c], members, m, shares, x, x_cm[c], x0, rest_cm[c])
                else:
                    out[c] = func(first[c], count[c], members, m, shares, x)

        evaluate()
        return out.to_numpy().astype(np.float64)
    finally:
        tree.destroy()


def _weighted(d, values, weights):
    return np.array([weights[g] @ values[g] / weights[g].sum() for g in d["groups"]])


def check_centre_of_mass(sub):
    d = _clusters()
    got = observe("centre_of_mass", lambda: _per_cluster(sub.centre_of_mass, d, (2,)), shape=(len(d["first"]), 2))
    want = _per_cluster(REFERENCE["centre_of_mass"], d, (2,))
    w = d["m"] / d["shares"]
    return compare("centre_of_mass x_cm", got, want, mistakes=[
        (_weighted(d, d["x"], np.ones_like(w)), "the masses are left out: x_cm = Σ w x / Σ w with w = m / shares, "
         "not the plain mean (the cluster with a mass ratio of 10⁶ shows it)"),
        (_weighted(d, d["x"], d["m"]), "a point shared by n clusters weighs its full mass in each: w = m / n, "
         "n = shares[i]"),
        (np.array([w[g] @ d["x"][g] for g in d["groups"]]), "x_cm is Σ w x: divide by Σ w"),
        (np.array([d["x"][g].sum(axis=0) for g in d["groups"]]), "x_cm is Σ x: weigh by w and divide by Σ w")])


def check_moment_matrix(sub):
    d = _clusters(4)
    w = d["m"] / d["shares"]
    centres = (_weighted(d, d["x"], w), _weighted(d, d["x0"], w))
    got = observe("moment_matrix", lambda: _per_cluster(sub.moment_matrix, d, (2, 2), centres),
                  shape=(len(d["first"]), 2, 2))
    want = _per_cluster(REFERENCE["moment_matrix"], d, (2, 2), centres)
    # Offsets per membership (a point has one offset in each of its clusters).
    rows = np.repeat(np.arange(len(d["groups"])), d["count"])
    pts = d["members"]
    p = d["x"][pts] - centres[0][rows]
    q = d["x0"][pts] - centres[1][rows]
    groups = np.split(np.arange(len(pts)), np.cumsum(d["count"])[:-1])
    def summed(a, b, weights):
        return np.array([np.einsum("i,ij,ik->jk", weights[g], a[g], b[g]) for g in groups])
    wk = w[pts]
    return compare("moment_matrix A_pq", got, want, mistakes=[
        (want.transpose(0, 2, 1), "A_pq is transposed: Σ w q pᵀ instead of Σ w p qᵀ, so R turns the wrong way"),
        (summed(p, q, np.ones_like(wk)), "the weights are left out: A_pq = Σ w p qᵀ with w = m / shares"),
        (summed(p, q, d["m"][pts]), "a point shared by n clusters weighs its full mass in each: w = m / n"),
        (summed(d["x"][pts], d["x0"][pts], wk), "the offsets are not taken from the centres: p = x − x_cm, "
         "q = x0 − rest_cm"),
        (summed(p, d["x0"][pts], wk), "q is not taken from the rest centre: q = x0 − rest_cm")])


# -- optimal_rotation ------------------------------------------------------------------------------
def _moment_matrices(n=64, seed=5):
    rng = np.random.default_rng(case_seed(seed))
    a = rng.standard_normal((n, 2, 2))
    a[0] = 0.0                                               # every point on one spot
    a[1] = np.outer([1.0, 2.0], [-0.5, 0.3])                 # rank one: points on a line
    a[2] = np.diag([-1.0, 1.0])                              # mirrored square: A00 + A11 = 0 = A10 − A01
    a[3] = _rotation(0.9) @ np.diag([2.0, -0.5])             # mirrored
    a[4] = 1e8 * _rotation(-2.5)                             # a large rotation
    a[5] = 1e-8 * _rotation(3.0) @ np.diag([1.0, 3.0])       # a tiny one
    a[6] = -np.eye(2)                                        # turned by π
    a[7] = np.eye(2)
    a[8:24, :, 0] *= -1.0                                    # flips the sign of det: more mirrored ones
    for k in range(24, 32):                                  # rank one, random
        a[k] = np.outer(rng.standard_normal(2), rng.standard_normal(2))
    return a


def check_optimal_rotation(sub):
    a = _moment_matrices()
    got, = map_function(sub.optimal_rotation, [a], [(2, 2)])
    want, = map_function(REFERENCE["optimal_rotation"], [a], [(2, 2)])
    if np.all(np.isfinite(got)):
        det = np.linalg.det(got)
        mirrored = np.flatnonzero((det < 0) & (np.linalg.det(a) < 0))
        if len(mirrored):
            return 0.0, (f"optimal_rotation: R has det −1 for {len(mirrored)} of the "
                         f"{int((np.linalg.det(a) < 0).sum())} mirrored A_pq (det A_pq < 0): R is a "
                         "reflection there, and the body flips inside out. Use the rotation that maximises "
                         "tr(Rᵀ A_pq): (c, s) ∝ (A00 + A11, A10 − A01)")
    elif not np.all(np.isfinite(got[0])):
        return 0.0, ("optimal_rotation: NaN for A_pq = 0 (every point of the cluster on one spot): "
                     "(c, s) = (0, 0) cannot be normalised; return the identity there")
    score, text = compare("optimal_rotation R", got, want, mistakes=[
        (want.transpose(0, 2, 1), "R turns the wrong way (you have Rᵀ): s = A10 − A01"),
        (-want, "R is turned by π: c = A00 + A11, s = A10 − A01, not their negatives")])
    if score == 1:
        orth = np.abs(np.einsum("nki,nkj->nij", got, got) - np.eye(2)).max()
        if orth > 1e-9 or np.abs(np.linalg.det(got) - 1).max() > 1e-9:
            return 0.0, "R is not a rotation (RᵀR = I and det R = 1)"
    return score, text


# -- goal_position and goal_pull_velocity ---------------------------------------------------------
def check_goal_position(sub):
    rng = np.random.default_rng(case_seed(6))
    n = 64
    t, q, x_cm = rng.standard_normal((n, 2, 2)), rng.standard_normal((n, 2)), rng.uniform(-5, 5, (n, 2))
    t[0] = 0.0                                               # a collapsed goal: every goal at x_cm
    q[1] = 0.0                                               # the point at the centre
    t[2] = _rotation(1.1)
    got, = map_function(sub.goal_position, [t, q, x_cm], [(2,)])
    want, = map_function(REFERENCE["goal_position"], [t, q, x_cm], [(2,)])
    tq = np.einsum("nij,nj->ni", t, q)
    return compare("goal_position g", got, want, mistakes=[
        (tq, "g = T q lacks the centre of mass: the goals sit around the origin, not on the body; g = T q + x_cm"),
        (np.einsum("nji,nj->ni", t, q) + x_cm, "T is transposed: g = T q + x_cm (rows of T times q)"),
        (tq - x_cm, "the centre of mass is subtracted: g = T q + x_cm"),
        (q + x_cm, "T is left out: the goal is the rest shape matched by T, g = T q + x_cm")])


def check_goal_pull_velocity(sub):
    rng = np.random.default_rng(case_seed(7))
    n = 64
    v, x, g = rng.standard_normal((n, 2)), rng.standard_normal((n, 2)), rng.standard_normal((n, 2))
    alpha = rng.uniform(0, 1, n)
    dt = 10 ** rng.uniform(-4, 0, n)
    gravity = rng.uniform(0, 20, n)
    alpha[:2] = 0.0, 1.0
    dt[2:4] = 1e-4, 1.0
    gravity[4] = 0.0
    g[5] = x[5]                                              # at its goal
    got, = map_function(sub.goal_pull_velocity, [v, x, g, alpha, dt, gravity], [(2,)])
    want, = map_function(REFERENCE["goal_pull_velocity"], [v, x, g, alpha, dt, gravity], [(2,)])
    pull = alpha[:, None] * (g - x)
    fall = dt[:, None] * np.stack([np.zeros(n), -gravity], axis=1)
    return compare("goal_pull_velocity v'", got, want, mistakes=[
        (v + pull + fall, "the pull is not divided by dt: v' = v + α (g − x)/dt + dt g"),
        (v + pull * dt[:, None] + fall, "the pull is multiplied by dt where it is divided: "
         "v' = v + α (g − x)/dt + dt g"),
        (v + pull / dt[:, None] ** 2 + fall, "the pull is divided by dt²: v' = v + α (g − x)/dt + dt g"),
        (v - pull / dt[:, None] + fall, "the pull points away from the goal: g − x, not x − g"),
        (v + pull / dt[:, None] - fall, "gravity points up: dt (0, −gravity)"),
        (v + pull / dt[:, None], "gravity is missing: + dt (0, −gravity)"),
        (pull / dt[:, None] + fall, "the old velocity v is dropped: v' = v + …")])


# -- scene checks --------------------------------------------------------------------------------
def _bodies(scene, x):
    ends = np.append(scene.body_first[1:], len(x))
    return [slice(a, e) for a, e in zip(scene.body_first, ends)]


def _deformed(scene, rng, amount=0.3):
    """Each body rotated, moved and deformed by a random linear map plus noise."""
    rest = scene.x0.to_numpy().astype(np.float64)
    out = np.empty_like(rest)
    for b in _bodies(scene, rest):
        m = np.eye(2) + amount * rng.standard_normal((2, 2))
        out[b] = rest[b] @ m.T @ _rotation(rng.uniform(0, 2 * np.pi)).T + rng.uniform(-1, 1, 2) \
            + 0.03 * rng.standard_normal(rest[b].shape)
    return out


def _rigid_goals(scene, x):
    """The rigid goals R q + x_cm of every body (one cluster, equal masses), in NumPy, and every
    point's x_cm."""
    rest = scene.x0.to_numpy().astype(np.float64)
    g, x_cm = np.empty_like(x), np.empty_like(x)
    for b in _bodies(scene, x):
        p, q = x[b] - x[b].mean(axis=0), rest[b] - rest[b].mean(axis=0)
        a = p.T @ q
        c, s = a[0, 0] + a[1, 1], a[1, 0] - a[0, 1]
        r = np.array([[c, -s], [s, c]]) / np.hypot(c, s)
        x_cm[b] = x[b].mean(axis=0)
        g[b] = q @ r.T + x_cm[b]
    return g, x_cm


def check_one_step(sub):
    """Rigid goals, from rest, one substep: every point moves exactly α (g − x), g = R q + x_cm."""
    scene = load_with("shape_matching", sub, mode="rigid", alpha=0.5, substeps=1, **FREE)
    x = _deformed(scene, np.random.default_rng(case_seed(8)))
    scene.set_state(x)
    advance(scene)
    moved = scene.state()["x"].astype(np.float64) - x
    g, x_cm = _rigid_goals(scene, x)
    alpha, dt = scene.p.alpha, scene.p.dt
    want = alpha * (g - x)
    if not np.all(np.isfinite(moved)):
        return 0.0, "the points' positions became NaN after one step"
    err = np.abs(moved - want).max() / np.abs(want).max()
    if err < 1e-9:
        return 1.0, f"one step from rest moves every point α (g − x) (largest error {err:.1e} of the step)"
    towards_origin = alpha * (g - x_cm - x)
    if np.abs(moved - towards_origin).max() < 1e-9 * np.abs(towards_origin).max():
        return 0.0, ("one step from rest pulls every point towards the rest shape placed at the origin (0, 0), "
                     "not on the body — the goal lacks the centre of mass, g = R q + x_cm")
    ratio = float(np.sum(moved * want) / np.sum(want * want))
    said = f"one step from rest should move every point α (g − x), but it moved {ratio:.3g}× that on average"
    if abs(ratio - dt) < 1e-3 * dt:
        return 0.0, (f"{said} = dt: the points barely move, the bodies are dt = 1/{1 / dt:.0f} × too soft — "
                     "is the pull v += α (g − x) not divided by dt?")
    if abs(ratio - dt * dt) < 1e-3 * dt * dt:
        return 0.0, f"{said} = dt²: the pull is multiplied by dt where it must be divided, v += α (g − x)/dt"
    return 0.0, (f"{said} (the steps are {100 * err:.3g} % off): the goals are not R q + x_cm — check "
                 "x_cm, A_pq (p qᵀ, not q pᵀ) and R")


def check_momentum(sub):
    """Free bodies, deformed and thrown (linear, β = 0.5, damped towards rigid motion): the pull
    and the damping keep the linear and the angular momentum, to round-off, over 50 steps."""
    scene = load_with("shape_matching", sub, mode="linear", beta=0.5, substeps=10, **dict(FREE, damping=5.0))
    rng = np.random.default_rng(case_seed(9))
    scene.set_state(_deformed(scene, rng), rng.standard_normal((scene.n_points, 2)))
    before = scene.metrics()
    problems = []
    for _ in range(5):
        after = advance(scene)
    for name, what in (("momentum.x", "linear momentum (x)"), ("momentum.y", "linear momentum (y)"),
                       ("angular_momentum", "angular momentum")):
        drift = abs(after[name] - before[name])
        if not np.isfinite(drift) or drift > 1e-10 * max(1.0, abs(before[name])):
            problems.append(f"{what} changed from {before[name]:.6g} to {after[name]:.6g}")
    if not problems:
        return 1.0, "linear and angular momentum kept to round-off over 50 steps"
    if any("linear" in p for p in problems):
        hint = ("the pull pushes the bodies as a whole: Σ w (g − x) ≠ 0 — the goals must be centred on the "
                "body (g = T q + x_cm, with x_cm the same weighted mean as A_pq's)")
    else:
        hint = ("the pull turns the bodies as a whole: R does not rotate the rest shape onto the points "
                "(A_pq transposed? the sign of s?)")
    listed = "; ".join(problems)
    return 0.0, f"{listed} in 50 steps of free flight: {hint}"


def check_mirrored(sub):
    """Every body mirrored (det A_pq < 0): R stays a rotation every frame, and the bodies turn
    back to their rest shapes within 2 %."""
    scene = load_with("shape_matching", sub, mode="rigid", alpha=0.5, substeps=10, **dict(FREE, damping=5.0))
    rest = scene.x0.to_numpy().astype(np.float64)
    x = np.empty_like(rest)
    for k, b in enumerate(_bodies(scene, rest)):
        x[b] = rest[b] * [-1.0, 1.0] @ _rotation(0.4 * k).T + [k, 0.0]
    scene.set_state(x)
    worst = 0.0
    for frame in range(60):
        m = advance(scene)
        if not np.isfinite(m["shape.rest_rms_error"]):
            return 0.0, f"NaN at frame {frame + 1}"
        worst = max(worst, m["rotation.max_error"])
    r = scene.rotations()
    if worst > 1e-9:
        flipped = int((np.linalg.det(r) < 0).sum())
        return 0.0, (f"R has det −1 ({flipped} of {len(r)} bodies at the end; |RᵀR − I|, |det R − 1| up to "
                     f"{worst:.3g}): the body flips inside out — a mirrored body is matched by a reflection "
                     "and stays mirrored; R must be a proper rotation")
    error = m["shape.rest_rms_error"]
    if error > 0.02:
        return 0.0, f"the mirrored bodies are still {100 * error:.3g} % (RMS) off their rest shapes after 2 s"
    return 1.0, f"R a rotation every frame; 2 s after a mirrored start the bodies are {100 * error:.2g} % off"


def check_squash(sub):
    """The squash preset: pressed to 40 % of its height, held, released; a second after the plate
    has gone the box is within 1 % RMS of its rest shape."""
    scene = load_with("shape_matching", sub, "squash")
    errors = []
    for frame in range(150):
        m = advance(scene)
        if not np.isfinite(m["shape.rest_rms_error"]):
            return 0.0, f"NaN at frame {frame + 1}"
        errors.append((m["time"], m["shape.rest_rms_error"]))
    times, errors = np.array(errors).T
    settled = errors[times > 4.0].max()
    if settled < 0.01:
        return 1.0, f"squashed to {100 * errors.max():.0f} % and back to {100 * settled:.2g} % of its rest shape"
    if errors[times < 0.5].max() > 0.3:
        return 0.0, (f"the box slumps before the plate reaches it ({100 * errors[times < 0.5].max():.0f} % off "
                     f"its rest shape) and stays {100 * settled:.3g} % off: the pull does not hold it in shape "
                     "under gravity — is it divided by dt, and do the goals sit on the body (g = T q + x_cm)?")
    return 0.0, f"the box does not recover: {100 * settled:.3g} % (RMS) off its rest shape 2.5 s after release"



def _point_stiffness():
    p = preset_values("shape_matching")
    return p.alpha * p.mass / p.dt ** 2


#: The feedback in Swedish (sandbox grade --lang sv): each English phrase of the checks below with
#: its translation, placeholders as in sandbox/feedback.py.
SWEDISH = {
    "2 s after a mirrored start the bodies are {err} % off": "2 s efter en speglad start avviker kropparna {err} %",
    "NaN at frame {frame}": "NaN i bildruta {frame}",
    "R a rotation every frame": "R en rotation i varje bildruta",
    "R has det −1 ({n} of {total} bodies at the end": "R har det −1 ({n} av {total} kroppar vid slutet",
    "R is not a rotation (RᵀR = I and det R = 1)": "R är ingen rotation (RᵀR = I och det R = 1)",
    "R must be a proper rotation": "R måste vara en äkta rotation",
    "a mirrored body is matched by a reflection and stays mirrored":
        "en speglad kropp anpassas med en spegling och förblir speglad",
    "check x_cm, A_pq (p qᵀ, not q pᵀ) and R": "kontrollera x_cm, A_pq (p qᵀ, inte q pᵀ) och R",
    "{problems} in 50 steps of free flight: {hint}": "{problems} under 50 steg fri flykt: {hint}",
    "{what} changed from {before} to {after}": "{what} ändrades från {before} till {after}",
    "linear momentum (x)": "rörelsemängd (x)",
    "linear momentum (y)": "rörelsemängd (y)",
    "angular momentum": "rörelsemängdsmoment",
    "is it divided by dt, and do the goals sit on the body (g = T q + x_cm)?":
        "divideras den med dt, och sitter målen på kroppen (g = T q + x_cm)?",
    "is the pull v += α (g − x) not divided by dt?": "divideras inte dragningen v += α (g − x) med dt?",
    "linear and angular momentum kept to round-off over 50 steps":
        "rörelsemängd och rörelsemängdsmoment bevarade till avrundningsfel under 50 steg",
    "one step from rest moves every point α (g − x) (largest error {err} of the step)":
        "ett steg från vila flyttar varje punkt α (g − x) (största fel {err} av steget)",
    "one step from rest pulls every point towards the rest shape placed at the origin (0, 0), not on the body":
        "ett steg från vila drar varje punkt mot viloformen placerad i origo (0, 0), inte på kroppen",
    "one step from rest should move every point α (g − x), but it moved {ratio}× that on average":
        "ett steg från vila ska flytta varje punkt α (g − x), men det flyttade i medel {ratio}× så mycket",
    "optimal_rotation: NaN for A_pq = 0 (every point of the cluster on one spot): (c, s) = (0, 0) cannot be "
    "normalised": "optimal_rotation: NaN för A_pq = 0 (klustrets alla punkter på ett ställe): (c, s) = (0, 0) "
                  "kan inte normeras",
    "optimal_rotation: R has det −1 for {n} of the {total} mirrored A_pq (det A_pq < 0): R is a reflection there, "
    "and the body flips inside out. Use the rotation that maximises tr(Rᵀ A_pq): (c, s) ∝ (A00 + A11, A10 − A01)":
        "optimal_rotation: R har det −1 för {n} av de {total} speglade A_pq (det A_pq < 0): R är en spegling där, "
        "och kroppen vänds ut och in. Använd rotationen som maximerar tr(Rᵀ A_pq): (c, s) ∝ (A00 + A11, A10 − A01)",
    "return the identity there": "returnera identiteten där",
    "squashed to {low} % and back to {back} % of its rest shape":
        "hoptryckt till {low} % och tillbaka till {back} % av sin viloform",
    "the box does not recover: {err} % (RMS) off its rest shape 2.5 s after release":
        "lådan återhämtar sig inte: {err} % (RMS) från sin viloform 2,5 s efter släppet",
    "the box slumps before the plate reaches it ({err} % off its rest shape) and stays {end} % off: the pull does "
    "not hold it in shape under gravity": "lådan sjunker ihop innan plattan når den ({err} % från sin viloform) och "
                                          "förblir {end} % fel: dragningen håller inte formen under tyngdkraften",
    "the goal lacks the centre of mass, g = R q + x_cm": "målet saknar masscentrum, g = R q + x_cm",
    "the goals must be centred on the body (g = T q + x_cm, with x_cm the same weighted mean as A_pq's)":
        "målen måste vara centrerade på kroppen (g = T q + x_cm, med x_cm samma viktade medelvärde som i A_pq)",
    "the mirrored bodies are still {err} % (RMS) off their rest shapes after 2 s":
        "de speglade kropparna avviker fortfarande {err} % (RMS) från sina viloformer efter 2 s",
    "the points' positions became NaN after one step": "punkternas positioner blev NaN efter ett steg",
    "the pull pushes the bodies as a whole: Σ w (g − x) ≠ 0":
        "dragningen knuffar kropparna som helhet: Σ w (g − x) ≠ 0",
    "the pull turns the bodies as a whole: R does not rotate the rest shape onto the points (A_pq transposed? the "
    "sign of s?)": "dragningen vrider kropparna som helhet: R roterar inte viloformen till punkterna (A_pq "
                   "transponerad? tecknet på s?)",
    "{said} (the steps are {err} % off): the goals are not R q + x_cm":
        "{said} (stegen avviker {err} %): målen är inte R q + x_cm",
    "{said} = dt: the points barely move, the bodies are dt = 1/{n} × too soft":
        "{said} = dt: punkterna rör sig knappt, kropparna är dt = 1/{n} × för mjuka",
    "{said} = dt²: the pull is multiplied by dt where it must be divided, v += α (g − x)/dt":
        "{said} = dt²: dragningen multipliceras med dt där den måste divideras, v += α (g − x)/dt",
    "|RᵀR − I|, |det R − 1| up to {worst}): the body flips inside out":
        "|RᵀR − I|, |det R − 1| upp till {worst}): kroppen vänds ut och in",
}


def _largest_stable_alpha():
    """The largest α for which the pull's map e' = (1 − α) e + u, u' = u − α e keeps its
    eigenvalues on the unit circle: bisected on the map itself."""
    def on_circle(alpha):
        return np.abs(np.linalg.eigvals(np.array([[1 - alpha, 1.0], [-alpha, 1.0]]))).max() <= 1 + 1e-12
    low, high = 0.0, 10.0
    for _ in range(60):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if on_circle(mid) else (low, mid)
    return low


#: The lab's numeric questions (LAB.md), answered in the exercise file's ANSWERS.
QUESTIONS = [
    Question("largest_alpha", "the largest α with the pull's eigenvalues on the unit circle, task 5",
             "det största α med dragningens egenvärden på enhetscirkeln, uppgift 5", _largest_stable_alpha),
    Question("point_stiffness", "a point's stiffness α m / dt² in the default scene, task 5 (N/m)",
             "en punkts styvhet α m / dt² i standardscenen, uppgift 5 (N/m)", _point_stiffness, unit="N/m",
             mistakes=((lambda: _point_stiffness() * preset_values("shape_matching").dt,
                        "that is α m / dt: the pull α (g − x)/dt is a velocity, so its force per metre has dt twice",
                        "det är α m / dt: dragningen α (g − x)/dt är en hastighet, så dess kraft per meter har dt "
                        "två gånger"),)),
]


def checks():
    return [
        Check("centre_of_mass: x_cm = Σ w x / Σ w, w = m / shares", 1, check_centre_of_mass,
              exercises=["centre_of_mass"]),
        Check("moment_matrix: A_pq = Σ w p qᵀ", 1, check_moment_matrix, exercises=["moment_matrix"]),
        Check("optimal_rotation: R of A_pq, always a rotation", 2, check_optimal_rotation,
              exercises=["optimal_rotation"]),
        Check("goal_position: g = T q + x_cm", 1, check_goal_position, exercises=["goal_position"]),
        Check("goal_pull_velocity: v' = v + α (g − x)/dt + dt g", 1, check_goal_pull_velocity,
              exercises=["goal_pull_velocity"]),
        Check("scene: one step from rest goes α of the way to the goals", 2, check_one_step, "scene"),
        Check("scene: free bodies keep their momentum", 1, check_momentum, "scene"),
        Check("scene: a mirrored body turns back, R a rotation", 2, check_mirrored, "scene"),
        Check("scene: squash: the box recovers within 1 %", 2, check_squash, "scene"),
    ] + answer_checks(QUESTIONS)
