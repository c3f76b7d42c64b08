"""The scene base class: what every lesson's simulation looks like from outside.

A lesson subclasses :class:`Scene`, declares ``PARAMS``, ``PRESETS`` and ``METRICS``, and writes
``build`` (allocate), ``initialize`` (set the initial state), ``substep`` (or ``advance`` for a
whole frame), ``measure``, ``state`` and ``draw``. The base class does the rest: validation, the
per-frame guard, recordings, mouse dragging and the list of allocated fields for ``sandbox info``.

Static model data, state and integrator are kept apart in the lessons as in NVIDIA Warp: arrays
that never change after ``build`` are the model; ``initialize`` writes the state; ``substep`` is
the integrator.
"""
import numpy as np
import taichi as ti

from . import guard, params as _params
from .errors import ParamError
from .recording import Recording
from .runtime import ensure_init, float_dtype, settings

_SCALARS = {"float": None, "int": ti.i32, "u8": ti.u8}
_VECTORS = {"vec2": (2,), "vec3": (3,), "vec4": (4,), "mat2": (2, 2), "mat3": (3, 3), "ivec2": (2,),
            "ivec3": (3,), "ivec4": (4,)}


class Scene:
    """One running simulation of a lesson, built from a preset and overrides.

    Class attributes a lesson sets:
      PARAMS: tuple of :class:`sandbox.params.Param`.
      PRESETS: {preset name: {param: value}}; must contain "default".
      PRESET_DOCS: {preset name: one line} for ``sandbox info``.
      METRICS: {metric name: one line}; names from DESIGN.md.
      view: (xmin, ymin, xmax, ymax) in metres, what the canvas shows.
      energy_growth: how far energy.total may rise above its first-frame value, in units of
        ``energy_scale()``, before the guard stops the run; None to check finiteness only.
      grab_radius: how near (metres) the mouse must be to a particle to grab it.
      KEYS: the lesson's own keys in the window, in words ("c: crash"); see :meth:`key`.
      REPORT_QUICK_SKIP: presets too heavy for ``sandbox report --quick`` and the README pictures.
      GALLERY_FRAMES: {preset: frames} for presets the gallery renders longer or shorter.
      RENDER_BENCH: True on the one lesson whose whole render ``sandbox bench core`` times (a
        small, quick scene: the figure is the sandbox's own overhead, not a technique's cost).

    A 3D lesson (positions (N, 3), y up) sets instead of ``view``:
      camera: the :class:`sandbox.view3d.Camera` its view starts from (often
        ``Camera.fit(bounds)``); None for a 2D lesson, which is how the renderer and the window
        tell the two apart.
      bounds: ((xmin, ymin, zmin), (xmax, ymax, zmax)) in metres, where the scene lives.
      ground_y: the height of the ground plane drawn (with shadows), or None for none.
    and draws in :meth:`draw3d`.
    """

    lesson = "?"
    PARAMS = ()
    PRESETS = {"default": {}}
    PRESET_DOCS = {}
    METRICS = {"time": "simulated seconds"}
    view = (-1.0, -1.0, 1.0, 1.0)
    energy_growth = None
    grab_radius = 0.05
    KEYS = ""
    REPORT_QUICK_SKIP = ()
    GALLERY_FRAMES = {}
    RENDER_BENCH = False
    camera = None
    bounds = None
    ground_y = None

    def __init__(self, scene="default", **overrides):
        ensure_init()
        self.preset = scene
        self.p = _params.resolve(self.PARAMS, self.PRESETS, scene, overrides, self.lesson)
        self.validate(self.p)
        self.fields = []
        self.drag_index = -1
        self.drag_target = np.zeros(2)
        self.build()
        self.reset()

    # -- what a lesson writes -------------------------------------------------------------
    def validate(self, p):
        """Check combinations of parameters; raise ParamError. Runs before anything is allocated."""

    def build(self):
        """Allocate the arrays this scene's parameters need (through :meth:`array`)."""

    def initialize(self):
        """Write the initial state into the arrays."""

    def substep(self):
        """Advance the state by one substep of ``p.dt``."""
        raise NotImplementedError

    def advance(self):
        """Advance one frame: ``p.substeps`` substeps of ``p.dt``; returns the simulated seconds."""
        for _ in range(self.p.substeps):
            self.substep()
        return self.p.substeps * self.p.dt

    def measure(self):
        """The lesson's metrics of the current state, as {name: float} (``time`` is added)."""
        return {}

    def state(self):
        """The state as NumPy arrays; ``"x"`` is (N, 2) positions and ``"v"`` velocities."""
        raise NotImplementedError

    def draw(self, canvas):
        """Draw the current state onto a :class:`sandbox.canvas.Canvas`."""

    def draw3d(self, view):
        """A 3D lesson draws the current state onto a :class:`sandbox.view3d.View3D`."""

    def energy_scale(self):
        """The energy that the guard's growth bound is measured in (J); positive."""
        return max(abs(self._reference_energy or 0.0), 1e-12)

    def stability_limit(self):
        """The stability limit the parameters are judged against: a :class:`sandbox.guard.Limit`
        (which knows whether it holds, so that the guard's message can say so), words, or None."""
        return None

    def accepted(self):
        """Called after each frame the guard let through: where a lesson estimates its stability
        limit from the state, the state to estimate it from."""

    def key(self, key):
        """A key pressed in the window that the window does not use itself: one character in lower
        case, or "left", "right", "up", "down" for the arrows; return True if the lesson acted."""
        return False

    def positions(self):
        """The positions that the mouse can grab, (N, 2), or (N, 3) in a 3D lesson."""
        return self.state()["x"]

    # -- what the base class does ------------------------------------------------------------
    def array(self, name, shape, dtype="float"):
        """A Taichi ndarray of ``shape`` whose elements are ``dtype`` ("float", "int", "vec2",
        "mat2", ...; floats in the runtime's precision), recorded for ``sandbox info``."""
        scalar = float_dtype() if dtype in ("float",) + tuple(k for k in _VECTORS if not k.startswith("i")) \
            else ti.i32 if dtype.startswith("i") else _SCALARS[dtype]
        if dtype in _VECTORS:
            dims = _VECTORS[dtype]
            element = ti.types.vector(dims[0], scalar) if len(dims) == 1 else ti.types.matrix(*dims, scalar)
            count = int(np.prod(dims))
        else:
            element, count = scalar, 1
        shape = (shape,) if isinstance(shape, (int, np.integer)) else tuple(int(s) for s in shape)
        nbytes = int(np.prod(shape)) * count * (8 if scalar in (ti.f64, ti.i64) else 1 if scalar == ti.u8 else 4)
        arr = ti.ndarray(dtype=element, shape=shape)
        self.fields.append({"name": name, "shape": shape, "dtype": dtype, "bytes": nbytes})
        return arr

    def reallocate(self, name, shape, dtype="float"):
        """A new array in place of the one called ``name`` (the old one is dropped from the record):
        for a lesson that finds, while it runs, that it needs more room."""
        self.fields = [f for f in self.fields if f["name"] != name]
        return self.array(name, shape, dtype)

    def allocated_bytes(self):
        return sum(f["bytes"] for f in self.fields)

    def reset(self):
        """Back to the initial state of the preset (the window's r key)."""
        self.frame = 0
        self.time = 0.0
        self.drag_index = -1
        self._metrics = None
        self.initialize()
        self.state_changed()

    def step(self, checked=True):
        """Advance one frame and run the instability guard on it. While the mouse drags, the
        mouse does work on the scene: only finiteness is checked then, and the energy growth is
        measured afresh from the moment of release. ``checked=False`` skips the guard (graders
        diagnose a wrong formula rather than just stop it)."""
        self.time += self.advance()
        self.frame += 1
        self._metrics = None
        if checked:
            guard.check(self, self.metrics(), None if self.drag_index >= 0 else self._reference_energy)
            self.accepted()

    @property
    def reference_energy(self):
        """The energy.total that the guard measures growth from (the start, or the last
        :meth:`state_changed`); None where the lesson reports no total energy."""
        return self._reference_energy

    def state_changed(self, rebase_energy=True):
        """Call after writing the state from outside the integrator (a test, a lesson's
        ``set_state``): forgets the cached metrics and, with ``rebase_energy``, makes the guard
        measure energy growth from the new state."""
        self._metrics = None
        if rebase_energy:
            self._reference_energy = None
            self._reference_energy = self.metrics().get("energy.total")

    def run(self, frames, progress=None):
        """Step ``frames`` frames; returns a :class:`Recording` of the metrics of every frame
        (frame 0 is the initial state). ``progress(i, frames)`` is called after each frame."""
        if isinstance(frames, bool) or not isinstance(frames, int) or frames < 0:
            raise ParamError(f"frames={frames!r} is not allowed; give an integer >= 0")
        rec = Recording(self.lesson, self.preset)
        rec.append(self.frame, self.metrics())
        for i in range(frames):
            self.step()
            rec.append(self.frame, self.metrics())
            if progress:
                progress(i + 1, frames)
        return rec

    def run_unchecked(self, frames):
        """Advance ``frames`` frames without per-frame metrics (for timing); the guard checks the
        last frame only."""
        for _ in range(frames):
            self.step(checked=False)
        guard.check(self, self.metrics(), self._reference_energy)

    def metrics(self):
        """The metrics of the current frame, {name: float}; ``time`` always among them."""
        if self._metrics is None:
            self._metrics = {"time": float(self.time), **{k: float(v) for k, v in self.measure().items()}}
        return dict(self._metrics)

    def set_param(self, name, value):
        """Change an interactive parameter of a running scene (the window's sliders)."""
        spec = {p.name: p for p in self.PARAMS}.get(name)
        if spec is None:
            raise ParamError(f"unknown parameter {name!r} for lesson {self.lesson}")
        if not spec.interactive:
            raise ParamError(f"{name} is not interactive in lesson {self.lesson}: load the scene again to change it")
        values = self.p.as_dict()
        values[name] = spec.check(value, self.lesson)
        candidate = _params.Values(values)
        self.validate(candidate)
        self.p = candidate
        self._metrics = None

    def grab(self, pos):
        """Grab the particle nearest to ``pos`` (metres) if within ``grab_radius``; its index or None."""
        x = np.asarray(self.positions(), dtype=np.float64)
        if len(x) == 0:
            return None
        dist = np.linalg.norm(x - np.asarray(pos, dtype=np.float64), axis=1)
        i = int(np.argmin(dist))
        if dist[i] > self.grab_radius:
            return None
        self.drag_index = i
        self.drag_target = np.array(pos, dtype=np.float64)
        return i

    def drag(self, pos):
        """Move the grabbed particle's target to ``pos``; the lesson pulls the particle there."""
        if self.drag_index >= 0:
            self.drag_target = np.array(pos, dtype=np.float64)

    def release(self):
        """Let go of the grabbed particle; the guard's energy reference restarts from here."""
        if self.drag_index >= 0:
            self.drag_index = -1
            self.state_changed()

    def _repr_png_(self):
        """The current frame as PNG bytes: how Jupyter shows a scene (see sandbox/notebook.py)."""
        from .notebook import frame_png
        return frame_png(self)

    def describe(self):
        """What ``sandbox info`` prints about this scene, as a dict."""
        return {"lesson": self.lesson, "scene": self.preset, "params": self.p.as_dict(),
                "fields": list(self.fields), "bytes": self.allocated_bytes(), "runtime": settings()}


_registry = {}


def register(name):
    """Class decorator: register a Scene subclass as lesson ``name``."""
    def deco(cls):
        if "default" not in cls.PRESETS:
            raise TypeError(f"lesson {name}: PRESETS must contain 'default'")
        cls.lesson = name
        _registry[name] = cls
        return cls
    return deco
