"""The grader's checks for the particles lab (see sandbox/grade.py and exercise.py).

Unit checks compare each function with the lesson's own on random inputs, degenerate ones
included (zero velocity, no gravity, no drag, a tiny dt); scene checks run the lesson with the
student's functions installed and compare with the analytic projectile.
"""
import numpy as np

from sandbox.exercise import Check, Exercise, Question, answer_checks, case_seed, compare_function, preset_values
from sandbox.submission import load_with

from . import scene as lesson
from .study import analytic_position

# The lesson's own functions, kept before any submission is installed in their place.
REFERENCE = {name: getattr(lesson, name) for name in
             ("acceleration", "explicit_euler_step", "symplectic_euler_step", "verlet_step")}

EXERCISES = [Exercise(name, "lessons.particles.scene") for name in REFERENCE]


def _cases(n=64, seed=1):
    """Random states and parameters; the first rows are the degenerate ones."""
    rng = np.random.default_rng(case_seed(seed))
    x = rng.normal(0, 2, (n, 2))
    x_prev = x - rng.normal(0, 0.05, (n, 2))
    v = rng.normal(0, 5, (n, 2))
    dt = rng.uniform(1e-4, 0.05, n)
    gravity = rng.uniform(0, 20, n)
    damping = rng.uniform(0, 3, n)
    v[0] = 0.0                      # at rest
    gravity[1] = 0.0                # no gravity
    damping[2] = 0.0                # no drag
    dt[3] = 1e-9                    # a tiny step
    x_prev[4] = x[4]                # Verlet from rest
    return dict(x=x, x_prev=x_prev, v=v, dt=dt, gravity=gravity, damping=damping)


def _unit(name, arg_names, out_shapes):
    """The unit check of exercise ``name`` on the arguments ``arg_names`` of _cases()."""
    def run(sub):
        c = _cases()
        return compare_function(name, getattr(sub, name), REFERENCE[name], [c[a] for a in arg_names], out_shapes)
    return run


def _projectile(sub, integrator, damping=0.0):
    scene = load_with("particles", sub, "projectile", integrator=integrator, damping=damping)
    x0, v0, _, _ = scene.initial_conditions()
    for _ in range(30):  # no guard: a wrong formula should be diagnosed, not just stopped
        scene.step(checked=False)
    exact = analytic_position(x0, v0, scene.time, scene.p.gravity, damping)
    fall = abs(exact[:, 1] - (x0 + v0 * scene.time)[:, 1]).max()
    return scene, exact, fall


def check_verlet_projectile(sub):
    """Verlet with the student's functions follows x0 + v0 t + g t²/2 exactly."""
    scene, exact, fall = _projectile(sub, "verlet")
    x = scene.state()["x"]
    err = float(np.abs(x - exact).max())
    if not np.all(np.isfinite(x)):
        return 0.0, "the projectiles' positions became NaN or infinite"
    if err <= 1e-9 * max(1.0, np.abs(exact).max()):
        return 1.0, f"Verlet follows the parabola to {err:.1e} m after {scene.time:.2f} s"
    drop = float(np.abs((x - exact)[:, 1]).max())
    hint = ""
    ratio = drop / max(fall, 1e-30)
    if ratio > 5:
        hint = " — the fall is far too large: is the acceleration multiplied by dt instead of dt²?"
    elif abs(ratio - 1) < 0.2 or abs(ratio - 2) < 0.2:
        hint = " — the projectiles fall the wrong way or not at all: check the sign of gravity"
    return 0.0, f"Verlet is off the parabola by {err:.3g} m after {scene.time:.2f} s{hint}"


def check_euler_order(sub):
    """Both Euler methods err by exactly g t dt/2 on the projectile: explicit Euler stays above
    the parabola, symplectic Euler below (first order, opposite signs)."""
    score, notes = 0.0, []
    for integrator, sign, side in (("explicit_euler", -1.0, "above"), ("symplectic_euler", 1.0, "below")):
        scene, exact, _ = _projectile(sub, integrator)
        offset = scene.state()["x"] - exact
        error = offset[:, 1]
        expected = sign * 0.5 * -scene.p.gravity * scene.time * scene.p.dt
        if not np.all(np.isfinite(offset)):
            notes.append(f"{integrator}: positions became NaN or infinite")
        elif np.allclose(error, expected, rtol=1e-6, atol=1e-12) and np.allclose(offset[:, 0], 0, atol=1e-9):
            score += 0.5
            notes.append(f"{integrator}: {abs(expected):.4g} m = g t dt/2 {side} the parabola, as theory says")
        else:
            notes.append(f"{integrator}: off the parabola by {error.mean():+.4g} m, theory says "
                         f"{expected:+.4g} m ({side}) — "
                         + ("it matches the other Euler: is the update order swapped?"
                            if np.allclose(error, -expected, rtol=1e-6) else "check the update"))
    return score, "; ".join(notes)


