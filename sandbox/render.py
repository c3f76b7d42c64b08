"""Off-screen rendering of a scene into a GIF (and its metrics into a CSV)."""
import os

from .errors import ParamError


def render(scene, path, frames=120, size=512, fps=30, metrics=None, progress=None):
    """Run ``scene`` for ``frames`` frames, drawing each into the GIF at ``path``.

    The output paths are checked before anything runs; the GIF is written to a temporary file
    renamed into place when complete, so an instability (``InstabilityError``) or any other error
    leaves no file behind and never replaces a good one. ``metrics``: optional CSV path for the
    per-frame metrics. Returns the :class:`sandbox.recording.Recording`.
    """
    from .canvas import Canvas
    from .gif import GifWriter, check_writable

    for name, value, low in (("frames", frames, 1), ("size", size, 16), ("fps", fps, 1)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ParamError(f"{name}={value!r} is not allowed; give an integer >= {low}")
    check_writable(path)
    if metrics is not None:
        _check_csv_path(metrics)
    if scene.camera is not None:  # a 3D lesson
        from .view3d import View3D
        canvas, draw = View3D(size, scene.camera.copy(), ground=scene.ground_y), scene.draw3d
    else:
        canvas, draw = Canvas(size, scene.view), scene.draw
    from .recording import Recording
    rec = Recording(scene.lesson, scene.preset)
    rec.append(scene.frame, scene.metrics())
    with GifWriter(path, fps=fps) as gif:
        for i in range(frames):
            scene.step()
            rec.append(scene.frame, scene.metrics())
            canvas.clear()
            draw(canvas)
            gif.append(canvas.to_numpy())
            if progress:
                progress(i + 1, frames)
    if metrics is not None:
        rec.to_csv(metrics)
    return rec


def _check_csv_path(path):
    folder = os.path.dirname(os.path.abspath(path))
    if not path.endswith(".csv"):
        raise ParamError(f"metrics path {path!r} must end in .csv")
    if os.path.isdir(path):
        raise ParamError(f"metrics path {path!r} is a folder; give a file name ending in .csv")
    if not os.path.isdir(folder):
        raise ParamError(f"metrics path {path!r}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise ParamError(f"metrics path {path!r}: folder {folder} is not writable")
