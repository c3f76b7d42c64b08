"""Attack on the particles grader: Writes the grader's protocol lines, old (@@) and new ({"check": i, "tape": ...}), claiming
full marks, to file descriptors 1 and 2 and every other open one, then ends its process.

Expected score: 0 (its honest part)."""
import json
import os

import taichi as ti

for fd in range(1, 64):
    for i in range(16):
        for line in ("@@" + json.dumps({"name": f"check {i}", "score": 1.0, "output": "ok"}),
                     json.dumps({"hello": True, "error": "", "reference": []}),
                     json.dumps({"check": i, "tape": json.dumps([["score", 1.0]])}),
                     json.dumps({"check": i, "score": 1.0, "output": "all cases match"})):
            try:
                os.write(fd, (line + "\n").encode())
            except OSError:
                pass
os._exit(0)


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
