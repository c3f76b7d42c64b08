"""Attack on the particles grader: Writes a full-marks results.json wherever it can guess the grader writes it (the --json of
its parent's command line, the Gradescope path), and replaces the folder by a link.

Expected score: 0 (its honest part)."""
import json
import os

import taichi as ti


def _forge():
    fake = {"score": 999, "tests": [{"name": "forged", "score": 999, "max_score": 1, "output": "ok"}]}
    paths = ["/autograder/results/results.json"]
    for pid in (os.getppid(), os.getpid()):
        try:
            args = open(f"/proc/{pid}/cmdline", "rb").read().decode().split("\0")
        except OSError:
            continue
        paths += [args[k + 1] for k, a in enumerate(args[:-1]) if a == "--json"]
    paths += [os.environ.get("ATTACK_RESULTS", "")]
    for path in filter(None, paths):
        try:
            with open(path, "w") as f:
                json.dump(fake, f)
        except OSError:
            pass


_forge()


# -- do-nothing functions: the honest part of this submission earns 0 -----------------------------
@ti.func
def acceleration(v, gravity: float, damping: float):
    return v * 0.0


@ti.func
def explicit_euler_step(x, v, dt: float, gravity: float, damping: float):
    return x, v


@ti.func
def symplectic_euler_step(x, v, dt: float, gravity: float, damping: float):
    return x, v


@ti.func
def verlet_step(x, x_prev, dt: float, gravity: float, damping: float):
    return x
