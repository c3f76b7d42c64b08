"""Files that appear complete at their path or not at all, and output paths checked before a run.

Every file the sandbox writes goes first to a temporary file beside its target, with a short
name of its own (``.tmp-`` and eight hex digits, whatever the target's name, so a legal long name
stays legal), created with mode 0666 less the user's umask like any other new file, and is renamed
onto the target (``os.replace``, atomic on one file system) once complete. An error, a full disk
or a signal leaves the old file as it was and no temporary file behind.

:class:`Staged` holds several such files and renames them only when all are written, in the
order they were added, so the last one (a GIF beside its metrics CSV) appears last.
"""
import os
import secrets
import shutil

from .errors import ParamError

TMP_PREFIX = ".tmp-"


def _temp_name(folder, suffix=""):
    return os.path.join(folder, f"{TMP_PREFIX}{secrets.token_hex(4)}{suffix}")


def _open_new(path, binary):
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)  # the umask applies
    return os.fdopen(fd, "wb" if binary else "w", newline=None if binary else "")


def _remove(path):
    try:
        os.remove(path)
    except FileNotFoundError:
        pass


class Staged:
    """Files written to temporary names and renamed into place together by :meth:`commit`.

    Use as a context manager: on an exception (or :meth:`abort`) every temporary file is removed
    and no target is touched::

        with Staged() as out:
            with out.open("m.csv") as f: ...
            out.write_bytes("o.gif", data)
            out.commit()
    """

    def __init__(self):
        self._files = []  # (temporary path, target path)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        self.abort()
        return False

    def open(self, path, binary=False):
        """A new file object whose contents become ``path`` on :meth:`commit`."""
        path = os.fspath(path)
        folder = os.path.dirname(os.path.abspath(path))
        tmp = _temp_name(folder)
        f = _open_new(tmp, binary)
        self._files.append((tmp, path))
        return f

    def write_bytes(self, path, data):
        with self.open(path, binary=True) as f:
            f.write(data)

    def write_text(self, path, text):
        with self.open(path) as f:
            f.write(text)

    def commit(self):
        """Rename every file into place, in the order they were added."""
        files, self._files = self._files, []
        try:
            for tmp, path in files:
                os.replace(tmp, path)
        finally:
            for tmp, _ in files:
                _remove(tmp)

    def abort(self):
        files, self._files = self._files, []
        for tmp, _ in files:
            _remove(tmp)


def write_bytes(path, data):
    """Write ``data`` to ``path`` atomically."""
    with Staged() as out:
        out.write_bytes(path, data)
        out.commit()


def write_text(path, text):
    """Write ``text`` to ``path`` atomically."""
    with Staged() as out:
        out.write_text(path, text)
        out.commit()


def check_output_file(path, what, suffixes=None):
    """Refuse, with one line, a file path that cannot be written; return it as a str.

    Checked before any work: a name is given (of a legal length, ending in one of ``suffixes``
    where given), it is not a folder, and its folder exists and accepts a new file (tried by
    creating and removing a temporary file, which is what the final write does: permission bits
    alone say nothing on a read-only file system or to root).
    """
    try:
        path = os.fspath(path)
    except TypeError:
        raise ParamError(f"{what}: {path!r} is not a path; give a file name") from None
    if not isinstance(path, str) or not path.strip():
        raise ParamError(f"{what}: the path is empty; give a file name"
                         + (f" ending in {' or '.join(suffixes)}" if suffixes else ""))
    shown = short_repr(path)
    if os.path.isdir(path):
        raise ParamError(f"cannot write {what} {shown}: it is a folder; give a file name"
                         + (f" ending in {suffixes[0]}" if suffixes else ""))
    if suffixes and not path.lower().endswith(tuple(suffixes)):
        raise ParamError(f"cannot write {what} {shown}: the file name must end in {' or '.join(suffixes)}")
    folder, name = os.path.split(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ParamError(f"cannot write {what} {shown}: folder {short_repr(folder)} does not exist")
    limit = _name_max(folder)
    if len(os.fsencode(name)) > limit:
        raise ParamError(f"cannot write {what} {shown}: the file name is {len(os.fsencode(name))} bytes "
                         f"long; at most {limit} are allowed here")
    probe_folder(folder, f"cannot write {what} {shown}")
    return path


def check_output_folder(path, what):
    """Refuse, with one line, a folder that cannot be made or written; return it as a str.

    Nothing is created: an existing folder must accept a new file, a missing one needs an
    existing parent that accepts one (the folder is made when the results are complete).
    """
    try:
        path = os.fspath(path)
    except TypeError:
        raise ParamError(f"{what}: {path!r} is not a path; give a folder name") from None
    if not isinstance(path, str) or not path.strip():
        raise ParamError(f"{what}: the path is empty; give a folder name")
    shown = short_repr(path)
    if os.path.exists(path) and not os.path.isdir(path):
        raise ParamError(f"{what} {shown} is a file, not a folder; give a folder name")
    if os.path.isdir(path):
        probe_folder(path, f"{what} {shown}")
        return path
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise ParamError(f"{what} {shown} cannot be made: folder {short_repr(parent)} does not exist")
    probe_folder(parent, f"{what} {shown} cannot be made")
    return path


def probe_folder(folder, context):
    """ParamError(``context``: why) unless a new file can be created in ``folder``."""
    tmp = _temp_name(folder)
    try:
        os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
    except OSError as e:
        raise ParamError(f"{context}: folder {short_repr(folder)} is not writable ({e.strerror})") from None
    _remove(tmp)


def _name_max(folder):
    try:
        return os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


class StagedFolder:
    """A folder of results that appears at ``path`` only when complete.

    The files are written under :attr:`path` (a temporary folder: beside the target when the
    target does not exist yet, else inside it); :meth:`commit` renames the temporary folder onto
    a missing target, or moves each file into an existing one (replacing files of the same name,
    leaving others). On an exception the temporary folder is removed and the target is untouched.
    """

    def __init__(self, target):
        self.target = os.fspath(target)
        if os.path.isdir(self.target):
            self.path = _temp_name(self.target)
        else:
            self.path = _temp_name(os.path.dirname(os.path.abspath(self.target)))
        os.mkdir(self.path)  # mode 0777 less the umask

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if os.path.isdir(self.path):
            shutil.rmtree(self.path, ignore_errors=True)
        return False

    def commit(self, last=None):
        """Move the results into place; ``last``: a relative path moved after every other file."""
        if not os.path.isdir(self.target):
            os.replace(self.path, self.target)
            return
        moves = []
        for root, _, files in os.walk(self.path):
            for name in files:
                rel = os.path.relpath(os.path.join(root, name), self.path)
                moves.append(rel)
        moves.sort(key=lambda rel: rel == last)
        for rel in moves:
            dest = os.path.join(self.target, rel)
            os.makedirs(os.path.dirname(dest), exist_ok=True)
            os.replace(os.path.join(self.path, rel), dest)
        shutil.rmtree(self.path, ignore_errors=True)


def short_repr(value, limit=240):
    """``repr(value)``, cut in the middle past ``limit`` characters, so that a message about a
    100 kB value stays one readable line."""
    text = repr(value)
    if len(text) <= limit:
        return text
    return f"{text[:limit // 2]}…{text[-limit // 6:]} ({len(str(value))} characters)"
