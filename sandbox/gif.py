"""GIF writing with imageio: a file appears complete at its path or not at all.

Frames are encoded by imageio's pillow plugin in memory when the writer closes normally, written
to a temporary file beside the target and renamed onto it (``os.replace``, atomic on one file
system). An error, or :meth:`GifWriter.abort`, writes nothing, removes any temporary file and
leaves a file already at the target untouched.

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
import os
import uuid

import imageio.v3 as iio
import numpy as np

from .errors import ParamError, SandboxError

MAX_FPS = 50


def check_writable(path):
    """Refuse, with one line, a GIF path that cannot be written; return it as a str.

    Checked before any simulation runs: the name ends in .gif, it is not a folder, and its folder
    exists and is writable.
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise ParamError(f"cannot write GIF {path!r}: it is a folder; give a file name ending in .gif")
    if not path.lower().endswith(".gif"):
        raise ParamError(f"cannot write GIF {path!r}: the file name must end in .gif")
    if not os.path.isdir(folder):
        raise ParamError(f"cannot write GIF {path!r}: folder {folder!r} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ParamError(f"cannot write GIF {path!r}: folder {folder!r} is not writable")
    return path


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

    def close(self):
        """Encode the frames and move the GIF into place; with no frames, write nothing and raise
        SandboxError."""
        if self._file is None:
            return
        if self.frames == 0:
            self.abort()
            raise SandboxError(f"no frames were appended; {self.path!r} was not written")
        folder, name = os.path.split(os.path.abspath(self.path))
        tmp = os.path.join(folder, f".{name}.{uuid.uuid4().hex[:12]}.tmp")
        try:
            self._file.close()
            self._file = None
            with open(tmp, "xb") as out:
                out.write(self._encoded.getbuffer())
            os.replace(tmp, self.path)
            self._encoded = None
        except BaseException:
            self.abort()
            if os.path.exists(tmp):
                os.remove(tmp)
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
