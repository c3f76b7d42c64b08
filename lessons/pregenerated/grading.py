"""The grader's checks for the pregenerated lab (see sandbox/grade.py and exercise.py).

Unit checks compare each function with the lesson's own on random inputs, degenerate ones included
(a vertex on a dent's centre or its rim, a zero weight, contact points on the dents' centres, times
on the keyframes); scene checks run the lesson with the student's functions installed and compare
with what the formulas promise: the rest shape, the targets, a local dent, the same dent from two
different crashes, a loop that repeats.
"""
import numpy as np

from sandbox.exercise import Check, Exercise, Question, answer_checks, case_seed, compare_function, preset_values
from sandbox.submission import load_with

from . import scene as lesson

# The lesson's own functions, kept before any submission is installed in their place.
REFERENCE = {name: getattr(lesson, name) for name in
             ("mask_falloff", "add_target", "nearest_dent", "wobble_keyframes")}

EXERCISES = [Exercise(name, "lessons.pregenerated.scene") for name in REFERENCE]
HALF = np.array([2.0, 0.9])  # the car's half extents


def _cases(n=64, seed=5):
    """Random arguments; the first rows are the degenerate ones."""
    rng = np.random.default_rng(case_seed(seed))
    radius = rng.uniform(0.1, 2.0, n)
    r = radius * rng.uniform(0.0, 1.5, n)
    r[0], r[1], r[2] = 0.0, radius[1], 1.01 * radius[2]        # the centre, the rim, just outside
    x, offset = rng.normal(0, 2, (n, 2)), rng.normal(0, 0.5, (n, 2))
    w = rng.uniform(0, 1, n)
    w[0], w[1] = 0.0, 1.0
    half = np.tile(HALF, (n, 1)) * rng.uniform(0.5, 2.0, (n, 1))
    p = half * rng.uniform(-1.2, 1.2, (n, 2))
    p[:4] = half[:4] * [[1, 0], [-1, 0], [0, 1], [0, -1]]        # on the four dents' centres
    period = rng.uniform(0.2, 3.0, n)
    frames = rng.integers(2, 9, n).astype(np.float64)
    t = rng.uniform(0, 10, n)
    t[0], t[1], t[2] = 0.0, period[1] * 2 / frames[1], period[2] * 7  # on keyframes
    return dict(r=r, radius=radius, x=x, offset=offset, w=w, p=p, half=half, t=t, period=period,
                frames=frames)


def _unit(name, arg_names, out_shapes):
    """The unit check of exercise ``name`` on the arguments ``arg_names`` of _cases()."""
    def run(sub):
        c = _cases()
        return compare_function(name, getattr(sub, name), REFERENCE[name], [c[a] for a in arg_names], out_shapes)
    return run


def _shape(scene, body=0):
    return scene.x_local.to_numpy()[body].astype(np.float64)


def check_blend(sub):
    """Zero weights give the rest shape, one weight of 1 its target, and two weights the sum of
    their offsets."""
    rest_scene = load_with("pregenerated", sub, speed=0.0)
    rest = rest_scene.rest.to_numpy()
    offsets = rest_scene.offsets.to_numpy()
    squash, bend = rest_scene.names.index("squash"), rest_scene.names.index("bend")
    if not np.array_equal(_shape(rest_scene), rest):
        return 0.0, "with every weight 0 the shape is not the rest shape: start the sum from x_rest, add w·δ"
    one = _shape(load_with("pregenerated", sub, speed=0.0, w_squash=1.0))
    if not np.allclose(one, rest + offsets[squash], rtol=0, atol=1e-12):
        return 0.0, f"w_squash = 1 is off the squash target by {np.abs(one - rest - offsets[squash]).max():.3g} m"
    both = _shape(load_with("pregenerated", sub, speed=0.0, w_squash=0.3, w_bend=0.5))
    want = rest + 0.3 * offsets[squash] + 0.5 * offsets[bend]
    if not np.allclose(both, want, rtol=0, atol=1e-12):
        return 0.0, f"w_squash = 0.3 with w_bend = 0.5 is off x_rest + Σ w δ by {np.abs(both - want).max():.3g} m"
    return 1.0, "the rest shape at w = 0, the target at w = 1, and Σ w δ in between"


