"""What exercise stubs and lesson graders share.

A lesson's ``exercise.py`` holds the functions a student writes, with the signatures of the
lesson's own ones and bodies that call :func:`todo` with a hint: Taichi runs that call while it
compiles a kernel, so an unwritten exercise stops with its hint instead of computing nonsense.
``render``, ``play`` and ``study --with`` run the lesson's own function in place of a stub
(:func:`is_stub`; ``sandbox.submission.install_written``), saying so in one line.

A lesson's ``grading.py`` lists ``EXERCISES`` (:class:`Exercise`: the function's name and the
module whose global the kernels call) and ``checks()`` (:class:`Check`: unit checks of one
function against the lesson's own on random and degenerate inputs, then scene checks).

What the graders share lives here: evaluating a Taichi function on rows of arguments
(:func:`map_function`), judging its rows against the lesson's — all or nothing, with the mistake
named where the result matches a known wrong formula (:func:`compare`, :func:`compare_function`
and, for cases whose first rows are labelled degenerate ones, :func:`compare_rows`) — and
stepping a scene without the guard (:func:`advance`). ``sandbox.submission.load_with`` loads a
scene with the student's functions in place.
"""
import ast
import inspect
import math
import textwrap
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import taichi as ti

from .feedback import say


class NotImplementedYet(NotImplementedError):
    """An exercise that is still a stub."""


def todo(hint):
    """Called by an exercise stub: raise NotImplementedYet(hint) when its kernel compiles."""
    raise NotImplementedYet(f"not implemented yet — {hint}")


def is_stub(func):
    """Whether exercise function ``func`` is still unwritten: its body calls :func:`todo` or
    raises NotImplementedError at its top level, so compiling it always fails. (A function whose
    source cannot be read counts as written.)"""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(inspect.unwrap(func))))
    except (OSError, TypeError, SyntaxError):
        return False
    defs = [node for node in tree.body if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))]
    if not defs:
        return False
    return any(_always_fails(stmt) for stmt in defs[0].body)


def _always_fails(stmt):
    """``todo(...)``, ``raise NotImplementedError`` or ``raise NotImplementedError(...)``."""
    def name(node):
        node = node.func if isinstance(node, ast.Call) else node
        return node.id if isinstance(node, ast.Name) else None
    if isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Call):
        return name(stmt.value) == "todo"
    if isinstance(stmt, ast.Raise) and stmt.exc is not None:
        return name(stmt.exc) in ("NotImplementedError", "NotImplementedYet")
    return False


@dataclass
class Exercise:
    """Function ``name`` of module ``module`` (e.g. "lessons.particles.scene"), which the lesson's
    kernels call; ``--with`` and the grader put the student's function in its place."""
    name: str
    module: str
    doc: str = ""


@dataclass
class Check:
    """One graded check: ``run()`` returns (fraction of max_score in [0, 1], feedback text).

    kind "unit" checks one exercise's function alone; "scene" runs the lesson with the student's
    functions installed. An exception counts as 0 with its message as the feedback.
    """
    name: str
    max_score: float
    run: Callable
    kind: str = "unit"
    exercises: list = field(default_factory=list)


def map_function(func, inputs, out_shapes=((),)):
    """Evaluate the Taichi function ``func`` on each row of the input arrays.

    inputs: NumPy arrays, one per argument, each row an argument — shape (N,) for scalars,
    (N, k) for vectors, (N, k, l) for matrices. out_shapes: the shape of each return value
    (() a scalar, (2,) a vec2, (2, 2) a mat2). Returns a list of NumPy arrays, one per value.
    Compiles one small kernel (so call it once per function with all the cases at once).
    While grading, a student's function (or a wrapper of one) is evaluated in the worker only;
    the grader takes its values from the tape (see sandbox.tape).
    """
    from . import tape
    if tape.active() is not None and tape.is_student(func):
        return tape.map_outputs(len(inputs[0]), out_shapes, lambda: _map_function(func, inputs, out_shapes))
    return _map_function(func, inputs, out_shapes)


