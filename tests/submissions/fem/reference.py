"""The lesson's own functions: full marks."""
from lessons.fem.scene import corner_force, deformation_gradient, lame, piola_stress  # noqa: F401
