"""Lesson particles: point masses under gravity, three integrators, bouncing on walls."""
from .scene import Particles

__all__ = ["Particles"]
