"""The runtime, parameters, scene registry and the instability guard."""
import math

import numpy as np
import pytest

import sandbox
from sandbox import Param, ParamError
from sandbox.params import parse_assignments, resolve


# -- runtime ------------------------------------------------------------------------------------
def test_init_is_idempotent_for_the_same_settings():
    first = sandbox.settings()
    assert sandbox.init(arch="cpu", precision="f64", seed=0) == first
    assert first["precision"] == "f64" and first["actual_arch"] == "cpu"


@pytest.mark.parametrize("kwargs, named", [
    (dict(precision="f32"), "precision"), (dict(seed=1), "seed"), (dict(threads=1), "threads")])
def test_init_with_other_settings_is_refused(kwargs, named):
    with pytest.raises(sandbox.RuntimeConflict, match=named):
        sandbox.init(**{**dict(arch="cpu", precision="f64", seed=0), **kwargs})
    assert sandbox.settings()["precision"] == "f64"


@pytest.mark.parametrize("kwargs", [dict(arch="tpu"), dict(precision="f16"), dict(seed=-1),
                                    dict(threads=0)])
def test_init_refuses_bad_settings(kwargs):
    with pytest.raises(ParamError):
        sandbox.init(**kwargs)


def test_vector_types_follow_the_runtime_precision():
    import taichi as ti
    arr = ti.ndarray(sandbox.vec2, 3)
    assert arr.to_numpy().dtype == np.float64


_IMPORT_THEN_INIT = r"""
import importlib, sys
import numpy as np
import sandbox
for name in sandbox.lessons():                      # every lesson and its modules, before init
    pkg = importlib.import_module(f"lessons.{name}")
    for part in ("scene", "exercise", "study", "bench", "grading"):
        try:
            importlib.import_module(f"lessons.{name}.{part}")
        except ModuleNotFoundError as e:
            if e.name != f"lessons.{name}.{part}":
                raise
from lessons.springs.network import Network
assert sandbox.settings() is None, sandbox.settings()
sandbox.init(precision=sys.argv[1])
points = np.stack([np.arange(5) * 0.1, np.zeros(5)], axis=1)
scene = sandbox.load("springs", "chain", mode=0, network=Network(points, [[i, i + 1] for i in range(4)], pinned=[0]))
rec = scene.run(3)
print(scene.x.to_numpy().dtype, np.isfinite(rec["energy.total"]).all())
"""


def test_importing_lessons_before_init_leaves_the_precision_to_init():
    # vec2 & co., taken by every lesson module at import, are settled by init: importing a lesson
    # (the README's ``from lessons.springs.network import Network``) starts no runtime.
    import subprocess
    import sys
    from helpers import REPO
    out = subprocess.run([sys.executable, "-c", _IMPORT_THEN_INIT, "f64"], capture_output=True,
                         text=True, cwd=REPO, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-2:] == ["float64", "True"]


# -- parameters ---------------------------------------------------------------------------------
PARAMS = (
    Param("dt", 0.01, "seconds per substep", "s", low=0.0, high=1.0, low_open=True),
    Param("substeps", 4, "substeps per frame", low=1, high=100),
    Param("mode", "a", "a mode", choices=("a", "b")),
    Param("pinned", True, "pin the corners"),
)
PRESETS = {"default": {}, "fast": {"dt": 0.1}}


def test_resolve_applies_preset_then_overrides():
    p = resolve(PARAMS, PRESETS, "fast", {"substeps": 8})
    assert (p.dt, p.substeps, p.mode, p.pinned) == (0.1, 8, "a", True)
    assert p["dt"] == 0.1


@pytest.mark.parametrize("override, words", [
    ({"dt": 0.0}, ["dt=0.0", "(0, 1]"]),            # out of range, open end
    ({"dt": 2.0}, ["dt=2.0", "(0, 1]"]),            # out of range
    ({"dt": math.nan}, ["dt=nan"]),                 # not finite
    ({"substeps": 2.5}, ["substeps=2.5", "[1, 100]"]),  # ill-typed
    ({"substeps": True}, ["substeps=True"]),        # a bool is no int here
    ({"mode": "c"}, ["mode='c'", "one of a, b"]),    # not a choice
    ({"pinned": 1}, ["pinned=1", "true or false"]),
    ({"wind": 3.0}, ["unknown parameter 'wind'", "dt, substeps"]),
])
def test_bad_values_are_refused_naming_parameter_value_and_range(override, words):
    with pytest.raises(ParamError) as err:
        resolve(PARAMS, PRESETS, "default", override, "demo")
    message = str(err.value)
    assert "\n" not in message
    for word in words:
        assert word in message


def test_unknown_preset_lists_the_presets():
    with pytest.raises(ParamError, match="default, fast"):
        resolve(PARAMS, PRESETS, "slow", {})


