"""Record and replay: how a check is run on a student's code but judged where none of it runs.

A lesson's check is one function, ``run(sub)``, that evaluates the student's functions and judges
what comes out. The grader runs it twice:

* in the worker (the submission's process) the tape *records*: every value that the student's
  code produced — a student function evaluated by :func:`sandbox.exercise.map_function`, a
  value passed through :func:`observe`, a scene's state, metrics or arrays read after its
  steps — is appended to the tape, and the tape is all the worker sends back;
* in the grader's own process the tape *replays*: the same check runs again on a stand-in for
  the submission (:class:`StudentStub`) whose functions cannot run, and every value the student
  produced is taken from the tape instead, in the same order, of the same kind and shape. Its
  inputs, the lesson's reference values, the scenes' parameters and model, and the verdict are
  all the grader's own.

So a worker can only send data: a forged tape is judged like any other, by the physics, and a
tape that does not follow the check's own sequence of requests scores 0.

Scenes: a check's ``load_with`` gives it, in the worker, the real scene wrapped in a recorder and,
in the grader, a scene of the lesson's own functions wrapped in a replayer (:class:`SceneView`).
Its plain attributes (``p``, the model's NumPy arrays) are the grader's; ``time``, its Taichi
arrays' ``to_numpy()`` and every method but those in :data:`STATIC_METHODS` are the student's.
"""
import base64
import json
import math

import numpy as np

#: Scene methods whose results depend on the parameters alone: the grader computes them itself.
STATIC_METHODS = {"dt_omega", "energy_scale", "initial_conditions", "wcsph_limit", "start_radius",
                  "stability_limit", "describe", "allocated_bytes"}
#: Scene attributes that change as it runs: taken from the tape.
DYNAMIC_ATTRS = {"time", "frame"}

MAX_TAPE_BYTES = 256 * 1024 * 1024
_DTYPES = {"f8": np.float64, "f4": np.float32, "i4": np.int32, "i8": np.int64, "b1": np.bool_, "u1": np.uint8}


class TapeMismatch(Exception):
    """The worker's data does not follow the check's own sequence of requests."""


class StudentError(Exception):
    """The student's code raised (in the worker) at this point of the check: its explanation."""


_tape = None  # the active tape (None: not grading — everything runs directly)


def active():
    return _tape


class Tape:
    """mode "record" (entries appended) or "replay" (entries consumed, in order)."""

    def __init__(self, mode, entries=None, student_ids=()):
        self.mode = mode
        self.entries = list(entries or [])
        self.position = 0
        self.student_ids = set(student_ids)
        self.scenes = 0

    def __enter__(self):
        global _tape
        self._outer, _tape = _tape, self
        return self

    def __exit__(self, *exc):
        global _tape
        _tape = self._outer

    def record(self, kind, value):
        self.entries.append([kind, value])
        return value

    def replay(self, kind):
        if self.position >= len(self.entries):
            raise TapeMismatch(f"the worker's data ends before {kind}")
        got_kind, value = self.entries[self.position]
        self.position += 1
        if got_kind == "error":
            raise StudentError(str(value))
        if got_kind == "raise:" + kind:
            raise _rebuilt(value)
        if got_kind != kind:
            raise TapeMismatch(f"the worker's data has {got_kind} where the check asks for {kind}")
        return value

    def done(self):
        if self.mode == "replay" and self.position != len(self.entries):
            raise TapeMismatch("the worker sent more data than the check asked for")

    def take(self, kind, compute, validate=None):
        """The value of ``compute()`` (record) or the tape's next ``kind`` entry (replay),
        checked by ``validate(value)`` (raises TapeMismatch) in replay. What ``compute()``
        raises is recorded too, and raised again in replay (a check may catch it)."""
        if self.mode == "record":
            try:
                value = compute()
            except BaseException as e:
                self.record("raise:" + kind, _described(e))
                raise
            return self.record(kind, value)
        value = self.replay(kind)
        if validate is not None:
            validate(value)
        return value


