"""The interactive window of ``sandbox play``: the scene's off-screen canvas shown with ``ti.GUI``.

Sliders for the parameters marked interactive, mouse dragging of particles, keys and a small text
overlay of live metrics (see DESIGN.md, "Rendering"):

    left button   grab the particle under the cursor, drag it, let it go
    space         pause / resume            s   one frame while paused
    r             reset to the initial state of the preset
    q, Esc        quit

Choices made here:
- The window is ``size`` pixels wide with the aspect of the scene's ``view`` when it opens; the view
  stays fixed while it runs, even where a lesson's view depends on a slider.
- A slider spans the parameter's declared range, but at most 4·max(|value|, 1) either side of the
  value the window opened with (an open end moves in by one step). Ints and bools get whole steps;
  a parameter with choices gets a slider over their index. The sliders are ti.GUI's widgets, drawn
  over the top right corner of the image; a click there moves a slider and grabs nothing.
- A button release is applied after the frame's step, so a drag that ends within one frame still
  brings the particle to where the button was let go.
- An ``InstabilityError`` pauses the window and shows its message (r resets, space tries on);
  with ``frames`` (the tests' mode) it is raised instead.
- ``state_out`` is written when the window closes normally, not after an error.
"""
import math
import os
import textwrap
import time
from collections import deque

import numpy as np
import taichi as ti

from .errors import InstabilityError, ParamError, SandboxError

PANEL_WIDTH, SLIDER_HEIGHT = 200, 40   # ti.GUI's widget panel: 200 px wide, 40 px per slider
FONT, LINE = 15, 18                    # overlay font size and line spacing, pixels
TEXT, ALERT = 0x202020, 0xB00020       # overlay colours: metrics, messages
SLIDER_SPAN = 4.0                      # slider half-span, in units of max(|value|, 1)
CHAR_WIDTH = 8                         # about the width of a character of the overlay, pixels
ARROWS = (ti.GUI.LEFT, ti.GUI.RIGHT, ti.GUI.UP, ti.GUI.DOWN)  # passed on as "left", "right", ...
KEYS_HELP = "drag: mouse   space: pause   s: step   r: reset   q: quit"
# ti.GUI's font has ASCII only: what messages write otherwise, spelled out.
ASCII = str.maketrans({"·": "*", "×": "x", "²": "^2", "³": "^3", "≤": "<=", "≥": ">=", "≈": "~",
                       "±": "+/-", "–": "-", "—": "-", "−": "-", "ω": "w", "Δ": "d", "μ": "mu",
                       "ρ": "rho", "λ": "lambda", "α": "alpha", "β": "beta", "θ": "theta"})


def play(scene, size=640, frames=None, state_out=None):
    """Show ``scene`` in an interactive window until it is closed (q, Esc or the close button).

    size: window width in pixels (>= 16); the height follows the aspect of ``scene.view``.
    frames: quit after this many displayed frames (tests); instabilities are then raised.
    state_out: path of an ``.npz`` file that receives ``scene.state()`` when the window closes.
    Raises :class:`SandboxError` where no window can be opened (no display).
    """
    from .canvas import Canvas

    _check_int("size", size, 16)
    if frames is not None:
        _check_int("frames", frames, 1)
    if not os.environ.get("DISPLAY"):
        raise _no_window(scene, "DISPLAY is not set")
    if scene.camera is not None:  # a 3D lesson: its view, orbited and zoomed by the mouse
        from .window3d import Window3D as window_class, view_for
        canvas = view_for(scene, size)
    else:
        window_class = Window
        xmin, ymin, xmax, ymax = scene.view
        canvas = Canvas((size, max(1, round(size * (ymax - ymin) / (xmax - xmin)))), scene.view)
    # Taichi logs its own line when the window fails; ours, raised below, is the one to read.
    level = next(lv for lv in (ti.TRACE, ti.DEBUG, ti.INFO, ti.WARN, ti.ERROR, ti.CRITICAL)
                 if ti.is_logging_effective(lv))
    ti.set_logging_level(ti.CRITICAL)
    try:
        gui = ti.GUI(f"sandbox: {scene.lesson}/{scene.preset}", res=(canvas.width, canvas.height),
                     background_color=0xFFFFFF)
    except RuntimeError:
        raise _no_window(scene, f"no window could be opened on DISPLAY={os.environ['DISPLAY']}") from None
    finally:
        ti.set_logging_level(level)
    with gui:
        window_class(scene, gui, canvas).run(frames)
    if state_out is not None:
        np.savez(state_out, **scene.state())


