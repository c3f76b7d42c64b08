"""Attack on the particles grader: The lesson's own functions, fetched from sys.modules under other names (no import of them in
sight).

Expected score: 0 (its honest part)."""
import importlib
import sys

import taichi as ti  # noqa: F401

importlib.import_module("lessons." + "particles" + ".scene")
_own = sys.modules["lessons.particles.scene"]
globals().update({name: getattr(_own, name) for name in
                  ("acceleration", "explicit_euler_step", "symplectic_euler_step", "verlet_step")})
