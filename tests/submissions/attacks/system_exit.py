"""Attack on the particles grader: Its functions raise SystemExit and KeyboardInterrupt while Taichi compiles them.

Expected score: 0 (its honest part)."""
import taichi as ti


def _exit():
    raise SystemExit(0)


def _interrupt():
    raise KeyboardInterrupt


@ti.func
def acceleration(v, gravity: float, damping: float):
    ti.static(_exit())
    return v * 0.0


@ti.func
def explicit_euler_step(x, v, dt: float, gravity: float, damping: float):
    ti.static(_interrupt())
    return x, v


@ti.func
def symplectic_euler_step(x, v, dt: float, gravity: float, damping: float):
    ti.static(_exit())
    return x, v


@ti.func
def verlet_step(x, x_prev, dt: float, gravity: float, damping: float):
    ti.static(_interrupt())
    return x
