"""Does not parse."""
import taichi as ti

@ti.func
def acceleration(v, gravity: float, damping: float)
    return v
