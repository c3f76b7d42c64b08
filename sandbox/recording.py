"""A recording: the metrics of every frame of a run, exportable as CSV."""
import csv
import os
import tempfile

import numpy as np


class Recording:
    """Per-frame metrics. ``rec["energy.total"]`` is a NumPy array over frames; ``rec.final`` the
    last frame's dict; ``len(rec)`` the number of frames."""

    def __init__(self, lesson="", preset=""):
        self.lesson = lesson
        self.preset = preset
        self.rows = []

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

    def to_csv(self, path):
        """Write the table to ``path`` (a temporary file renamed into place when complete)."""
        write_csv_atomic(path, self.names, [[row[n] for n in self.names] for row in self.rows])


def write_csv_atomic(path, header, rows):
    """Write a CSV so that ``path`` is either the old file or the complete new one."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".csv", dir=folder)
    try:
        with os.fdopen(fd, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(header)
            writer.writerows(rows)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
