"""Lesson shape_matching: meshless deformations (Müller et al. 2005) — point clouds pulled towards
their best-matched rest shapes; rigid, linear and quadratic goals, clusters, plasticity, contacts."""
from .scene import ShapeMatching

__all__ = ["ShapeMatching"]
