"""Running a lesson with a student's functions: ``--with SUBMISSION.py``.

The lesson's kernels call its exercise functions as module globals, which Taichi looks up when
it compiles a kernel; :func:`install` puts the submission's functions in their place before
anything compiles; :func:`load_with` does that and loads a scene, as the graders' scene checks do.
"""
import importlib
import importlib.util
import os
import sys

from .errors import SandboxError


class SubmissionError(SandboxError):
    """A submission that cannot be loaded (missing, a syntax error, an import that fails)."""


def check_submission_path(path):
    """``path`` as a str if it names a Python file, else SubmissionError with one line."""
    from .atomic import short_repr
    try:
        path = os.fspath(path)
    except TypeError:
        raise SubmissionError(f"submission {path!r} is not a path; give a .py file") from None
    if not os.path.isfile(path):
        raise SubmissionError(f"submission {short_repr(path)} is not a file; give a .py file")
    if not path.endswith(".py"):
        raise SubmissionError(f"submission {short_repr(path)} is not a Python file; give a .py file")
    return path


def load_submission(path, name="submission"):
    """Import the file ``path`` as a module; SubmissionError with one line if it cannot be."""
    path = check_submission_path(path)
    spec = importlib.util.spec_from_file_location(f"_sandbox_{name}", path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except SyntaxError as e:
        raise SubmissionError(f"{os.path.basename(path)} line {e.lineno}: syntax error: {e.msg}") from None
    except Exception as e:
        raise SubmissionError(f"{os.path.basename(path)} cannot be imported: {type(e).__name__}: {e}") from None
    sys.modules[spec.name] = module
    return module


def exercises(lesson):
    """The lesson's exercises (its grading.py's EXERCISES)."""
    from .registry import lesson_module
    grading = lesson_module(lesson, "grading")
    if grading is None:
        raise SubmissionError(f"lesson {lesson} has no exercises")
    return grading.EXERCISES


def install(lesson, path_or_module, only=None):
    """Put the submission's exercise functions in place of the lesson's; returns their names.

    only: install just these exercise names (the grader's scene checks). Call before the
    lesson's kernels compile, i.e. before the first scene of the lesson is built.
    """
    sub = load_submission(path_or_module) if isinstance(path_or_module, (str, os.PathLike)) else path_or_module
    installed = []
    for ex in exercises(lesson):
        if only is not None and ex.name not in only:
            continue
        if hasattr(sub, ex.name):
            setattr(importlib.import_module(ex.module), ex.name, getattr(sub, ex.name))
            installed.append(ex.name)
    if not installed:
        raise SubmissionError(f"the submission defines none of lesson {lesson}'s exercises: "
                              + ", ".join(ex.name for ex in exercises(lesson)))
    return installed


def install_written(lesson, path, say=None):
    """``--with`` for render, play and study: put in the submission's exercise functions that are
    written, and keep the lesson's own for those still stubs (see
    :func:`sandbox.exercise.is_stub`), saying so in one line through ``say``. Returns the names
    installed; SubmissionError where the file defines none of the exercises."""
    from .exercise import is_stub
    sub = load_submission(path)
    names = [ex.name for ex in exercises(lesson) if hasattr(sub, ex.name)]
    if not names:
        install(lesson, sub)  # raises, naming the exercises
    stubs = [name for name in names if is_stub(getattr(sub, name))]
    if stubs and say:
        say(f"not written yet in {os.path.basename(path)}: {', '.join(stubs)} — running the lesson's own "
            + ("function" if len(stubs) == 1 else "functions") + " in their place")
    written = [name for name in names if name not in stubs]
    return install(lesson, sub, only=written) if written else []


def load_with(lesson, submission, scene="default", **overrides):
    """A scene of ``lesson`` (preset ``scene`` with parameter ``overrides``) that runs the
    submission's exercise functions: what a grader's scene checks start from. While grading,
    the scene comes wrapped for the tape (sandbox.tape): recorded in the worker, and in the grader
    the lesson's own scene, whose dynamic values the tape replaces."""
    from . import tape
    from .registry import load
    active = tape.active()
    if active is not None and active.mode == "replay":
        active.scenes += 1
        return tape.SceneView(load(lesson, scene, **overrides), active, active.scenes)
    install(lesson, submission)
    if active is not None:
        active.scenes += 1
        return tape.SceneView(load(lesson, scene, **overrides), active, active.scenes)
    return load(lesson, scene, **overrides)
