"""The lesson's own functions: full marks."""
from lessons.shape_matching.scene import (centre_of_mass, goal_position, goal_pull_velocity,  # noqa: F401
                                          moment_matrix, optimal_rotation)
