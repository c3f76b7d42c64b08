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
  a parameter with choices gets a slider over their index. The sliders are ti.GUI's widgets, in a
  panel of their own right of the canvas (ti.GUI draws them at the window's top right corner, so
  the window is that much wider); the canvas is at least as tall as the sliders. Cursor positions
  map to the canvas part of the window only; a click on the panel grabs nothing.
- The overlay is light text on a translucent dark shade blended into the image behind it. Its
  worst background is white (the shade is lightest there), and even there the text has a WCAG 2
  contrast ratio above 4.5:1, so it is legible on every lesson's background.
- A button release is applied after the frame's step, so a drag that ends within one frame still
  brings the particle to where the button was let go.
- An ``InstabilityError`` pauses the window and shows its message (r resets, space tries on);
  with ``frames`` (the tests' mode) it is raised instead.
- ``state_out`` is written when the window closes normally, not after an error.
"""
import math
import os
import sys
import textwrap
import time
from collections import deque

import numpy as np
import taichi as ti

from .errors import InstabilityError, ParamError, SandboxError

PANEL_WIDTH, SLIDER_HEIGHT = 200, 40   # ti.GUI's widget panel: 200 px wide, 40 px per slider
PANEL_COLOR = (0.22, 0.22, 0.24)       # the slider panel's background (ti.GUI's sliders are light grey)
FONT, LINE = 15, 18                    # overlay font size and line spacing, pixels
MARGIN = 4                             # overlay text's distance from the edges of its shade, pixels
TEXT, ALERT = 0xF2F2F2, 0xFFB4B4       # overlay colours: metrics, messages (light, for the shade)
SHADE, SHADE_ALPHA = (0.08, 0.08, 0.10), 0.8  # the overlay's shade: this colour at this opacity
SLIDER_SPAN = 4.0                      # slider half-span, in units of max(|value|, 1)
CHAR_WIDTH = 7                         # at least the mean width of a character at FONT, pixels
ARROWS = (ti.GUI.LEFT, ti.GUI.RIGHT, ti.GUI.UP, ti.GUI.DOWN)  # passed on as "left", "right", ...
KEYS_HELP = "drag: mouse   space: pause   s: step   r: reset   q: quit"
# ti.GUI's font has ASCII only: what messages write otherwise, spelled out.
ASCII = str.maketrans({"·": "*", "×": "x", "²": "^2", "³": "^3", "≤": "<=", "≥": ">=", "≈": "~",
                       "±": "+/-", "–": "-", "—": "-", "−": "-", "ω": "w", "Δ": "d", "μ": "mu",
                       "ρ": "rho", "λ": "lambda", "α": "alpha", "β": "beta", "θ": "theta",
                       "←": "left", "→": "right", "↑": "up", "↓": "down"})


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
    # An X11 display is needed on Linux only: macOS and Windows open windows of their own.
    if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
        raise _no_window(scene, "DISPLAY is not set")

    from .render import MAX_SIZE
    sliders = sum(1 for p in scene.PARAMS if p.interactive)
    panel = PANEL_WIDTH if sliders else 0
    if scene.camera is not None:  # a 3D lesson: its view, orbited and zoomed by the mouse
        from .window3d import ASPECT, Window3D as window_class, view_for
        height = max(1, round(size * ASPECT), SLIDER_HEIGHT * sliders)
        canvas = view_for(scene, (size, min(MAX_SIZE, height)))
    else:
        window_class = Window
        xmin, ymin, xmax, ymax = scene.view
        height = max(1, round(size * (ymax - ymin) / (xmax - xmin)), SLIDER_HEIGHT * sliders)
        canvas = Canvas((size, min(MAX_SIZE, height)), scene.view)
    # Taichi logs its own line when the window fails; ours, raised below, is the one to read.
    level = next(lv for lv in (ti.TRACE, ti.DEBUG, ti.INFO, ti.WARN, ti.ERROR, ti.CRITICAL)
                 if ti.is_logging_effective(lv))
    ti.set_logging_level(ti.CRITICAL)
    try:
        gui = ti.GUI(f"sandbox: {scene.lesson}/{scene.preset}", res=(canvas.width + panel, canvas.height),
                     background_color=0xFFFFFF)
    except RuntimeError:
        raise _no_window(scene, f"no window could be opened on DISPLAY={os.environ.get('DISPLAY')}") from None
    finally:
        ti.set_logging_level(level)
    with gui:
        window_class(scene, gui, canvas).run(frames)
    if state_out is not None:
        from .atomic import Staged
        with Staged() as out:
            with out.open(state_out, binary=True) as f:
                np.savez(f, **scene.state())
            out.commit()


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
        self.frame_ms = deque(maxlen=10)  # work per frame (step and draw), last 10 frames
        self.image = None  # what the window shows: the canvas, then the slider panel (see show_frame)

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
            self.frame_ms.append(1000.0 * (time.perf_counter() - start))
            self.show_frame()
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

    def cursor_pixel(self, pos):
        """Canvas pixel coordinates of a ti.GUI cursor position (fractions of the whole window, y up)."""
        width, height = self.gui.res
        return pos[0] * width, pos[1] * height

    def world(self, pos):
        """World point (metres) of a ti.GUI cursor position."""
        return self.canvas.pixel_to_world(*self.cursor_pixel(pos))

    def in_panel(self, pos):
        """Whether a ti.GUI cursor position lies on the slider panel, right of the canvas."""
        return self.cursor_pixel(pos)[0] >= self.canvas.width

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

    def overlay_text(self):
        """The overlay as (lines at the top, colour of each, keys line at the bottom): metrics,
        then a message (instability, refused value) wrapped to the canvas after a blank line."""
        lines = self.overlay_lines()
        colors = [TEXT] * len(lines)
        if self.message:
            text = self.message.translate(ASCII).encode("ascii", "replace").decode()
            wrapped = textwrap.wrap(text, max(20, (self.canvas.width - 2 * MARGIN) // CHAR_WIDTH))
            lines += [""] + wrapped
            colors += [ALERT] * (1 + len(wrapped))
        keys = KEYS_HELP + (f"   {self.scene.KEYS.translate(ASCII)}" if self.scene.KEYS else "")
        return lines, colors, keys

    def show_frame(self):
        """Show the canvas beside the slider panel, with the overlay's text on its shades."""
        width, height = self.gui.res
        if self.image is None:
            self.image = np.empty((width, height, 3), np.float32)
            self.image[self.canvas.width:] = PANEL_COLOR
        self.image[:self.canvas.width] = self.canvas.image.to_numpy()
        lines, colors, keys = self.overlay_text()
        keys_font = FONT - 2
        # Shades first (rows counted from the top; the image's j counts from the bottom).
        top_rows = 2 * MARGIN + LINE * len(lines)
        shade(self.image, max(map(len, lines)) * CHAR_WIDTH + 2 * MARGIN, height - top_rows, height)
        shade(self.image, len(keys) * CHAR_WIDTH * keys_font // FONT + 2 * MARGIN, 0, 2 * MARGIN + LINE)
        self.gui.set_image(self.image)
        for i, (line, color) in enumerate(zip(lines, colors)):
            self.gui.text(line, (MARGIN / width, 1.0 - (MARGIN + i * LINE) / height), FONT, color)
        self.gui.text(keys, (MARGIN / width, (MARGIN + LINE) / height), keys_font, TEXT)
        self.gui.show()


def shade(image, width, j0, j1):
    """Darken columns [0, width) and rows j0 <= j < j1 of an (x, y, RGB) image: the overlay's
    shade composited over it, image = (1 - SHADE_ALPHA) image + SHADE_ALPHA SHADE."""
    region = image[:min(width, image.shape[0]), max(j0, 0):j1]
    region *= 1.0 - SHADE_ALPHA
    region += SHADE_ALPHA * np.asarray(SHADE, np.float32)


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
