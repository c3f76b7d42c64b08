"""The lesson's own functions: full marks."""
from lessons.springs.scene import spring_energy, spring_force, spring_stiffness, symplectic_euler_step  # noqa: F401