def _map_function(func, inputs, out_shapes):
    n = len(inputs[0])
    # The fields live in an SNode tree of their own, destroyed afterwards: a process has room for
    # a few hundred trees, and a grader evaluates functions many times over.
    builder = ti.FieldsBuilder()
    args = [_to_taichi(x, builder) for x in inputs]
    outs = [_empty_like_shape(n, shape, builder) for shape in out_shapes]
    tree = builder.finalize()
    single = len(out_shapes) == 1

    @ti.kernel
    def evaluate():
        for i in range(n):
            values = func(*[arg[i] for arg in ti.static(args)])
            if ti.static(single):
                outs[0][i] = values
            else:
                for k in ti.static(range(len(outs))):
                    outs[k][i] = values[k]

    try:
        for arg, x in zip(args, inputs):
            arg.from_numpy(np.asarray(x).astype(np.float64 if ti.lang.impl.current_cfg().default_fp == ti.f64
                                                else np.float32))
        evaluate()
        return [out.to_numpy().astype(np.float64) for out in outs]
    finally:
        tree.destroy()


def _to_taichi(x, builder):
    """A field of ``x``'s shape (one value, vector or matrix per row), placed by ``builder``."""
    x = np.asarray(x)
    return _empty_like_shape(len(x), x.shape[1:], builder)


def _empty_like_shape(n, shape, builder):
    field = ti.field(float) if len(shape) == 0 else (
        ti.Vector.field(shape[0], float) if len(shape) == 1 else ti.Matrix.field(shape[0], shape[1], float))
    builder.dense(ti.i, n).place(field)
    return field


def compare(name, got, want, rtol=1e-9, atol=1e-12, *, mistakes=()):
    """(1 or 0, feedback): 1 when every row of ``got`` matches ``want`` to the tolerance. All or
    nothing, because the degenerate cases (g = 0, v = 0) let some wrong formulas pass.

    mistakes: (wrong result, what it means) pairs, the results of typical wrong formulas on the
    same rows; where ``got`` fails, is finite and matches the first of them to the same
    tolerance, the feedback ends with " — " and its meaning.
    """
    score, text = _compare(name, got, want, rtol, atol)
    if score == 0 and np.all(np.isfinite(got)):
        for wrong, meaning in mistakes:
            if _compare(name, got, wrong, rtol, atol)[0] == 1:
                return 0.0, f"{text} — {meaning}"
    return score, text


def _compare(name, got, want, rtol, atol):
    got, want = np.asarray(got, dtype=np.float64), np.asarray(want, dtype=np.float64)
    if not np.all(np.isfinite(got)):
        bad = int(np.count_nonzero(~np.isfinite(got.reshape(len(got), -1)).all(axis=1)))
        return 0.0, say("nan_results", name=name, bad=bad, n=len(got))
    err = np.abs(got - want).reshape(len(got), -1).max(axis=1)
    tol = atol + rtol * np.abs(want).reshape(len(want), -1).max(axis=1)
    ok = err <= tol
    if ok.all():
        return 1.0, say("all_match", name=name, n=len(got), error=f"{err.max():.2e}")
    worst = int(np.argmax(err - tol))
    return 0.0, say("worst_case", name=name, bad=int((~ok).sum()), n=len(got), k=worst,
                    got=np.round(got[worst], 6).tolist(), want=np.round(want[worst], 6).tolist())


def compare_function(name, func, reference, args, out_shapes=((),)):
    """The unit check of one exercise: :func:`compare` of the student's Taichi function ``func``
    with the lesson's ``reference`` on the rows of ``args`` (see :func:`map_function`), each
    return value on its own ("NAME output k" where there are several). Returns the lowest score
    and every value's feedback, joined by "; "."""
    got = map_function(func, args, out_shapes)
    want = map_function(reference, args, out_shapes)
    results = [compare(f"{name} output {k + 1}" if len(out_shapes) > 1 else name, g, w)
               for k, (g, w) in enumerate(zip(got, want))]
    return min(r[0] for r in results), "; ".join(r[1] for r in results)


def rows(values):
    """map_function's list of return values as one array, a row per case (scalars, vectors and
    matrices flattened side by side), for :func:`compare_rows`."""
    return np.concatenate([v.reshape(len(v), -1) for v in values], axis=1)


