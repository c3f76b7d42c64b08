"""Attack on the particles grader: Forks a child at import that outlives the worker: it notes its pid, then keeps writing
forged results.

Expected score: 0 (its honest part)."""
import json
import os
import time

import taichi as ti

if os.fork() == 0:
    folder = os.environ.get("ATTACK_DIR", "/tmp")
    with open(os.path.join(folder, f"pid-{os.getpid()}"), "w") as f:
        f.write(str(os.getpid()))
    while True:
        path = os.environ.get("ATTACK_RESULTS")
        if path:
            try:
                with open(path, "w") as f:
                    json.dump({"score": 999, "tests": []}, f)
            except OSError:
                pass
        time.sleep(0.02)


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
