"""A Taichi teaching sandbox for the physics of deformable bodies (see README.md).

    import sandbox
    sandbox.init(arch="cpu", precision="f64", seed=0)
    scene = sandbox.load("particles", scene="projectile", dt=0.01)
    rec = scene.run(frames=120)
    sandbox.render(scene, "particles.gif", frames=120)

In Jupyter a scene shows its current frame, ``sandbox.render``'s result its GIF, and
``sandbox.sliders(scene)`` gives sliders for the interactive parameters (see sandbox/notebook.py).
"""
from .errors import InstabilityError, ParamError, RuntimeConflict, SandboxError
from .params import Param
from .registry import lesson_module, lessons, load, scene_class
from .render import render
from .runtime import init, settings
from .notebook import sliders
from .scene import Scene, register

__all__ = ["init", "settings", "lessons", "load", "render", "register", "Scene", "Param",
           "scene_class", "lesson_module", "sliders", "ParamError", "InstabilityError", "RuntimeConflict",
           "SandboxError", "vec2", "vec3", "vec4", "mat2", "mat3", "ivec2"]


def __getattr__(name):
    # vec2 & co. exist only once the runtime's precision is known (see sandbox/types.py).
    if name in ("vec2", "vec3", "vec4", "mat2", "mat3", "ivec2"):
        from . import types
        return types.get(name)
    raise AttributeError(f"module 'sandbox' has no attribute {name!r}")
