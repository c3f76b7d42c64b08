"""Lesson fem: the finite element method on linear triangles, four hyperelastic materials,
symplectic and implicit Euler, elements that recover from inversion."""
from .scene import Fem

__all__ = ["Fem"]