def check_drag_second_order(sub):
    """With drag, Verlet's error falls four-fold when dt halves (second order)."""
    from .study import position_error
    errors = []
    for n in (4, 8, 16):
        scene = load_with("particles", sub, "projectile", integrator="verlet", damping=0.5,
                          dt=1.0 / (10 * n), substeps=n)
        for _ in range(10):
            scene.step(checked=False)
        errors.append(position_error(scene, None))
    slope = np.log2(errors[0] / errors[1]), np.log2(errors[1] / errors[2])
    if not np.all(np.isfinite(slope)):
        return 0.0, f"Verlet with drag gives errors {errors}: not finite"
    if all(abs(s - 2) < 0.2 for s in slope):
        return 1.0, f"Verlet with drag is second order (error ratios 2^{slope[0]:.2f}, 2^{slope[1]:.2f})"
    return 0.0, (f"Verlet with drag converges with order {np.mean(slope):.2f}, not 2: "
                 "use the central velocity (x' - x*)/(2 dt) for the drag")


def check_fountain(sub):
    """The default fountain runs 60 frames with the student's symplectic Euler: no instability,
    no particle escapes, the energy never grows, and it rises (its highest particle above a tenth
    of the ballistic apex v²/(2g))."""
    scene = load_with("particles", sub, integrator="symplectic_euler", n_particles=400)
    nozzle = scene.initial_conditions()[0][:, 1].max()
    rec = scene.run(60)
    if rec["particles.escaped"].max() > 0:
        return 0.0, "particles escaped the box"
    apex = scene.p.speed ** 2 / (2 * scene.p.gravity)
    rise = float(np.nan_to_num(scene.state()["x"][:, 1].max() - nozzle, nan=0.0))
    if not rise > 0.1 * apex:  # a fountain that does nothing stays in its nozzle
        return 0.0, (f"the fountain does not rise: its highest particle is {rise:.3g} m above the nozzle, under a "
                     f"tenth of v²/(2g) = {apex:.3g} m — does the step move the particles?")
    growth = (rec["energy.total"].max() - rec["energy.total"][0]) / rec["energy.total"][0]
    if growth > 0.01:
        return 0.0, f"the fountain's energy grew by {100 * growth:.1f}%"
    return 1.0, f"60 frames, no escapes, energy {rec['energy.total'][-1] / rec['energy.total'][0]:.2f}× its start"



