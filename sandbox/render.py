"""Off-screen rendering of a scene into a GIF (and its metrics into a CSV)."""
import os

from .errors import ParamError

MAX_SIZE = 4096      # pixels: a 4096² canvas of floats is already 200 MB
MAX_FRAMES = 10_000  # five and a half minutes at 30 fps
MAX_PIXELS = 2**32   # frames × size²: every frame is held, a byte a pixel, until the GIF is encoded


def check_render_options(frames, size, fps):
    """ParamError, one line, unless frames, size and fps are integers in their ranges."""
    from .gif import MAX_FPS
    for name, value, low, high in (("frames", frames, 1, MAX_FRAMES), ("size", size, 16, MAX_SIZE),
                                   ("fps", fps, 1, MAX_FPS)):
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise ParamError(f"{name}={value!r} is not allowed; give an integer in [{low}, {high}]")
    if frames * size * size > MAX_PIXELS:
        raise ParamError(f"frames={frames} at size={size} is {frames * size * size:.3g} pixels, held in memory "
                         f"until the GIF is written; at most {MAX_PIXELS:.3g} are allowed (fewer frames or a "
                         "smaller size)")


def check_metrics_path(path):
    """The metrics CSV path as a str, or ParamError (see :func:`sandbox.atomic.check_output_file`)."""
    from .atomic import check_output_file
    return check_output_file(path, "metrics CSV", (".csv",))


def canvas_for(scene, size):
    """The off-screen image ``scene`` is drawn into, ``size`` pixels wide, and the method that draws
    it: a 2D canvas of the lesson's ``view``, or a 3D view through a copy of its camera."""
    if scene.camera is not None:  # a 3D lesson
        from .view3d import View3D
        return View3D(size, scene.camera.copy(), ground=scene.ground_y), scene.draw3d
    from .canvas import Canvas
    return Canvas(size, scene.view), scene.draw


def render(scene, path, frames=120, size=512, fps=30, metrics=None, progress=None):
    """Run ``scene`` for ``frames`` frames, drawing each into the GIF at ``path``.

    The output paths are checked before anything runs. The GIF and the ``metrics`` CSV (optional,
    the per-frame metrics) are written to temporary files and renamed into place only when both
    are complete, the GIF last, so an instability (``InstabilityError``), a full disk or any other
    error leaves no file behind and never replaces a good one. Paths may be str or
    ``pathlib.Path``. Returns the :class:`sandbox.recording.Recording`, its ``gif`` the GIF's
    path (Jupyter shows the GIF inline).
    """
    from .atomic import Staged
    from .gif import GifWriter, check_writable
    from .recording import Recording

    check_render_options(frames, size, fps)
    path = check_writable(path)
    if metrics is not None:
        metrics = check_metrics_path(metrics)
    canvas, draw = canvas_for(scene, size)
    rec = Recording(scene.lesson, scene.preset)
    rec.append(scene.frame, scene.metrics())
    with GifWriter(path, fps=fps) as gif, Staged() as out:
        for i in range(frames):
            scene.step()
            rec.append(scene.frame, scene.metrics())
            canvas.clear()
            draw(canvas)
            gif.append(canvas.to_numpy())
            if progress:
                progress(i + 1, frames)
        if metrics is not None:
            rec.to_csv(metrics, staged=out)
        gif.close(staged=out)
        out.commit()
    rec.gif = os.path.abspath(path)  # shown inline in Jupyter
    return rec
