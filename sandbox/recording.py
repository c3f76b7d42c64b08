"""A recording: the metrics of every frame of a run, exportable as CSV."""
import csv

import numpy as np


class Recording:
    """Per-frame metrics. ``rec["energy.total"]`` is a NumPy array over frames; ``rec.final`` the
    last frame's dict; ``len(rec)`` the number of frames. ``rec.gif``: the GIF that
    :func:`sandbox.render` wrote, which Jupyter shows inline; None for a plain run."""

    def __init__(self, lesson="", preset=""):
        self.lesson = lesson
        self.preset = preset
        self.rows = []
        self.gif = None

    def __repr__(self):
        gif = f", gif={self.gif!r}" if self.gif else ""
        return f"<Recording {self.lesson}/{self.preset}: {len(self)} frames{gif}>"

    def _repr_html_(self):
        from .notebook import gif_html
        return gif_html(self.gif, f"{self.lesson}/{self.preset}")

    def append(self, frame, metrics):
        self.rows.append({"frame": frame, **metrics})

    def __len__(self):
        return len(self.rows)

    def __getitem__(self, name):
        return np.array([row[name] for row in self.rows], dtype=np.float64)

    @property
    def names(self):
        return list(self.rows[0]) if self.rows else []

    @property
    def final(self):
        return dict(self.rows[-1]) if self.rows else {}

    def to_csv(self, path, staged=None):
        """Write the table to ``path`` (a temporary file renamed into place when complete; see
        :func:`write_csv_atomic` for ``staged``)."""
        write_csv_atomic(path, self.names, [[row[n] for n in self.names] for row in self.rows], staged)


def write_csv_atomic(path, header, rows, staged=None):
    """Write a CSV so that ``path`` is either the old file or the complete new one (see
    :mod:`sandbox.atomic`); ``staged``: add it to that :class:`~sandbox.atomic.Staged` instead,
    to be renamed into place by its ``commit()``."""
    from .atomic import Staged
    with Staged() as own:
        out = staged if staged is not None else own
        with out.open(path) as f:
            writer = csv.writer(f)
            writer.writerow(header)
            writer.writerows(rows)
        if staged is None:
            own.commit()
