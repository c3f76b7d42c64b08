"""The interactive window for real: ``sandbox play`` on an Xvfb display, driven by xdotool.

Each test starts its own Xvfb server and runs the window in a subprocess (its own f32 runtime) on
nine particles at rest at the origin; it waits until the window shows frames, drags a particle,
pauses and single-steps, resets or moves a slider with xdotool, quits with q and checks the final
state that ``--state-out`` wrote. The overlay's contrast is measured on a screenshot: Xvfb keeps
its screen in an XWD file (``-fbdir``), read here with NumPy. Without a display, ``sandbox play``
must exit with code 2 and one line.
"""
import math
import os
import select
import shutil
import struct
import subprocess
import sys
import time

import numpy as np
import pytest

import sandbox
from sandbox.params import Param
from sandbox.window import PANEL_WIDTH, SHADE, SHADE_ALPHA, TEXT, ALERT, slider_range

needs_x = pytest.mark.skipif(not (shutil.which("Xvfb") and shutil.which("xdotool")),
                             reason="needs Xvfb and xdotool on PATH (Debian: apt-get install xvfb xdotool)")

# Nine particles at rest at the origin: no gravity, no launch speed.
SCENE = ["particles", "--scene", "projectile", "--set", "gravity=0", "--set", "speed=0"]
SIZE = 480


def sandbox_command(*args):
    return [sys.executable, "-m", "sandbox.cli", *map(str, args)]


@pytest.fixture
def display(tmp_path):
    """A fresh Xvfb server on a free display number, as DISPLAY's value; killed afterwards.

    ``-displayfd`` makes Xvfb pick the number and write it once it accepts connections; with
    ``-fbdir`` its screen is the file tmp_path/Xvfb_screen0 (see :func:`screenshot`)."""
    read, write = os.pipe()
    xvfb = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0", "1024x768x24",
                             "-nolisten", "tcp", "-fbdir", str(tmp_path)], pass_fds=(write,),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write)
    try:
        number = b""
        deadline = time.monotonic() + 20
        while not number.endswith(b"\n"):
            ready, _, _ = select.select([read], [], [], max(0.0, deadline - time.monotonic()))
            chunk = os.read(read, 16) if ready else b""
            if not chunk:
                pytest.fail("Xvfb did not start within 20 s")
            number += chunk
        yield f":{number.decode().strip()}"
    finally:
        os.close(read)
        xvfb.kill()
        xvfb.wait()


def xdotool(env, *args):
    return subprocess.run(["xdotool", *map(str, args)], env=env, capture_output=True, text=True,
                          timeout=20).stdout


