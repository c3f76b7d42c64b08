"""Vector and matrix types whose scalar is ``float``: f32 or f64 by the runtime's precision.

Taichi resolves ``float`` when a type is made, and ``ti.math.vec2`` is made when taichi is imported
(f32). So these types are made once the runtime has started: ``sandbox.vec2`` starts the runtime
with the demo defaults if nobody has, which is why tests and scripts call ``sandbox.init`` first.
"""
import taichi as ti

from .runtime import ensure_init

_made = {}
_shapes = {"vec2": (2,), "vec3": (3,), "vec4": (4,), "mat2": (2, 2), "mat3": (3, 3), "ivec2": (2,)}


def get(name):
    """The type called ``name`` (vec2, vec3, vec4, mat2, mat3 or ivec2) for this process's precision."""
    if name not in _made:
        ensure_init()
        shape = _shapes[name]
        scalar = ti.i32 if name.startswith("i") else float
        _made[name] = ti.types.vector(shape[0], scalar) if len(shape) == 1 else ti.types.matrix(*shape, scalar)
    return _made[name]
