"""The interactive window for real: ``sandbox play`` on an Xvfb display, driven by xdotool.

Each test starts its own Xvfb server and runs the window in a subprocess (its own f32 runtime) on
nine particles at rest at the origin; it waits until the window shows frames, drags a particle,
pauses and single-steps, resets or moves a slider with xdotool, quits with q and checks the final
state that ``--state-out`` wrote. Without a display, ``sandbox play`` must exit with code 2 and one
line.
"""
import math
import os
import select
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

import sandbox
from sandbox.params import Param
from sandbox.window import slider_range

needs_x = pytest.mark.skipif(not (shutil.which("Xvfb") and shutil.which("xdotool")),
                             reason="needs Xvfb and xdotool on PATH (Debian: apt-get install xvfb xdotool)")

# Nine particles at rest at the origin: no gravity, no launch speed.
SCENE = ["particles", "--scene", "projectile", "--set", "gravity=0", "--set", "speed=0"]
SIZE = 480


def sandbox_command(*args):
    return [sys.executable, "-m", "sandbox.cli", *map(str, args)]


@pytest.fixture
def display():
    """A fresh Xvfb server on a free display number, as DISPLAY's value; killed afterwards.

    ``-displayfd`` makes Xvfb pick the number and write it once it accepts connections."""
    read, write = os.pipe()
    xvfb = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0", "1024x768x24",
                             "-nolisten", "tcp"], pass_fds=(write,),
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


def play_and_drive(display, tmp_path, actions):
    """Run the window on ``display``, wait for frames, run ``actions(wid, pixel)`` (it returns the
    xdotool arguments; ``pixel(x, y)`` is the window pixel of a world point), quit with q; returns
    the final state from ``--state-out``. Keys go to the window under the pointer (there is no
    window manager to give it the focus), so the actions move the pointer there first."""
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
        assert width == SIZE

        # The view fitted uniformly and centred in the window; X counts rows from the top.
        xmin, ymin, xmax, ymax = view
        scale = min(width / (xmax - xmin), height / (ymax - ymin))

        def pixel(x, y):
            px = (x - 0.5 * (xmin + xmax)) * scale + 0.5 * width
            py = (y - 0.5 * (ymin + ymax)) * scale + 0.5 * height
            return math.floor(px), height - 1 - math.floor(py)

        xdotool(env, *actions(wid, pixel), "sleep", 0.5, "key", "q")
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


# Both points lie clear of the sliders in the top right corner.
A, B = (2.0, -2.0), (3.0, -1.0)


@needs_x
def test_drag_a_particle_with_the_mouse(display, tmp_path):
    x = play_and_drive(display, tmp_path, lambda wid, pixel: (
        "mousemove", "--window", wid, *pixel(0.0, 0.0), "mousedown", 1, "sleep", 0.3,
        "mousemove", "--window", wid, *pixel(1.0, -1.0), "sleep", 0.3,
        "mousemove", "--window", wid, *pixel(*A), "sleep", 0.3, "mouseup", 1))["x"]
    assert only_one_at(x, A), x


@needs_x
def test_paused_the_drag_waits_for_a_single_step(display, tmp_path):
    # Paused, s steps one frame: the particle reaches A; moved on to B it waits for the next step.
    x = play_and_drive(display, tmp_path, lambda wid, pixel: (
        "mousemove", "--window", wid, *pixel(0.0, 0.0), "key", "space", "sleep", 0.2,
        "mousedown", 1, "sleep", 0.2,
        "mousemove", "--window", wid, *pixel(*A), "sleep", 0.3, "key", "s", "sleep", 0.3,
        "mousemove", "--window", wid, *pixel(*B), "sleep", 0.3, "mouseup", 1))["x"]
    assert only_one_at(x, A), x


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
    # The first slider is gravity's, at the top right: from the value 0 it spans [0, 4] m/s².
    # A click at its middle sets about 2 m/s², and the particles fall from rest.
    final = play_and_drive(display, tmp_path, lambda wid, pixel: (
        "mousemove", "--window", wid, SIZE - 100, 20, "click", 1, "sleep", 0.5))
    x, v = final["x"].astype(float), final["v"].astype(float)
    assert np.all(x[:, 0] == 0.0) and np.all(x[:, 1] < -0.01), x
    # From rest under constant g: v² = 2 g |y| (Verlet's velocity is exact for it, to O(1/n²)).
    assert v[:, 1] ** 2 / (2 * np.abs(x[:, 1])) == pytest.approx(np.full(9, 2.0), abs=0.1)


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
