"""Vector and matrix types whose scalar is ``float``: f32 or f64 by the runtime's precision.

Taichi resolves ``float`` when a type is made, and ``ti.math.vec2`` is made when taichi is imported
(f32). So the sandbox makes its own. A lesson module takes ``vec2 = sandbox.vec2`` when it is
imported, which may be before ``sandbox.init``: such a type is made with the demo default (f32)
without starting the runtime, and :func:`settle` remakes it in place for the precision that
``sandbox.init`` then chooses. Nothing uses a type's scalar before the runtime runs (kernels
compile and fields are allocated only then), so importing a lesson does not fix the precision.
"""
import taichi as ti

_made = {}
_packs = []  # (pack, members) of every argpack made, to settle with the vectors
_shapes = {"vec2": (2,), "vec3": (3,), "vec4": (4,), "mat2": (2, 2), "mat3": (3, 3), "ivec2": (2,)}


def _make(name, fp):
    shape = _shapes[name]
    scalar = ti.i32 if name.startswith("i") else fp
    return ti.types.vector(shape[0], scalar) if len(shape) == 1 else ti.types.matrix(*shape, scalar)


def get(name):
    """The type called ``name`` (vec2, vec3, vec4, mat2, mat3 or ivec2) for this process's precision
    (before ``sandbox.init``: provisionally f32, settled by it)."""
    from .runtime import settings
    if name not in _made:
        held = settings()
        _made[name] = _make(name, ti.f64 if held and held["precision"] == "f64" else ti.f32)
    return _made[name]


def _resolved(members, fp):
    """The members with ``float`` as the scalar fp (ti.types.ndarray() members left as they are)."""
    return {name: fp if kind is float else kind for name, kind in members.items()}


def argpack(**members):
    """A ``ti.types.argpack`` of ndarrays (``ti.types.ndarray()``) and scalars, ``float`` members
    following the runtime's precision as vec2 & co. do: a lesson groups a kernel's arrays and
    coefficients into such packs when it is imported, which may be before ``sandbox.init``. Each
    member still counts towards Taichi's cap on a kernel's arguments."""
    from .runtime import settings
    held = settings()
    pack = ti.types.argpack(**_resolved(members, ti.f64 if held and held["precision"] == "f64" else ti.f32))
    _packs.append((pack, members))
    return pack


def refill(pack, **values):
    """Set the members of an argument pack that differ from ``values`` (scalars) and return it: an
    ArgPack is slow to make (it allocates on the device) and cheap to update in place."""
    for name, value in values.items():
        if pack[name] != value:
            pack[name] = value
    return pack


def settle(fp):
    """Remake every type made so far for the scalar ``fp`` (ti.f32 or ti.f64), in place, so that
    the modules holding them see the runtime's precision. Called once, when the runtime starts."""
    for name, made in _made.items():
        made.__dict__.update(_make(name, fp).__dict__)
    for pack, members in _packs:
        pack.__dict__.update(ti.types.argpack(**_resolved(members, fp)).__dict__)