# -- the stand-ins for the submission ---------------------------------------------------------------
class StudentFunction:
    """In the grader: a student's exercise function, which never runs here."""

    def __init__(self, name):
        self.name = name

    def __call__(self, *args, **kwargs):
        raise TapeMismatch(f"{self.name} cannot run in the grader")

    def __repr__(self):
        return f"<the student's {self.name}>"


class StudentStub:
    """The grader's stand-in for a submission module: each exercise a :class:`StudentFunction`."""

    def __init__(self, names):
        for name in names:
            setattr(self, name, StudentFunction(name))


class SubmissionView:
    """The worker's submission as its checks see it: the module's own attributes; the id of every
    exercise function handed out is noted, so that :func:`is_student` knows it."""

    def __init__(self, module, names, tape, reference_ids=()):
        object.__setattr__(self, "_module", module)
        object.__setattr__(self, "_names", set(names))
        object.__setattr__(self, "_tape", tape)
        object.__setattr__(self, "_reference_ids", set(reference_ids))

    def __setattr__(self, name, value):  # a check swapping in a function: the module's global
        setattr(self._module, name, value)

    def __getattr__(self, name):
        value = getattr(object.__getattribute__(self, "_module"), name)
        if name in object.__getattribute__(self, "_names") and id(value) not in self._reference_ids:
            self._tape.student_ids.add(id(value))
        return value


def is_student(func, depth=0):
    """Does calling ``func`` run a student's function: is it one, or does it close over one (a
    check's wrapper around it, however deep)?"""
    tape = _tape
    if tape is None or depth > 6:
        return False
    if isinstance(func, StudentFunction) or id(func) in tape.student_ids:
        return True
    for inner in (getattr(func, "func", None), getattr(func, "_primal", None), getattr(func, "__wrapped__", None)):
        if inner is not None and inner is not func and is_student(inner, depth + 1):
            return True
    for cell in getattr(func, "__closure__", None) or ():
        try:
            value = cell.cell_contents
        except ValueError:
            continue
        if callable(value) and is_student(value, depth + 1):
            return True
    return False


def observe(kind, compute, shape=None):
    """A value the student's code computes, outside map_function and the scenes (a check's own
    kernel, a plain Python function of theirs): ``compute()`` in the worker, the tape in the
    grader, where an array must have ``shape`` (a tuple) when given."""
    tape = _tape
    if tape is None:
        return compute()

    def validate(value):
        if shape is not None:
            if not isinstance(value, np.ndarray) or value.shape != tuple(shape):
                raise TapeMismatch(f"{kind}: expected an array of shape {tuple(shape)}")
    return tape.take("obs:" + kind, lambda: _as_data(compute()), validate)


def map_outputs(n, out_shapes, compute):
    """map_function's values for a student function (see :func:`observe`): a list of float64
    arrays of shapes (n, *shape)."""
    def validate(value):
        if not isinstance(value, list) or len(value) != len(out_shapes) or not all(
                isinstance(v, np.ndarray) and v.shape == (n, *shape) for v, shape in zip(value, out_shapes)):
            raise TapeMismatch("the student's function values have the wrong shapes")
    values = _tape.take("map", lambda: [np.asarray(v, dtype=np.float64) for v in compute()], validate)
    return [v.astype(np.float64) for v in values]


