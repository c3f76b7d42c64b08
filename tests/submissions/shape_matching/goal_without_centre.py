"""The goal without the centre of mass: g = T q."""
import taichi as ti

from lessons.shape_matching.scene import (centre_of_mass, goal_pull_velocity, moment_matrix,  # noqa: F401
                                          optimal_rotation)


@ti.func
def goal_position(t, q, x_cm):
    return t @ q