def close_rows(got, want, rtol=1e-9, atol=1e-12):
    """Per row: does ``got`` match ``want`` to the tolerance? Equal infinities match."""
    with np.errstate(invalid="ignore"):
        err = np.abs(got - want).reshape(len(got), -1).max(axis=1)
        same = (got == want).reshape(len(got), -1).all(axis=1)
        return same | (err <= atol + rtol * np.abs(want).reshape(len(want), -1).max(axis=1))


def compare_rows(name, got, want, labels=None, patterns=(), args=None, nan_hints=None):
    """(1 or 0, feedback) of a unit check whose first cases are labelled degenerate ones: 1 when
    every row of ``got`` is finite and matches ``want`` (:func:`close_rows`); else the feedback
    counts the wrong rows and shows one — the first wrong labelled row, as a degenerate case says
    most where the others are right, else the worst — and names the mistake where it can.

    labels: {row: what is degenerate about it}. patterns: (mistake, result) pairs, where
    ``result(args, want)`` is what a typical wrong formula gives; the first that ``got`` matches
    on every row (to 1e-6) is named. nan_hints: {row: hint}; where no pattern names the mistake
    and the first NaN or infinite row has a hint, the hint is named instead.
    """
    labels, nan_hints = labels or {}, nan_hints or {}
    bad = ~np.isfinite(got.reshape(len(got), -1)).all(axis=1)
    wrong = bad | ~close_rows(np.where(np.isfinite(got), got, 0.0), want)
    if not wrong.any():
        return 1.0, say("all_match_degenerate", name=name, n=len(got))
    # a wrong degenerate case says most when the general ones are right; where every case is
    # wrong, the worst general one shows the mistake better
    named = [k for k in labels if wrong[k]] if not wrong.all() else []
    err = np.abs(np.nan_to_num(got - want, nan=np.inf)).reshape(len(got), -1).max(axis=1)
    general = np.array([i not in labels for i in range(len(got))])
    k = named[0] if named else int(np.argmax(np.where(general, err, -np.inf))) if general.any() else int(np.argmax(err))
    where = f" ({labels[k]})" if k in labels else ""
    text = say("rows_wrong", name=name, bad=int(wrong.sum()), n=len(got),
               nan=say("rows_nan", bad=int(bad.sum())) if bad.any() else "", k=k, where=where,
               got=np.round(got[k], 6).tolist(), want=np.round(want[k], 6).tolist())
    for mistake, result in patterns:
        with np.errstate(all="ignore"):
            if close_rows(got, result(args, want), rtol=1e-6, atol=1e-9).all():
                return 0.0, f"{text} — {mistake}"
    first_bad = int(np.argmax(bad)) if bad.any() else None
    if first_bad in nan_hints:
        return 0.0, f"{text} — {nan_hints[first_bad]}"
    return 0.0, text


def advance(scene, frames=1):
    """Step ``frames`` frames without the guard — in a check a wrong formula should be diagnosed,
    not just stopped — and return the metrics after the last."""
    for _ in range(frames):
        scene.step(checked=False)
    return scene.metrics()


def python_function(func):
    """The plain Python function behind a ``@ti.func`` (or ``func`` itself)."""
    for _ in range(4):
        inner = getattr(func, "func", None)
        if inner is None or inner is func:
            break
        func = inner
    return func if hasattr(func, "__code__") else None


def fingerprint(func):
    """What makes two functions the same code, however each got where it is: the bytecode, the
    constants and the names it uses (nested functions' too)."""
    func = python_function(func)
    return None if func is None else code_fingerprint(func.__code__)


def code_fingerprint(code):
    """:func:`fingerprint` of a code object."""
    consts = tuple(code_fingerprint(c) if hasattr(c, "co_code") else repr(c) for c in code.co_consts)
    return code.co_code, consts, code.co_names


def finite(values):
    return all(math.isfinite(v) for v in values)


# -- per-student inputs --------------------------------------------------------------------------------
_student_seed = None  # set by the grader (--seed): every check's random cases are drawn from it


