"""Lesson pregenerated: pre-generated deformations, the games approach (Midtown Madness) — authored
targets blended by weights that impacts and a keyframed loop drive; no physics at all."""
from .scene import Pregenerated

__all__ = ["Pregenerated"]
