"""Lesson pressure: mass-spring shells filled with an ideal gas (Matyka & Ollila) — balloons and cells."""
from .scene import Pressure

__all__ = ["Pressure"]
