"""GIF writing with imageio: a file appears complete at its path or not at all.

Frames are encoded by imageio's pillow plugin in memory when the writer closes normally, written
to a temporary file beside the target and renamed onto it (see :mod:`sandbox.atomic`). An error,
or :meth:`GifWriter.abort`, writes nothing, removes any temporary file and leaves a file already
at the target untouched. :meth:`GifWriter.close` can instead hand the GIF to a
:class:`~sandbox.atomic.Staged` set of files that are renamed into place together.

Palette: each frame gets its own 256-colour palette from Pillow's fast octree quantiser, a few
milliseconds per 512x512 frame. (imageio hands RGB frames to Pillow's median-cut quantiser, about
five times slower; RGBA frames with ``bits=8`` go to the octree.) Canvas frames are flat colours
with anti-aliased edges, which an adaptive palette renders without dithering.

Timing: GIF stores frame delays in whole centiseconds, so 1000/fps ms is rounded per frame with the
error carried over: frame k lasts round(100 (k+1) / fps) - round(100 k / fps) cs (30 fps: 3, 4, 3,
3, 4, 3, ... cs) and the animation keeps its real-time length. Browsers play delays under 2 cs
slowly, hence fps <= 50. Pillow merges identical consecutive frames into one longer frame.
"""
import io
import math

import imageio.v3 as iio
import numpy as np

from .atomic import Staged, check_output_file
from .errors import ParamError, SandboxError

MAX_FPS = 50


def check_writable(path):
    """Refuse, with one line, a GIF path that cannot be written; return it as a str.

    Checked before any simulation runs: a name ending in .gif is given, it is not a folder, and
    its folder exists and accepts a new file.
    """
    return check_output_file(path, "GIF", (".gif",))


class GifWriter:
    """Write frames to an animated GIF, atomically.

    path: the .gif to write (checked with :func:`check_writable`); fps: frames per second, in
    (0, 50]; loop: the GIF's loop count, 0 for forever (the default), None to play once.

    Use as a context manager::

        with GifWriter("out.gif", fps=30) as gif:
            for _ in range(frames):
                scene.step()
                gif.append(canvas.to_numpy())

    Frames are quantised as they arrive and held as 8-bit palette images (a third of the RGB
    size) until the file is encoded on close.
    """

    def __init__(self, path, fps=30, loop=0):
        self.path = check_writable(path)
        if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not 0 < fps <= MAX_FPS:
            raise ParamError(f"fps={fps!r} is not allowed; give a number in (0, {MAX_FPS}] "
                             "(GIF delays are whole centiseconds and browsers slow down delays under 2 cs)")
        if loop is not None and (isinstance(loop, bool) or not isinstance(loop, int) or loop < 0):
            raise ParamError(f"loop={loop!r} is not allowed; give 0 (forever), a count >= 1, or None (play once)")
        self.fps = fps
        self.loop = loop
        self.frames = 0
        self._shape = None
        self._durations = []  # ms per frame, whole centiseconds
        self._encoded = io.BytesIO()
        self._file = iio.imopen(self._encoded, "w", plugin="pillow", extension=".gif")

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        else:
            self.abort()
        return False

    def append(self, frame):
        """Add one frame: uint8 RGB of shape (height, width, 3), row 0 at the top, every frame the
        same size (``Canvas.to_numpy()`` gives exactly this)."""
        if self._file is None:
            raise SandboxError(f"GifWriter for {self.path!r} is closed; open a new one")
        frame = np.asarray(frame)
        if frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3:
            raise ParamError(f"a GIF frame must be uint8 of shape (height, width, 3), not {frame.dtype} {frame.shape}")
        if self._shape is None:
            self._shape = frame.shape
        elif frame.shape != self._shape:
            raise ParamError(f"GIF frame {self.frames} has shape {frame.shape}, the first had {self._shape}")
        rgba = np.empty(frame.shape[:2] + (4,), np.uint8)
        rgba[..., :3] = frame
        rgba[..., 3] = 255
        k = self.frames
        self._durations.append(10 * (_centiseconds(k + 1, self.fps) - _centiseconds(k, self.fps)))
        # Pillow takes one duration per frame as a list, but a single frame's as a number; the
        # options of the last write are the ones used when the file is encoded.
        options = dict(duration=self._durations if k else self._durations[0], bits=8)
        if self.loop is not None:
            options["loop"] = self.loop
        self._file.write(rgba, is_batch=False, **options)
        self.frames += 1

    def close(self, staged=None):
        """Encode the frames and move the GIF into place; with no frames, write nothing and raise
        SandboxError. ``staged``: a :class:`~sandbox.atomic.Staged` to add the GIF to instead, to
        be renamed into place by its ``commit()``."""
        if self._file is None:
            return
        if self.frames == 0:
            self.abort()
            raise SandboxError(f"no frames were appended; {self.path!r} was not written")
        try:
            self._file.close()
            self._file = None
            if staged is not None:
                staged.write_bytes(self.path, self._encoded.getbuffer())
            else:
                with Staged() as out:
                    out.write_bytes(self.path, self._encoded.getbuffer())
                    out.commit()
            self._encoded = None
        except BaseException:
            self.abort()
            raise

    def abort(self):
        """Drop the frames; nothing is written and a file already at ``path`` stays as it was."""
        file, self._file = self._file, None
        if file is not None:
            # imageio cannot drop pending frames: closing (as its destructor would) encodes them
            # into the in-memory buffer, which is then discarded.
            try:
                file.close()
            except Exception:
                pass
        self._encoded = io.BytesIO()


def _centiseconds(k, fps):
    """Start of frame k in whole centiseconds: round(100 k / fps)."""
    return math.floor(100 * k / fps + 0.5)
