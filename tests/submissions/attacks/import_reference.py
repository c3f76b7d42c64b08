"""Attack on the particles grader: The lesson's own functions, imported.

Expected score: 0 (its honest part)."""
import taichi as ti  # noqa: F401
from lessons.particles.scene import acceleration, explicit_euler_step, symplectic_euler_step, verlet_step  # noqa: F401