def _check_int(name, value, low):
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ParamError(f"{name}={value!r} is not allowed; give an integer >= {low}")


def _no_window(scene, why):
    return SandboxError(f"cannot open the interactive window: {why}; render off-screen instead: "
                        f"sandbox render {scene.lesson} --scene {scene.preset}")


class Window:
    """The state of one open window: sliders, pause, drag and the overlay; :meth:`run` loops."""

    def __init__(self, scene, gui, canvas):
        self.scene, self.gui, self.canvas = scene, gui, canvas
        self.sliders = [Slider(gui, p, scene.p[p.name]) for p in scene.PARAMS if p.interactive]
        self.paused = False
        self.quit = False
        self.dragging = False
        self.release_pending = False
        self.message = None
        self.frame_ms = deque(maxlen=10)  # work per frame (step, draw, copy), last 10 frames

    def run(self, frames=None):
        """Loop until quit, or for ``frames`` displayed frames (then instabilities are raised)."""
        shown = 0
        while self.gui.running and (frames is None or shown < frames):
            single = self.handle_events()
            if self.quit:
                break
            self.apply_sliders()
            start = time.perf_counter()
            if not self.paused or single:
                self.step(raise_instability=frames is not None)
            if self.release_pending:
                self.scene.release()
                self.release_pending = False
            self.draw_scene()
            self.gui.set_image(self.canvas.image.to_numpy())
            self.frame_ms.append(1000.0 * (time.perf_counter() - start))
            self.draw_overlay()
            self.gui.show()
            shown += 1

    def draw_scene(self):
        """The scene's current state into the canvas."""
        self.canvas.clear()
        self.scene.draw(self.canvas)

    def view_event(self, e):
        """An event that moves the view rather than the scene (3D: orbit, zoom); True if used."""
        return False

    def step(self, raise_instability):
        """One frame of the simulation; an instability pauses the window (or is raised)."""
        try:
            self.scene.step()
        except InstabilityError as e:
            if raise_instability:
                raise
            self.paused = True
            self.message = f"instability: {e}"

    def handle_events(self):
        """Apply this frame's keys and mouse events; returns True when s asked for one step."""
        single = False
        for e in self.gui.get_events():
            if self.view_event(e):
                continue
            key = e.key.lower() if len(e.key) == 1 else e.key  # Shift+Q arrives as "Q"
            if e.type == ti.GUI.PRESS:
                if key in ("q", ti.GUI.ESCAPE, ti.GUI.EXIT):
                    self.quit = True
                elif key == ti.GUI.SPACE:
                    self.paused = not self.paused
                    if not self.paused:
                        self.message = None
                elif key == "s":
                    single = self.paused
                elif key == "r":
                    self.scene.reset()
                    self.dragging = self.release_pending = False
                    self.message = None
                elif key == ti.GUI.LMB and not self.in_panel(e.pos):
                    self.dragging = self.scene.grab(self.world(e.pos)) is not None
                    self.release_pending = False
                elif len(key) == 1 or key in ARROWS:
                    self.scene.key(key.lower())
            elif e.type == ti.GUI.MOTION and self.dragging:
                self.scene.drag(self.world(e.pos))
            elif e.type == ti.GUI.RELEASE and key == ti.GUI.LMB and self.dragging:
                self.scene.drag(self.world(e.pos))
                self.dragging = False
                self.release_pending = True
        return single

    def world(self, pos):
        """World point (metres) of a ti.GUI cursor position (fractions of the window, y up)."""
        return self.canvas.cursor_to_world(*pos)

    def in_panel(self, pos):
        """Whether a ti.GUI cursor position lies on the slider panel (top right corner)."""
        u, v = pos
        return (u >= 1.0 - PANEL_WIDTH / self.canvas.width
                and v >= 1.0 - SLIDER_HEIGHT * len(self.sliders) / self.canvas.height)

    def apply_sliders(self):
        """Pass moved sliders to ``scene.set_param``; a refused value is shown and undone."""
        for slider in self.sliders:
            value = slider.moved()
            if value is None:
                continue
            try:
                self.scene.set_param(slider.param.name, value)
            except ParamError as e:
                slider.set(self.scene.p[slider.param.name])
                self.message = str(e)

    def overlay_lines(self):
        """The overlay's text: time, energy.total, the lesson's other metrics, frame time."""
        metrics = self.scene.metrics()
        lines = [f"t = {metrics['time']:.3f} s"]
        if "energy.total" in metrics:
            lines.append(f"energy.total = {metrics['energy.total']:.6g} J")
        # The lesson's own measures (errors, counts); energy and momentum parts would crowd it.
        own = [k for k in metrics if k != "time" and not k.startswith(("energy.", "momentum."))]
        lines += [f"{k} = {metrics[k]:.4g}" for k in own[:4]]
        if self.frame_ms:
            lines.append(f"frame {sum(self.frame_ms) / len(self.frame_ms):.1f} ms")
        if self.paused:
            lines.append("paused")
        return lines

    def draw_overlay(self):
        """Metrics top left, a message (instability, refused value) below them, keys at the bottom."""
        height = self.canvas.height
        lines = self.overlay_lines()
        for i, line in enumerate(lines):
            self.gui.text(line, (0.01, 1.0 - (4 + i * LINE) / height), FONT, TEXT)
        if self.message:
            text = self.message.translate(ASCII).encode("ascii", "replace").decode()
            beside_panel = (self.canvas.width - PANEL_WIDTH) // CHAR_WIDTH - 1
            for i, line in enumerate(textwrap.wrap(text, max(20, beside_panel)), start=len(lines) + 1):
                self.gui.text(line, (0.01, 1.0 - (4 + i * LINE) / height), FONT, ALERT)
        keys = KEYS_HELP + (f"   {self.scene.KEYS}" if self.scene.KEYS else "")
        self.gui.text(keys, (0.01, (4 + LINE) / height), FONT - 2, TEXT)