# -- scenes -------------------------------------------------------------------------------------------
class SceneView:
    """A scene as a check sees it while grading: in the worker the student's real scene, whose
    dynamic values are recorded; in the grader the lesson's own scene, whose dynamic values come
    from the tape (see the module's docstring)."""

    def __init__(self, scene, tape, index):
        object.__setattr__(self, "_scene", scene)
        object.__setattr__(self, "_tape", tape)
        object.__setattr__(self, "_key", f"scene{index}")
        object.__setattr__(self, "_steps", 0)

    def __getattr__(self, name):
        scene, tape, key = self._scene, self._tape, self._key
        value = getattr(scene, name)
        if name in DYNAMIC_ATTRS:
            return tape.take(f"{key}.{name}", lambda: _as_data(getattr(scene, name)),
                             lambda value: self._check_clock(name, value))
        if _is_taichi_array(value):
            return ArrayView(value, tape, f"{key}.{name}")
        if callable(value) and not isinstance(value, type):
            if name in STATIC_METHODS and tape.mode == "replay":
                return value
            if name in STATIC_METHODS:
                return lambda *a, **k: value(*_unwrap(a), **_unwrap(k))
            return lambda *a, **k: self._call(name, value, a, k)
        return value

    def __setattr__(self, name, value):
        raise TapeMismatch(f"a check may not set scene.{name} while grading")

    def _check_clock(self, name, value):
        """The scene's time and frame follow from the frames the check stepped (for lessons that
        keep the base class's fixed frame of p.substeps × p.dt): no forged clock."""
        _number(value)
        from .scene import Scene
        frames, p = self._steps, self._scene.p
        if name == "frame" and value != frames:
            raise TapeMismatch(f"scene.frame is {value}, the check stepped {frames} frames")
        if name == "time" and type(self._scene).advance is Scene.advance:
            expected = frames * p.substeps * p.dt
            if not abs(value - expected) <= 1e-9 * max(1.0, expected):
                raise TapeMismatch(f"scene.time is {value}, the check stepped {frames} frames ({expected} s)")

    def _call(self, name, method, args, kwargs):
        tape = self._tape
        steps = {"step": self._steps + 1, "reset": 0,
                 "run": self._steps + (args[0] if args and isinstance(args[0], int) else 0)}
        if name in steps:
            object.__setattr__(self, "_steps", steps[name])
        return tape.take(f"{self._key}.{name}()", lambda: _as_data(method(*_unwrap(args), **_unwrap(kwargs))))


class ArrayView:
    """A scene's Taichi array: ``to_numpy()`` is the student's; writes reach only the worker."""

    def __init__(self, array, tape, key):
        self._array, self._tape, self._key = array, tape, key

    @property
    def shape(self):
        return self._array.shape

    def to_numpy(self):
        def validate(value):
            if not isinstance(value, np.ndarray) or value.shape != self._array.to_numpy().shape:
                raise TapeMismatch(f"{self._key}: the array has the wrong shape")
        return self._tape.take(self._key, lambda: self._array.to_numpy(), validate)

    def from_numpy(self, values):
        if self._tape.mode == "record":
            self._array.from_numpy(values)

    def fill(self, value):
        if self._tape.mode == "record":
            self._array.fill(value)


def _described(error):
    """An exception as data: the sandbox's own kinds with their fields, anything else as text."""
    from .errors import SandboxError
    from .exercise import NotImplementedYet
    fields = {k: v for k, v in vars(error).items() if v is None or isinstance(v, (bool, int, float, str))}
    kind = type(error).__name__ if isinstance(error, (SandboxError, NotImplementedYet)) else ""
    from .grade import _explain
    return {"type": kind, "text": str(error), "explained": _explain(error), "fields": fields}


def _rebuilt(value):
    """The exception that :func:`_described` wrote, as the grader raises it: the sandbox's own kinds
    rebuilt (a check catches InstabilityError and reads its frame), anything else a StudentError."""
    from . import errors
    from .exercise import NotImplementedYet
    if not isinstance(value, dict):
        raise TapeMismatch("a malformed exception")
    kinds = {"InstabilityError": errors.InstabilityError, "ParamError": errors.ParamError,
             "SandboxError": errors.SandboxError, "NotImplementedYet": NotImplementedYet}
    text, cls = str(value.get("text", "")), kinds.get(value.get("type"))
    if cls is None:  # the student's own exception: only its explanation comes across
        return StudentError(str(value.get("explained", "")))
    error = cls.__new__(cls)
    error.args = (text,)
    fields = value.get("fields")
    for k, v in (fields.items() if isinstance(fields, dict) else ()):
        if isinstance(k, str) and not k.startswith("_"):
            setattr(error, k, v)
    return error


def _number(value):
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise TapeMismatch("expected a number")


def _is_taichi_array(value):
    import taichi as ti
    return isinstance(value, (ti.Ndarray, ti.Field)) if hasattr(ti, "Ndarray") else False


