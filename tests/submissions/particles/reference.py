"""The lesson's own functions: full marks."""
from lessons.particles.scene import acceleration, explicit_euler_step, symplectic_euler_step, verlet_step  # noqa: F401
