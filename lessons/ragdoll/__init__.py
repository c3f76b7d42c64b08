"""Lesson ragdoll: Verlet point masses with distance and angle constraints, solved in parallel
(Jacobi) or sequentially (Gauss–Seidel), with collisions by projection and friction."""
from .scene import Ragdoll

__all__ = ["Ragdoll"]
