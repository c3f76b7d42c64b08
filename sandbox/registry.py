"""Finding lessons: each is a package ``lessons.<name>`` whose import registers its Scene class.

``sandbox`` names no lesson; it lists the packages found under ``lessons`` and imports the one
asked for, so a scene compiles and allocates only its own lesson.
"""
import importlib
import pkgutil

from .errors import ParamError
from .runtime import ensure_init
from .scene import _registry


def lessons():
    """The names of the installed lessons, sorted."""
    import lessons as pkg
    return sorted(m.name for m in pkgutil.iter_modules(pkg.__path__) if m.ispkg and not m.name.startswith("_"))


def scene_class(name):
    """The Scene class of lesson ``name`` (imports the lesson)."""
    if name not in _registry:
        known = lessons()
        if name not in known:
            raise ParamError(f"unknown lesson {name!r}; lessons: {', '.join(known)}")
        ensure_init()
        importlib.import_module(f"lessons.{name}")
        if name not in _registry:
            raise ParamError(f"lesson {name!r} registered no scene (its __init__ must import it)")
    return _registry[name]


def lesson_module(name, part):
    """The lesson's optional module ``part`` ("study", "bench", "exercise"), or None."""
    scene_class(name)
    try:
        return importlib.import_module(f"lessons.{name}.{part}")
    except ModuleNotFoundError as e:
        if e.name == f"lessons.{name}.{part}":
            return None
        raise


def load(name, scene="default", **overrides):
    """A new scene of lesson ``name`` from preset ``scene`` with parameter ``overrides``."""
    ensure_init()
    return scene_class(name)(scene, **overrides)