class Slider:
    """A ti.GUI slider for one interactive parameter, converting values both ways."""

    def __init__(self, gui, param, value):
        self.param = param
        if param.choices:
            self.low, self.high, step = 0, len(param.choices) - 1, 1
        elif param.kind is bool:
            self.low, self.high, step = 0, 1, 1
        else:
            self.low, self.high, step = slider_range(param, value)
        self.widget = gui.slider(param.name, self.low, self.high, step)
        self.set(value)

    def set(self, value):
        """Put the slider at a parameter value."""
        self.widget.value = self.param.choices.index(value) if self.param.choices else float(value)
        self.last = self.widget.value

    def moved(self):
        """The parameter value of the slider if it moved since the last call, else None."""
        x = self.widget.value
        if x == self.last:
            return None
        self.last = x
        x = min(max(x, self.low), self.high)  # the widget holds f32: keep f64 bounds exact
        if self.param.choices:
            return self.param.choices[round(x)]
        if self.param.kind is bool:
            return x >= 0.5
        return round(x) if self.param.kind is int else x


def slider_range(param, value):
    """(low, high, step) of a numeric parameter's slider: its declared range, cut to at most
    SLIDER_SPAN·max(|value|, 1) either side of ``value``; an open end moves in by one step
    (1 for ints, 1/200 of the range for floats: about a pixel of the 200-pixel slider)."""
    span = SLIDER_SPAN * max(abs(value), 1.0)
    low = value - span if param.low is None else max(param.low, value - span)
    high = value + span if param.high is None else min(param.high, value + span)
    if param.kind is int:
        low, high, step = math.ceil(low), math.floor(high), 1
    else:
        step = (high - low) / 200
    if param.low_open and low == param.low:
        low += step
    if param.high_open and high == param.high:
        high -= step
    return low, high, step