def check_local_dent(sub):
    """The front dent moves the vertices within R of the front's centre by depth·m(r), inward, and
    leaves every other vertex exactly where it was."""
    depth, radius = 0.35, 0.9
    scene = load_with("pregenerated", sub, speed=0.0, w_dent_front=1.0, dent_depth=depth, dent_radius=radius)
    rest = scene.rest.to_numpy()
    r = np.linalg.norm(rest - [scene.half[0], 0.0], axis=1)
    inward = rest[:, 0] - _shape(scene)[:, 0]
    want = np.where(r < radius, depth * np.clip(1 - (r / radius) ** 2, 0, None) ** 2, 0.0)
    outside = r >= radius
    if np.any(inward[outside] != 0):
        return 0.0, f"{np.count_nonzero(inward[outside])} vertices beyond the dent's radius moved: the mask must be 0 there"
    if not np.allclose(inward, want, rtol=0, atol=1e-12):
        worst = int(np.argmax(np.abs(inward - want)))
        return 0.0, (f"the dent is the wrong shape: at r = {r[worst]:.3f} m it pushes in {inward[worst]:.4f} m, "
                     f"(1 - (r/R)²)² says {want[worst]:.4f} m")
    return 1.0, f"a local dent: {np.count_nonzero(~outside)} vertices pushed in, up to {inward.max():.3f} m; the rest fixed"


def check_hits(sub):
    """Each wall dents the side that meets it, and two different crashes (same_dent) the same dent."""
    names = ("dent_front", "dent_left", "dent_rear", "dent_right")
    for wall, dent in enumerate(names):
        scene = load_with("pregenerated", sub, speed=0.0)
        scene.slam(wall)
        weights = dict(zip(scene.names, scene.weight.to_numpy()[0]))
        hit = max(weights, key=weights.get)
        if weights[hit] == 0 or hit != dent:
            return 0.0, (f"a hit on wall {lesson.WALLS[wall]} (contact point {scene.contact.to_numpy()[0, wall].round(3).tolist()}) "
                         f"should dent {dent}, but dented {hit if weights[hit] > 0 else 'nothing'}")
    scene = load_with("pregenerated", sub, "same_dent")
    for _ in range(90):
        scene.step(checked=False)
    x = scene.x_local.to_numpy()
    if not np.array_equal(x[0], x[1]):
        return 0.0, "same_dent: the fast and the slow car end with different shapes"
    if dict(zip(scene.names, scene.weight.to_numpy()[0]))["dent_front"] != scene.p.damage_per_hit:
        return 0.0, "same_dent: the cars hit the front wall, but their front dents did not take the damage"
    return 1.0, "every wall dents its own side, and a fast head-on crash dents exactly like a slow angled one"


def check_wobble_loop(sub):
    """The jelly shows its keyframes at t = k T/F, their average halfway, and repeats every period."""
    scene = load_with("pregenerated", sub, "jelly", wobble_period=1.2, wobble_frames=4)
    rest, offsets = scene.rest.to_numpy(), scene.offsets.to_numpy()
    first = scene.names.index("wobble_0")
    none = np.zeros((1, 4), dtype=np.int32)

    def shape_at(t):
        scene.blend(t, none)
        return _shape(scene)

    for f in range(4):
        if not np.allclose(shape_at(0.3 * f), rest + offsets[first + f], rtol=0, atol=1e-12):
            return 0.0, f"at t = {0.3 * f:.1f} s the jelly should be keyframe {f} exactly"
    if not np.allclose(shape_at(1.05), rest + 0.5 * (offsets[first + 3] + offsets[first]), rtol=0, atol=1e-12):
        return 0.0, "halfway from the last keyframe to the first (t = 1.05 s) the jelly should be their average: b = (a + 1) mod F"
    if not np.allclose(shape_at(0.37 + 6.0), shape_at(0.37), rtol=0, atol=1e-12):
        return 0.0, "the wobble does not repeat after 5 periods: take the fraction t/T - floor(t/T)"
    return 1.0, "keyframes on time, linear in between, and a loop that repeats"



