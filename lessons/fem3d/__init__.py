"""Lesson fem3d: the finite element method on linear tetrahedra, four hyperelastic materials,
symplectic Euler, elements that recover from inversion."""
from .scene import Fem3d

__all__ = ["Fem3d"]