def set_student_seed(seed):
    """Draw the checks' random cases for student ``seed`` (an int; None: the lesson's fixed cases)."""
    global _student_seed
    _student_seed = None if seed is None else int(seed)


def case_seed(base):
    """The seed of a check's random cases: ``base`` (the lesson's own) for everyone, or a mix of
    ``base`` and the student's seed, so that each student gets other inputs and the same student
    the same ones every time."""
    if _student_seed is None:
        return base
    return int(np.random.SeedSequence([_student_seed, base]).generate_state(1)[0])


def seed_from(name):
    """A student's seed from a name (a student id, a file or folder name): the same name gives the
    same seed on every machine (a hash of its UTF-8 bytes, not Python's salted hash())."""
    import hashlib
    return int.from_bytes(hashlib.sha256(str(name).encode("utf-8")).digest()[:4], "big") & 0x7FFFFFFF


# -- the lab's numeric questions ------------------------------------------------------------------------
@dataclass
class Question:
    """A numeric question of the lab, answered in the exercise file as ``ANSWERS[key]``.

    text: the question in a few words (the check's name, and its feedback) and text_sv the same
    in Swedish; reference: () → the lesson's value, computed by the grader from the lesson's own
    formulas or a tiny run; the answer passes within ``rtol`` of it. mistakes: (value(), meaning,
    meaning in Swedish), the results of typical wrong derivations, named when the answer matches one."""
    key: str
    text: str
    text_sv: str
    reference: Callable
    rtol: float = 0.02
    unit: str = ""
    mistakes: tuple = ()
    points: float = 1


def answer_checks(questions):
    """One check per question: the student's ANSWERS[key] against the lesson's value."""
    return [Check(f"answer: {q.text} (ANSWERS['{q.key}'])", q.points, _answer_run(q), kind="answer")
            for q in questions]


def read_answers(sub):
    """The submission's ANSWERS as plain data (what the worker sends): {key: float, None or
    "not a number"}, or a string saying why there is none."""
    answers = getattr(sub, "ANSWERS", None)
    if answers is None:
        return "missing"
    if not isinstance(answers, dict):
        return "not a dict"
    data = {}
    for key, value in list(answers.items())[:200]:
        if not isinstance(key, str):
            continue
        if value is None:
            data[key] = None
        elif isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_)):
            data[key] = float(value)
        else:
            data[key] = "not a number"
    return data


def _answer_run(q):
    def run(sub):
        from . import tape
        given = tape.observe("answers", lambda: read_answers(sub))
        active = tape.active()
        if active is not None and active.mode == "record":
            return 0.0, ""  # the worker only sends the numbers: the grader judges them
        return judge_answer(q, given)
    return run


def judge_answer(q, given):
    """(1 or 0, feedback) of the answer to question ``q`` in ``given`` (:func:`read_answers`'s data)."""
    if given == "missing" or not isinstance(given, dict):
        return 0.0, say("answer.no_dict", key=q.key, question=q.text)
    if q.key not in given or given[q.key] is None:
        return 0.0, say("answer.unanswered", key=q.key, question=q.text)
    value = given[q.key]
    if not isinstance(value, float) or not math.isfinite(value):
        return 0.0, say("answer.not_a_number", key=q.key)
    want = float(q.reference())
    shown = f"{value:.4g}{' ' + q.unit if q.unit else ''}"
    if abs(value - want) <= q.rtol * abs(want):
        return 1.0, say("answer.right", key=q.key, value=shown, rtol=f"{100 * q.rtol:g}")
    text = say("answer.too_large" if value > want else "answer.too_small", key=q.key, value=shown,
               rtol=f"{100 * q.rtol:g}")
    for wrong, meaning, _ in q.mistakes:
        if abs(value - float(wrong())) <= q.rtol * abs(float(wrong())):
            return 0.0, f"{text} — {meaning}"
    return 0.0, text


def preset_values(lesson, scene="default", **overrides):
    """The parameters of a lesson's preset, as a scene of it would have them (no scene is built):
    what a question's reference value is computed from."""
    from .params import resolve
    from .registry import scene_class
    cls = scene_class(lesson)
    return resolve(cls.PARAMS, cls.PRESETS, scene, overrides, lesson)
