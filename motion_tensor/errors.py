"""The exception family of MotionTensor.

Every error raised on bad input is a :class:`MotionTensorError`, itself a
:class:`ValueError`, so callers can catch one class.  Messages say *where*
(file, line, clip, mode) and *what was expected*.
"""

from __future__ import annotations

import os

__all__ = ["MotionTensorError", "MocapFormatError", "MocapFormatWarning", "ModelFileError",
           "FileWriteError", "MissingSkeletonError", "MissingCellsError"]


class MotionTensorError(ValueError):
    """Base class of every MotionTensor input error."""


def _locate(error, message: str, path, line: int | None) -> str:
    """Set ``message``, ``path`` and ``line`` on ``error``; return its text, ``"path:line: message"``."""
    error.message = message
    error.path = os.fspath(path) if path is not None else None
    error.line = line
    where = error.path or "<input>"
    return f"{where}:{line}: {message}" if line is not None else f"{where}: {message}"


class MocapFormatError(MotionTensorError):
    """A motion-capture file (ASF, AMC, BVH) could not be read.

    Parameters
    ----------
    message : str
        What was wrong and what was expected.
    path : str or os.PathLike, optional
        The file.
    line : int, optional
        1-based line number in that file.

    Examples
    --------
    >>> err = MocapFormatError("expected 'ROOT'", path="walk.bvh", line=3)
    >>> str(err)
    "walk.bvh:3: expected 'ROOT'"
    """

    def __init__(self, message: str, path: str | os.PathLike | None = None,
                 line: int | None = None):
        super().__init__(_locate(self, message, path, line))


class MissingSkeletonError(MocapFormatError):
    """An AMC file whose ASF skeleton was neither given nor found.

    ``message`` says what was looked for; :attr:`advice` is the remedy in the
    Python API's terms, which ``str()`` appends, so an interface can give its
    own remedy instead of rewording the text.

    Examples
    --------
    >>> err = MissingSkeletonError("no skeleton for this AMC file", path="02_01.amc")
    >>> str(err), err.message
    ('02_01.amc: no skeleton for this AMC file; pass skeleton=read_asf(...)', 'no skeleton for this AMC file')
    """

    advice = "pass skeleton=read_asf(...)"

    def __init__(self, message: str, path: str | os.PathLike | None = None,
                 line: int | None = None):
        super().__init__(message, path, line)
        self.args = (f"{self.args[0]}; {self.advice}",)

    def __reduce__(self):
        return type(self), (self.message, self.path, self.line)


class MissingCellsError(MotionTensorError):
    """Grid cells of a tensor without a motion.

    Attributes
    ----------
    missing_cells : list of dict
        The labels (mode -> label) of each empty cell.
    n_cells : int
        Cells in the grid.
    message : str
        What is missing, without :attr:`advice` (the remedy in the Python
        API's terms, which ``str()`` appends).

    Examples
    --------
    >>> err = MissingCellsError([{"actor": "bk", "repetition": 2}], 6)
    >>> err.missing_cells, str(err)
    ([{'actor': 'bk', 'repetition': 2}], "1 of 6 grid cells have no motion: [{'actor': 'bk', 'repetition': 2}]; add the clips or pass fill='impute'")
    """

    advice = "add the clips or pass fill='impute'"

    def __init__(self, missing_cells: list[dict], n_cells: int):
        self.missing_cells = [dict(cell) for cell in missing_cells]
        self.n_cells = int(n_cells)
        self.message = f"{len(self.missing_cells)} of {self.n_cells} grid cells have no motion: " \
                       f"{self.missing_cells}"
        super().__init__(f"{self.message}; {self.advice}")

    def __reduce__(self):
        return type(self), (self.missing_cells, self.n_cells)


class MocapFormatWarning(UserWarning):
    """A motion-capture file was read, but not all of it: e.g. it was cut off mid-frame.

    The motion's ``metadata["warnings"]`` keeps the same text.  Attributes as
    :class:`MocapFormatError` (``message``, ``path``, ``line``).
    """

    def __init__(self, message: str, path: str | os.PathLike | None = None,
                 line: int | None = None):
        super().__init__(_locate(self, message, path, line))


class ModelFileError(MotionTensorError):
    """A saved motion model is corrupted, foreign or of a newer format version."""

    def __init__(self, message: str, path: str | os.PathLike | None = None):
        self.message = message
        self.path = os.fspath(path) if path is not None else None
        super().__init__(f"{self.path or '<model>'}: {message}")


class FileWriteError(MotionTensorError, OSError):
    """A file could not be written; nothing was changed at ``path``.

    Both a :class:`MotionTensorError` (so one ``except`` catches every
    MotionTensor error) and an :class:`OSError` (so code that catches the
    operating system's write errors, as ``open()`` raises them, still does).
    ``errno`` is the underlying error number when there is one; ``filename``
    is the target, never a temporary file.

    Examples
    --------
    >>> err = FileWriteError("/x/y.bvh", "the folder /x does not exist")
    >>> str(err), isinstance(err, ValueError), isinstance(err, OSError)
    ('cannot write /x/y.bvh: the folder /x does not exist', True, True)
    """

    def __init__(self, path: str | os.PathLike, reason: str, errno: int | None = None):
        self.path = os.fspath(path)
        self.reason = reason
        super().__init__(f"cannot write {self.path}: {reason}")
        self.errno = errno
        self.strerror = reason
        self.filename = self.path

    def __str__(self) -> str:
        return self.args[0]  # OSError's own format would put the errno first and quote the path

    def __reduce__(self):
        return type(self), (self.path, self.reason, self.errno)


def quoted(text: str, limit: int = 40) -> str:
    """User input to echo in a message: ``repr`` of ``text`` cut to ``limit`` characters."""
    return repr(text if len(text) <= limit else text[:limit - 3] + "...")
