"""Lesson springs: mass-spring cloth, foam and chains; explicit, symplectic, Verlet, RK4 and
implicit (Baraff–Witkin) integration."""
from .network import Network, grid
from .scene import Springs

__all__ = ["Springs", "Network", "grid"]