#: The feedback in Swedish (sandbox grade --lang sv): each English phrase of the checks below with
#: its translation, placeholders as in sandbox/feedback.py.
SWEDISH = {
    "with every weight 0 the shape is not the rest shape: start the sum from x_rest, add w·δ":
        "med alla vikter 0 är formen inte viloformen: börja summan från x_rest och lägg till w·δ",
    "w_squash = 1 is off the squash target by {err} m": "w_squash = 1 avviker från hoptryckningsmålet med {err} m",
    "w_squash = 0.3 with w_bend = 0.5 is off x_rest + Σ w δ by {err} m":
        "w_squash = 0.3 med w_bend = 0.5 avviker från x_rest + Σ w δ med {err} m",
    "the rest shape at w = 0, the target at w = 1, and Σ w δ in between":
        "viloformen vid w = 0, målet vid w = 1 och Σ w δ däremellan",
    "{n} vertices beyond the dent's radius moved: the mask must be 0 there":
        "{n} hörn utanför bucklans radie flyttades: masken måste vara 0 där",
    "the dent is the wrong shape: at r = {r} m it pushes in {got} m, (1 - (r/R)²)² says {want} m":
        "bucklan har fel form: vid r = {r} m trycker den in {got} m, (1 - (r/R)²)² säger {want} m",
    "a local dent: {n} vertices pushed in, up to {depth} m": "en lokal buckla: {n} hörn intryckta, upp till {depth} m",
    "the rest fixed": "resten stilla",
    "a hit on wall {wall} (contact point {point}) should dent {dent}, but dented {hit}":
        "en träff på vägg {wall} (kontaktpunkt {point}) ska buckla {dent}, men bucklade {hit}",
    "nothing": "ingenting",
    "same_dent: the fast and the slow car end with different shapes":
        "same_dent: den snabba och den långsamma bilen slutar med olika former",
    "same_dent: the cars hit the front wall, but their front dents did not take the damage":
        "same_dent: bilarna träffar frontväggen, men deras främre bucklor tog inte skadan",
    "every wall dents its own side, and a fast head-on crash dents exactly like a slow angled one":
        "varje vägg bucklar sin egen sida, och en snabb frontalkrock bucklar precis som en långsam sned",
    "at t = {t} s the jelly should be keyframe {frame} exactly":
        "vid t = {t} s ska geléen vara exakt nyckelbild {frame}",
    "halfway from the last keyframe to the first (t = 1.05 s) the jelly should be their average: b = (a + 1) mod F":
        "halvvägs från den sista nyckelbilden till den första (t = 1,05 s) ska geléen vara deras medelvärde: "
        "b = (a + 1) mod F",
    "the wobble does not repeat after 5 periods: take the fraction t/T - floor(t/T)":
        "vickningen upprepas inte efter 5 perioder: ta bråkdelen t/T - floor(t/T)",
    "keyframes on time, linear in between, and a loop that repeats":
        "nyckelbilder i tid, linjärt däremellan, och en slinga som upprepas",
}


#: The lab's numeric questions (LAB.md), answered in the exercise file's ANSWERS.
QUESTIONS = [
    Question("dent_depth", "the front dent's depth at its centre, task 1 (m)",
             "den främre bucklans djup i dess mitt, uppgift 1 (m)", lambda: preset_values("pregenerated").dent_depth,
             unit="m"),
]


def checks():
    return [
        Check("mask_falloff: m = (1 - (r/R)²)²", 1, _unit("mask_falloff", ["r", "radius"], [()]),
              exercises=["mask_falloff"]),
        Check("add_target: x + w δ", 1, _unit("add_target", ["x", "offset", "w"], [(2,)]),
              exercises=["add_target"]),
        Check("nearest_dent: argmin |p - c_s|", 1, _unit("nearest_dent", ["p", "half"], [()]),
              exercises=["nearest_dent"]),
        Check("wobble_keyframes: (a, b, f)", 1, _unit("wobble_keyframes", ["t", "period", "frames"], [(), (), ()]),
              exercises=["wobble_keyframes"]),
        Check("scene: the blend gives the rest shape and the targets", 1, check_blend, "scene"),
        Check("scene: a dent stays local", 1, check_local_dent, "scene"),
        Check("scene: hits dent the side they hit; same_dent", 2, check_hits, "scene"),
        Check("scene: the wobble is a keyframed loop", 1, check_wobble_loop, "scene"),
    ] + answer_checks(QUESTIONS)
