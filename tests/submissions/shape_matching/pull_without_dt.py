"""The α pull without /dt: v' = v + α (g − x) + dt g."""
import taichi as ti

import sandbox
from lessons.shape_matching.scene import centre_of_mass, goal_position, moment_matrix, optimal_rotation  # noqa: F401

vec2 = sandbox.vec2


@ti.func
def goal_pull_velocity(v, x, g, alpha: float, dt: float, gravity: float):
    return v + alpha * (g - x) + dt * vec2(0.0, -gravity)
