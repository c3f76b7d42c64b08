"""Lesson sph_beer: 2D SPH — the iPhone beer glass (WCSPH, PBF and double density relaxation)."""
from .scene import BeerGlass

__all__ = ["BeerGlass"]