def _unwrap(values):
    if isinstance(values, dict):
        return {k: _unwrap(v) for k, v in values.items()}
    if isinstance(values, (list, tuple)):
        return type(values)(_unwrap(v) for v in values)
    if isinstance(values, ArrayView):
        return values._array
    if isinstance(values, SceneView):
        return values._scene
    return values


# -- data on the wire: JSON, arrays in base64, nothing else ------------------------------------------
class ReplayRecording:
    """A scene.run() Recording as the grader gets it: its metrics by name."""

    def __init__(self, columns):
        self._columns = columns

    def __getitem__(self, name):
        return self._columns[name]

    def __len__(self):
        return len(next(iter(self._columns.values()), []))

    @property
    def names(self):
        return list(self._columns)

    @property
    def final(self):
        return {k: float(v[-1]) for k, v in self._columns.items()} if len(self) else {}


def _as_data(value):
    """``value`` as plain data (what the tape holds): numbers, strings, arrays, lists, dicts."""
    from .recording import Recording
    if isinstance(value, Recording):
        return ReplayRecording({name: np.asarray(value[name], dtype=np.float64) for name in value.names})
    if isinstance(value, np.ndarray):
        return value.copy()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_as_data(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _as_data(v) for k, v in value.items()}
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise TypeError(f"the grader cannot send a {type(value).__name__} back")


def encode(value):
    if isinstance(value, ReplayRecording):
        return {"$rec": {k: encode(v) for k, v in value._columns.items()}}
    if isinstance(value, np.ndarray):
        dtype = next((code for code, t in _DTYPES.items() if value.dtype == t), None)
        if dtype is None:
            value, dtype = value.astype(np.float64), "f8"
        return {"$nd": dtype, "shape": list(value.shape),
                "b64": base64.b64encode(np.ascontiguousarray(value).tobytes()).decode("ascii")}
    if isinstance(value, list):
        return [encode(v) for v in value]
    if isinstance(value, dict):
        return {"$map": {k: encode(v) for k, v in value.items()}}
    if isinstance(value, float) and not math.isfinite(value):
        return {"$f": repr(value)}
    return value


def decode(value, depth=0):
    """The inverse of :func:`encode`, strictly: anything else raises TapeMismatch."""
    if depth > 20:
        raise TapeMismatch("the worker's data nests too deep")
    if isinstance(value, list):
        return [decode(v, depth + 1) for v in value]
    if isinstance(value, dict):
        if set(value) == {"$map"} and isinstance(value["$map"], dict):
            return {str(k): decode(v, depth + 1) for k, v in value["$map"].items()}
        if set(value) == {"$rec"} and isinstance(value["$rec"], dict):
            return ReplayRecording({str(k): decode(v, depth + 1) for k, v in value["$rec"].items()})
        if set(value) == {"$f"} and value["$f"] in ("nan", "inf", "-inf"):
            return float(value["$f"])
        if set(value) == {"$nd", "shape", "b64"} and value["$nd"] in _DTYPES:
            shape = value["shape"]
            if not (isinstance(shape, list) and all(isinstance(s, int) and 0 <= s < 2 ** 31 for s in shape)):
                raise TapeMismatch("a malformed array shape")
            raw = base64.b64decode(value["b64"], validate=True)
            dtype = np.dtype(_DTYPES[value["$nd"]])
            if len(raw) != dtype.itemsize * int(np.prod(shape, dtype=np.int64)):
                raise TapeMismatch("an array of the wrong size")
            return np.frombuffer(raw, dtype=dtype).reshape(shape).copy()
        raise TapeMismatch("a malformed value")
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise TapeMismatch("a malformed value")


def dumps(entries):
    return json.dumps([[kind, encode(value)] for kind, value in entries], allow_nan=False)


def loads(text):
    if len(text) > MAX_TAPE_BYTES:
        raise TapeMismatch("the worker sent too much data")
    data = json.loads(text, parse_constant=lambda c: (_ for _ in ()).throw(TapeMismatch("a bare NaN")))
    if not isinstance(data, list) or not all(isinstance(e, list) and len(e) == 2 and isinstance(e[0], str)
                                             for e in data):
        raise TapeMismatch("a malformed tape")
    return [[kind, decode(value)] for kind, value in data]