def wait_for_frames(proc, env, title, timeout=60):
    """The window id once its title shows ti.GUI's FPS count: ten frames shown, kernels compiled."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"sandbox play exited with {proc.returncode} before showing a window:\n"
                        f"{proc.stderr.read()}")
        found = xdotool(env, "search", "--name", f"^{title} \\(.* FPS\\)$").split()
        if found:
            return found[0]
        time.sleep(0.2)
    pytest.fail(f"no window {title!r} showed frames within {timeout} s")


def play_and_drive(display, tmp_path, actions, look=None):
    """Run the window on ``display``, wait for frames, run ``actions(wid, pixel)`` (it returns the
    xdotool arguments; ``pixel(x, y)`` is the window pixel of a world point), then ``look(width,
    height)`` where given (the window's size: the screen is still showing it), quit with q; returns
    the final state from ``--state-out``. Keys go to the window under the pointer (there is no
    window manager to give it the focus), so the actions move the pointer there first. The canvas
    is the window's left SIZE pixels; the sliders' panel lies right of it."""
    view = sandbox.load("particles", scene="projectile", gravity=0.0, speed=0.0).view
    env = dict(os.environ, DISPLAY=display)
    state = tmp_path / "state.npz"
    # --frames is a safety net: q ends the run long before.
    proc = subprocess.Popen(sandbox_command("play", *SCENE, "--size", SIZE, "--frames", 3000,
                                            "--state-out", state),
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        wid = wait_for_frames(proc, env, "sandbox: particles/projectile")
        geometry = dict(line.split("=") for line in xdotool(env, "getwindowgeometry", "--shell", wid).split())
        width, height = int(geometry["WIDTH"]), int(geometry["HEIGHT"])
        assert width == SIZE + PANEL_WIDTH

        # The view fitted uniformly and centred in the canvas; X counts rows from the top.
        xmin, ymin, xmax, ymax = view
        scale = min(SIZE / (xmax - xmin), height / (ymax - ymin))

        def pixel(x, y):
            px = (x - 0.5 * (xmin + xmax)) * scale + 0.5 * SIZE
            py = (y - 0.5 * (ymin + ymax)) * scale + 0.5 * height
            return math.floor(px), height - 1 - math.floor(py)

        xdotool(env, *actions(wid, pixel), "sleep", 0.5)
        if look:
            look(width, height)
        xdotool(env, "key", "q")
        _, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, stderr
    with np.load(state) as final:
        assert final["x"].shape == (9, 2)
        return dict(final)


def only_one_at(x, point):
    """Whether exactly one particle lies within 3 pixels of ``point`` (the cursor is exact to one)
    and all the others are still at the origin."""
    near = np.linalg.norm(x - point, axis=1) < 0.05
    return near.sum() == 1 and np.abs(x[~near]).max() < 1e-6


# Both points lie clear of the overlay in the canvas's corners.
A, B = (2.0, -2.0), (3.0, -1.0)


@needs_x
def test_drag_a_particle_with_the_mouse(display, tmp_path):
    x = play_and_drive(display, tmp_path, lambda wid, pixel: (
        "mousemove", "--window", wid, *pixel(0.0, 0.0), "mousedown", 1, "sleep", 0.3,
        "mousemove", "--window", wid, *pixel(1.0, -1.0), "sleep", 0.3,
        "mousemove", "--window", wid, *pixel(*A), "sleep", 0.3, "mouseup", 1))["x"]
    assert only_one_at(x, A), x


@needs_x
def test_paused_the_drag_waits_for_a_single_step_and_the_overlay_is_legible(display, tmp_path):
    # Paused, s steps one frame: the particle reaches A; moved on to B it waits for the next step.
    # The paused window is also a still screenshot: the overlay's text against its shade on the
    # particles' light background (A and B lie clear of both shades).
    ratios = []

    def look(width, height):
        screen = screenshot(tmp_path)
        # The window: everything not in the root window's colour (the screen's far corner).
        rows, cols = np.nonzero(np.any(screen != screen[-1, -1], axis=2))
        window = screen[rows.max() + 1 - height:rows.max() + 1, cols.max() + 1 - width:cols.max() + 1]
        ratios.extend(overlay_contrast(window, height))

    x = play_and_drive(display, tmp_path, lambda wid, pixel: (
        "mousemove", "--window", wid, *pixel(0.0, 0.0), "key", "space", "sleep", 0.2,
        "mousedown", 1, "sleep", 0.2,
        "mousemove", "--window", wid, *pixel(*A), "sleep", 0.3, "key", "s", "sleep", 0.3,
        "mousemove", "--window", wid, *pixel(*B), "sleep", 0.3, "mouseup", 1), look)["x"]
    assert only_one_at(x, A), x
    print(f"overlay contrast on the screenshot: metrics {ratios[0]:.2f}:1, keys {ratios[1]:.2f}:1")
    assert min(ratios) >= 4.5, ratios


@needs_x
def test_r_resets_the_scene(display, tmp_path):
    # One particle dragged to A, r puts it back to the origin; one dragged to B stays there.
    x = play_and_drive(display, tmp_path, lambda wid, pixel: (
        "mousemove", "--window", wid, *pixel(0.0, 0.0), "mousedown", 1, "sleep", 0.2,
        "mousemove", "--window", wid, *pixel(*A), "sleep", 0.3, "mouseup", 1, "sleep", 0.2,
        "key", "r", "sleep", 0.2,
        "mousemove", "--window", wid, *pixel(0.0, 0.0), "mousedown", 1, "sleep", 0.2,
        "mousemove", "--window", wid, *pixel(*B), "sleep", 0.3, "mouseup", 1))["x"]
    assert only_one_at(x, B), x


@needs_x
def test_a_slider_sets_its_parameter(display, tmp_path):
    # The first slider is gravity's, at the top of the panel right of the canvas: from the value 0
    # it spans [0, 4] m/s². A click at its middle sets about 2 m/s², and the particles fall from rest.
    final = play_and_drive(display, tmp_path, lambda wid, pixel: (
        "mousemove", "--window", wid, SIZE + PANEL_WIDTH // 2, 20, "click", 1, "sleep", 0.5))
    x, v = final["x"].astype(float), final["v"].astype(float)
    assert np.all(x[:, 0] == 0.0) and np.all(x[:, 1] < -0.01), x
    # From rest under constant g: v² = 2 g |y| (Verlet's velocity is exact for it, to O(1/n²)).
    assert v[:, 1] ** 2 / (2 * np.abs(x[:, 1])) == pytest.approx(np.full(9, 2.0), abs=0.1)


def screenshot(tmp_path):
    """The Xvfb screen as (rows, columns, RGB) uint8, read from the XWD file that ``-fbdir`` keeps:
    a big-endian header of CARD32s (its size, ..., bytes per line at 12, colour masks at 14-16,
    colour count at 19), the colours (12 bytes each), then 32-bit pixels in LSB-first order."""
    data = (tmp_path / "Xvfb_screen0").read_bytes()
    header = struct.unpack(">25I", data[:100])
    size, depth, width, height = header[0], header[3], header[4], header[5]
    bits, row_bytes, masks, colours = header[11], header[12], header[14:17], header[19]
    assert (depth, bits, header[7], masks) == (24, 32, 0, (0xFF0000, 0xFF00, 0xFF)), header
    pixels = np.frombuffer(data, np.uint8, count=row_bytes * height, offset=size + 12 * colours)
    return pixels.reshape(height, row_bytes // 4, 4)[:, :width, 2::-1]  # B, G, R, pad -> R, G, B


def relative_luminance(rgb):
    """WCAG 2 relative luminance of sRGB colours (uint8, last axis RGB):
    L = 0.2126 R + 0.7152 G + 0.0722 B of the linear channels, c/12.92 up to 0.04045, else
    ((c + 0.055)/1.055)^2.4."""
    c = np.asarray(rgb, float) / 255.0
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return linear @ np.array([0.2126, 0.7152, 0.0722])


def contrast_ratio(a, b):
    """WCAG 2 contrast ratio (L_lighter + 0.05) / (L_darker + 0.05) of two luminances."""
    return (max(a, b) + 0.05) / (min(a, b) + 0.05)


def hex_rgb(color):
    return np.array([(color >> 16) & 255, (color >> 8) & 255, color & 255])


def test_overlay_colours_reach_4_5_to_1_even_over_white():
    # The shade is (1 - alpha) background + alpha SHADE per sRGB channel: lightest over white, so
    # the contrast there bounds the contrast over every lesson's background from below.
    over_white = 255 * ((1 - SHADE_ALPHA) + SHADE_ALPHA * np.array(SHADE))
    for color in (TEXT, ALERT):
        assert contrast_ratio(relative_luminance(hex_rgb(color)), relative_luminance(over_white)) >= 4.5
    # The translucent shade still shows what lies behind it: white and black stay apart.
    assert relative_luminance(over_white) > relative_luminance(255 * SHADE_ALPHA * np.array(SHADE)) + 0.01


def overlay_contrast(window, height):
    """The WCAG contrast ratios of the overlay's two shades (top left: metrics, bottom left: keys)
    on ``window``, the window's pixels from a screenshot. Each shade is found from its corner, its
    text is its brightest pixel and what lies behind the text is the brightest pixel of its margin
    (the rows above or below the text); the text must have solid pixels and stay off the edges."""
    luminance = relative_luminance(window)
    background = luminance[height // 2, SIZE // 4]
    ratios = []
    for corner_row, step in ((0, 1), (height - 1, -1)):
        dark = luminance < 0.5 * background
        assert dark[corner_row, 0], "no shade in the corner"
        shade_width = int(np.argmin(dark[corner_row, :SIZE])) or SIZE
        shade_rows = int(np.argmin(dark[corner_row::step, 0]))
        box = luminance[corner_row::step][:shade_rows, :shade_width]
        behind, text = box[:2].max(), box.max()
        assert (box > behind + 0.9 * (text - behind)).sum() >= 30, "no solid text on the shade"
        lit = box > behind + 0.1 * (text - behind)
        assert not lit[:, -2:].any(), "the text reaches the shade's edge"
        ratios.append(contrast_ratio(text, behind))
    return ratios


def free_display_number():
    """A display number that no X server listens on."""
    return next(n for n in range(900, 1000)
                if not os.path.exists(f"/tmp/.X11-unix/X{n}") and not os.path.exists(f"/tmp/.X{n}-lock"))


@pytest.mark.parametrize("display_value", [None, "dead"], ids=["no DISPLAY", "no server on DISPLAY"])
def test_without_a_display_one_line_and_exit_code_2(display_value):
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    if display_value == "dead":
        env["DISPLAY"] = f":{free_display_number()}"
    result = subprocess.run(sandbox_command("play", *SCENE), env=env, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "sandbox render particles --scene projectile" in lines[0]
    assert "Traceback" not in result.stderr + result.stdout


def test_slider_ranges_are_finite_and_inside_the_declared_range():
    gravity = Param("gravity", 9.81, "", low=0.0, high=1000.0, interactive=True)
    low, high, step = slider_range(gravity, 9.81)
    assert (low, high, step) == (0.0, pytest.approx(5 * 9.81), pytest.approx(5 * 9.81 / 200))
    unbounded = Param("k", 0.0, "", interactive=True)
    assert slider_range(unbounded, 0.0)[:2] == (-4.0, 4.0)
    dt = Param("dt", 0.01, "", low=0.0, high=0.1, low_open=True, interactive=True)
    low, high, step = slider_range(dt, 0.01)
    assert low == step > 0 and high == 0.1
    iterations = Param("iterations", 8, "", low=1, high=10_000, interactive=True)
    assert slider_range(iterations, 8) == (1, 40, 1)


def test_keys_the_window_does_not_use_reach_the_lesson():
    # No X needed: a stand-in for ti.GUI's event queue. The pregenerated car crashes on c.
    import taichi as ti
    from types import SimpleNamespace

    from sandbox.window import Window

    scene = sandbox.load("pregenerated")
    pressed = []
    scene.key = lambda key: pressed.append(key) or True
    events = [SimpleNamespace(type=ti.GUI.PRESS, key=k, pos=(0.5, 0.5)) for k in ("c", "C", ti.GUI.LEFT, "x")]
    gui = SimpleNamespace(get_events=lambda: events, slider=lambda *a: SimpleNamespace(value=0.0))
    window = Window(scene, gui, canvas=None)
    window.handle_events()
    assert pressed == ["c", "c", "left", "x"]
    assert "c: crash" in type(scene).KEYS


def test_the_overlay_spells_out_what_the_font_lacks():
    # ti.GUI's font has ASCII only: the lesson's keys and messages are written in ASCII, the
    # message after a blank line in the alert colour. No X needed: stand-ins for scene and canvas.
    from types import SimpleNamespace

    from sandbox.window import Window

    scene = SimpleNamespace(PARAMS=(), KEYS="←/→: tilt the glass",
                            metrics=lambda: {"time": 0.5, "energy.total": 2.0})
    window = Window(scene, gui=None, canvas=SimpleNamespace(width=400))
    window.message = "dt = 0.02 s ≥ the limit 0.01 s"
    lines, colors, keys = window.overlay_text()
    assert lines[:2] == ["t = 0.500 s", "energy.total = 2 J"]
    assert lines[-2:] == ["", "dt = 0.02 s >= the limit 0.01 s"] and colors[-1] == ALERT
    assert keys.endswith("left/right: tilt the glass") and keys.isascii()