def test_command_line_assignments_are_typed():
    values = parse_assignments(PARAMS, ["dt=0.5", "substeps=3", "mode=b", "pinned=false"])
    assert values == {"dt": 0.5, "substeps": 3, "mode": "b", "pinned": False}
    for bad in ["dt", "substeps=three", "pinned=maybe", "=1"]:
        with pytest.raises(ParamError):
            parse_assignments(PARAMS, [bad])


# -- registry and scene --------------------------------------------------------------------------
def test_lessons_are_found_through_the_registry():
    names = sandbox.lessons()
    assert "particles" in names and names == sorted(names)
    with pytest.raises(ParamError, match="unknown lesson 'nope'"):
        sandbox.load("nope")


def test_a_refused_parameter_allocates_nothing():
    cls = sandbox.scene_class("particles")
    builds = []
    original = cls.build
    cls.build = lambda self: builds.append(1) or original(self)
    try:
        with pytest.raises(ParamError):
            sandbox.load("particles", dt=-1.0)
        assert builds == []
    finally:
        cls.build = original


def test_fields_follow_the_parameters():
    verlet = sandbox.load("particles", "projectile", integrator="verlet")
    euler = sandbox.load("particles", "projectile", integrator="symplectic_euler")
    assert "x_prev" in [f["name"] for f in verlet.fields]
    assert "x_prev" not in [f["name"] for f in euler.fields]
    x = next(f for f in verlet.fields if f["name"] == "x")
    assert x["bytes"] == 9 * 2 * 8
    assert verlet.allocated_bytes() - euler.allocated_bytes() == 9 * 2 * 8


def test_interactive_parameters_change_while_running_and_others_are_refused():
    scene = sandbox.load("particles", "projectile")
    scene.set_param("gravity", 1.0)
    assert scene.p.gravity == 1.0
    with pytest.raises(ParamError, match="not interactive"):
        scene.set_param("n_particles", 3)
    with pytest.raises(ParamError):
        scene.set_param("gravity", -1.0)


# -- the guard ----------------------------------------------------------------------------------
def test_a_scene_driven_to_nan_is_stopped_naming_frame_and_metric():
    scene = sandbox.load("particles", "projectile")
    scene.run(2)
    x = scene.x.to_numpy()
    x[3] = np.nan
    scene.x.from_numpy(x)
    with pytest.raises(sandbox.InstabilityError) as err:
        scene.step()
    assert err.value.frame == 3
    assert "frame 3" in str(err.value) and "nan" in str(err.value)


def test_energy_growth_past_the_bound_is_caught_with_the_stability_limit():
    # Explicit Euler on linear drag multiplies the velocity by (1 - k dt) per step: unstable
    # for k dt > 2. Here k dt = 4, so |v| triples each substep.
    scene = sandbox.load("particles", "projectile", integrator="explicit_euler", damping=1000.0,
                         dt=0.004, substeps=1)
    with pytest.raises(sandbox.InstabilityError) as err:
        scene.run(50)
    assert err.value.metric == "energy.total"
    assert "damping·dt = 4 > 2" in str(err.value)


def test_just_below_the_drag_limit_the_guard_stays_silent():
    scene = sandbox.load("particles", "projectile", integrator="explicit_euler", damping=1000.0,
                         dt=0.0019, substeps=1)
    rec = scene.run(200)
    assert np.all(np.isfinite(rec["energy.total"]))
    assert "<= 2" in scene.stability_limit()


# -- sandbox/ knows no lesson -------------------------------------------------------------------
def test_sandbox_code_names_no_lesson_and_the_core_bench_takes_its_lesson_from_the_registry():
    """No string in sandbox/'s code (docstrings aside: their examples name lessons) is a lesson's
    name or module; the core bench's render is the lesson whose scene declares RENDER_BENCH."""
    import ast
    import pathlib
    from sandbox.bench import render_bench_lesson
    names = set(sandbox.lessons())
    found = []
    for path in sorted(pathlib.Path(sandbox.__file__).parent.glob("*.py")):
        tree = ast.parse(path.read_text())
        docstrings = {id(node.body[0].value) for node in ast.walk(tree)
                      if isinstance(node, (ast.Module, ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef))
                      and node.body and isinstance(node.body[0], ast.Expr)
                      and isinstance(node.body[0].value, ast.Constant)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docstrings:
                words = set(node.value.replace(".", " ").split())
                if node.value in names or any(f"lessons {n}" in " ".join(words) for n in names):
                    found.append(f"{path.name}:{node.lineno} {node.value!r}")
    assert not found, found
    chosen = render_bench_lesson()  # (imports the lessons up to the one it picks, not all of them)
    assert chosen in names and sandbox.registry.scene_class(chosen).RENDER_BENCH