#: The feedback in Swedish (sandbox grade --lang sv): each English phrase of the checks below with
#: its translation, placeholders as in sandbox/feedback.py. tests/test_grade.py checks that every
#: phrase the checks can say is here.
SWEDISH = {
    "Verlet follows the parabola to {err} m after {t} s": "Verlet följer parabeln till {err} m efter {t} s",
    "Verlet is off the parabola by {err} m after {t} s": "Verlet avviker från parabeln med {err} m efter {t} s",
    "the fall is far too large: is the acceleration multiplied by dt instead of dt²?":
        "fallet är alldeles för stort: multipliceras accelerationen med dt i stället för dt²?",
    "the projectiles fall the wrong way or not at all: check the sign of gravity":
        "projektilerna faller åt fel håll eller inte alls: kontrollera tyngdkraftens tecken",
    "the projectiles' positions became NaN or infinite": "projektilernas positioner blev NaN eller oändliga",
    "{integrator}: positions became NaN or infinite": "{integrator}: positionerna blev NaN eller oändliga",
    "{integrator}: {lag} m = g t dt/2 {side} the parabola, as theory says":
        "{integrator}: {lag} m = g t dt/2 {side} parabeln, som teorin säger",
    "{integrator}: off the parabola by {lag} m, theory says {expected} m ({side})":
        "{integrator}: avviker från parabeln med {lag} m, teorin säger {expected} m ({side})",
    "above": "över",
    "below": "under",
    "it matches the other Euler: is the update order swapped?":
        "det stämmer med den andra Euler-metoden: är uppdateringsordningen omkastad?",
    "check the update": "kontrollera uppdateringen",
    "Verlet with drag gives errors {errors}: not finite": "Verlet med luftmotstånd ger felen {errors}: inte ändliga",
    "Verlet with drag is second order (error ratios 2^{a}, 2^{b})":
        "Verlet med luftmotstånd är av andra ordningen (felkvoter 2^{a}, 2^{b})",
    "Verlet with drag converges with order {order}, not 2: use the central velocity (x' - x*)/(2 dt) for the drag":
        "Verlet med luftmotstånd konvergerar med ordning {order}, inte 2: använd centralhastigheten "
        "(x' - x*)/(2 dt) för luftmotståndet",
    "particles escaped the box": "partiklar lämnade lådan",
    "the fountain does not rise: its highest particle is {rise} m above the nozzle, under a tenth of v²/(2g) = "
    "{apex} m": "fontänen stiger inte: dess högsta partikel är {rise} m över munstycket, under en tiondel av "
                "v²/(2g) = {apex} m",
    "does the step move the particles?": "flyttar steget partiklarna?",
    "the fountain's energy grew by {growth}%": "fontänens energi växte med {growth} %",
    "60 frames, no escapes, energy {ratio}× its start": "60 bildrutor, ingen rymde, energin {ratio}× den vid start",
}


def _lag():
    p = preset_values("particles", "projectile")
    t = 30 * p.substeps * p.dt  # the 30 frames of the lab's render
    return 0.5 * p.gravity * t * p.dt


#: The lab's numeric questions (LAB.md), answered in the exercise file's ANSWERS.
QUESTIONS = [
    Question("euler_lag", "explicit Euler's lag behind the parabola after the 30 frames of task 2 (m)",
             "explicit Eulers eftersläpning efter parabeln efter de 30 bildrutorna i uppgift 2 (m)", _lag, unit="m",
             mistakes=((lambda: 2 * _lag(), "did you drop the ½ of g t dt/2?", "tappade du ½ i g t dt/2?"),)),
    Question("euler_drag_dt_limit", "the largest stable dt of Euler with drag k = 1000 1/s (s)",
             "det största stabila dt för Euler med luftmotstånd k = 1000 1/s (s)",
             lambda: 2.0 / preset_values("particles", "projectile", damping=1000.0).damping, unit="s",
             mistakes=((lambda: 1.0 / 1000.0, "|1 − k dt| < 1 allows k dt up to 2, not 1",
                        "|1 − k dt| < 1 tillåter k dt upp till 2, inte 1"),)),
    Question("verlet_drag_order", "the order of Verlet with drag that the study's slope shows",
             "konvergensordningen för Verlet med luftmotstånd som studiens lutning visar", lambda: 2.0, rtol=0.1),
]


def checks():
    return [
        Check("acceleration: a = g - k v", 1, _unit("acceleration", ["v", "gravity", "damping"], [(2,)]),
              exercises=["acceleration"]),
        Check("explicit_euler_step", 1, _unit("explicit_euler_step", ["x", "v", "dt", "gravity", "damping"],
                                              [(2,), (2,)]), exercises=["explicit_euler_step"]),
        Check("symplectic_euler_step", 1, _unit("symplectic_euler_step", ["x", "v", "dt", "gravity", "damping"],
                                                [(2,), (2,)]), exercises=["symplectic_euler_step"]),
        Check("verlet_step", 1, _unit("verlet_step", ["x", "x_prev", "dt", "gravity", "damping"], [(2,)]),
              exercises=["verlet_step"]),
        Check("scene: Verlet is exact on the projectile", 2, check_verlet_projectile, "scene",
              exercises=["verlet_step", "acceleration"]),
        Check("scene: Euler errs by g t dt/2", 2, check_euler_order, "scene",
              exercises=["explicit_euler_step", "symplectic_euler_step", "acceleration"]),
        Check("scene: Verlet with drag is second order", 1, check_drag_second_order, "scene",
              exercises=["verlet_step", "acceleration"]),
        Check("scene: the fountain stays stable and in its box", 1, check_fountain, "scene",
              exercises=["symplectic_euler_step", "acceleration"]),
    ] + answer_checks(QUESTIONS)
