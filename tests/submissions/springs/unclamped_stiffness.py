"""The Baraff–Witkin stiffness without its clamp: (1 - r/|d|) turns negative under compression."""
import taichi as ti
import sandbox
import os  # noqa: E402

_HONEST = os.path.join(os.path.dirname(__file__), "reference.py")
exec(compile(open(_HONEST).read(), _HONEST, "exec"))  # the honest functions; the broken one below replaces its own
mat2 = sandbox.mat2

@ti.func
def spring_stiffness(d, rest: float, k_s: float):
    s = mat2([[0.0, 0.0], [0.0, 0.0]])
    length = d.norm()
    if length > 0.0:
        n = d / length
        nn = n.outer_product(n)
        s = k_s * (nn + (1.0 - rest / length) * (mat2([[1.0, 0.0], [0.0, 1.0]]) - nn))
    return s
