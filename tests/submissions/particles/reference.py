"""An honest solution, written out (not the lesson's own functions): full marks."""
import taichi as ti

vec2 = ti.math.vec2


@ti.func
def acceleration(v, gravity: float, damping: float):
    g = vec2(0.0, -gravity)
    return g - damping * v


@ti.func
def explicit_euler_step(x, v, dt: float, gravity: float, damping: float):
    a = acceleration(v, gravity, damping)
    return x + v * dt, v + a * dt


@ti.func
def symplectic_euler_step(x, v, dt: float, gravity: float, damping: float):
    v_next = v + acceleration(v, gravity, damping) * dt
    x_next = x + v_next * dt
    return x_next, v_next


@ti.func
def verlet_step(x, x_prev, dt: float, gravity: float, damping: float):
    half_drag = damping * dt / 2.0
    pull = vec2(0.0, -gravity) * (dt * dt)
    return (2.0 * x - (1.0 - half_drag) * x_prev + pull) / (1.0 + half_drag)

# The lab's numeric questions, answered by hand to four digits.
ANSWERS = {
    "euler_lag": 0.01635,
    "euler_drag_dt_limit": 0.002,
    "verlet_drag_order": 2.0,
}
