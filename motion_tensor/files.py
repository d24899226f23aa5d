"""Files: the one atomic write every file MotionTensor writes goes through, and the one JSON reader.

:func:`atomic_write` writes into a temporary file in the target's folder,
flushes and fsyncs it, then renames it over the target (``os.replace``,
atomic on POSIX and Windows).  A reader therefore sees the old file or the
complete new one, never a half-written file, and a failure leaves the target
as it was and no temporary file behind.

Permissions: a new file gets what the user's umask (and the folder's default
ACL) gives, e.g. ``0644`` under umask ``022``: the temporary file is created
with mode ``0666`` and the kernel applies the umask, as for ``open(path, "w")``
(``tempfile.mkstemp`` would make it ``0600``).  An existing target keeps its
permission bits, as it does when a shell or ``open()`` overwrites it in place,
so that a file the user made private or group-writable stays so.

Errors: every failure is one :class:`~motion_tensor.errors.FileWriteError`
naming the target (never the temporary file) and the reason, e.g.
``cannot write /x/y.bvh: the folder /x does not exist``.

Examples
--------
>>> import os, tempfile
>>> path = os.path.join(tempfile.mkdtemp(), "notes.txt")
>>> with atomic_write(path, "w") as f:
...     _ = f.write("hello\\n")
>>> open(path).read()
'hello\\n'
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import secrets
import stat
from collections.abc import Iterator
from typing import IO

from .errors import FileWriteError, MotionTensorError

__all__ = ["atomic_write", "read_json"]

_WRITE_MODES = ("w", "wt", "wb")


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "wb", encoding: str | None = None,
                 newline: str | None = None) -> Iterator[IO]:
    """A file object whose contents replace ``path`` when the ``with`` block ends without error.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.  A symbolic link is followed: the file it points
        to is replaced and the link stays.
    mode : {"wb", "w", "wt"}
        Binary (default) or text.
    encoding : str, optional
        Text modes only; default UTF-8 (not the locale's encoding), so a file
        is the same on every machine.
    newline : str, optional
        Text modes only, as for :func:`open`.

    Yields
    ------
    file object
        Write to it inside the ``with`` block.  Do not close it.

    Raises
    ------
    FileWriteError
        The folder does not exist, a parent is a file, the target is a
        folder, permission is denied, the device fails or fills up (while
        writing, flushing or renaming), or an ``OSError`` escapes the block.
        The message names ``path`` and the reason.  Any other exception from
        the block propagates unchanged.  In every case no temporary file is
        left and an existing file at ``path`` is unchanged.
    MotionTensorError
        ``mode`` is not a write mode, or ``encoding``/``newline`` are given in
        binary mode.
    """
    if mode not in _WRITE_MODES:
        raise MotionTensorError(f"atomic_write mode must be one of {', '.join(_WRITE_MODES)}, "
                                f"got {mode!r}")
    binary = "b" in mode
    if binary and (encoding is not None or newline is not None):
        raise MotionTensorError("atomic_write: encoding and newline apply to text modes only")
    shown = os.fspath(path)
    target = os.path.realpath(shown)
    folder = os.path.dirname(target)
    _check_target(shown, target, folder)
    temporary, descriptor = _create_temporary(shown, target, folder)
    try:
        file = os.fdopen(descriptor, mode, **({} if binary else
                                              {"encoding": encoding or "utf-8",
                                               "newline": newline}))
    except BaseException:
        os.close(descriptor)
        _remove(temporary)
        raise
    try:
        with file:
            yield file
            file.flush()
            os.fsync(file.fileno())
        with contextlib.suppress(FileNotFoundError):
            # An existing target keeps its permission bits (see the module docstring).
            os.chmod(temporary, stat.S_IMODE(os.stat(target).st_mode))
        os.replace(temporary, target)
    except OSError as err:
        _remove(temporary)
        if isinstance(err, FileWriteError):
            raise
        raise FileWriteError(shown, _reason(err, temporary), err.errno) from err
    except BaseException:
        _remove(temporary)
        raise
    _sync_folder(folder)


def _check_target(shown: str, target: str, folder: str) -> None:
    """Raise the clear error for a target that cannot be written, before creating anything."""
    if os.path.isdir(target):
        raise FileWriteError(shown, "it is a folder, not a file", errno.EISDIR)
    if os.path.isdir(folder):
        return
    ancestor = folder
    while not os.path.lexists(ancestor) and os.path.dirname(ancestor) != ancestor:
        ancestor = os.path.dirname(ancestor)
    if os.path.lexists(ancestor) and not os.path.isdir(ancestor):
        raise FileWriteError(shown, f"{ancestor} is a file, not a folder", errno.ENOTDIR)
    raise FileWriteError(shown, f"the folder {folder} does not exist", errno.ENOENT)


def _create_temporary(shown: str, target: str, folder: str) -> tuple[str, int]:
    """A new hidden file beside ``target``, created with mode 0666 so the umask applies."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    for _ in range(100):
        temporary = os.path.join(folder, f".{os.path.basename(target)}.{secrets.token_hex(4)}.tmp")
        try:
            return temporary, os.open(temporary, flags, 0o666)
        except FileExistsError:
            continue
        except OSError as err:
            raise FileWriteError(shown, _reason(err, temporary), err.errno) from err
    raise FileWriteError(shown, f"no free temporary file name in {folder}", errno.EEXIST)


def _reason(err: OSError, temporary: str) -> str:
    """What went wrong, in the OS's words, without the temporary file's name."""
    reason = err.strerror or str(err) or type(err).__name__
    for name in (err.filename, err.filename2):
        if name is not None and os.fspath(name) != temporary:
            reason += f" ({os.fspath(name)})"
    return reason


def _remove(temporary: str) -> None:
    with contextlib.suppress(OSError):
        os.unlink(temporary)


def _sync_folder(folder: str) -> None:
    """Make the rename itself durable (POSIX); a folder that cannot be opened is left alone."""
    if os.name != "posix":
        return
    with contextlib.suppress(OSError):
        descriptor = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(descriptor)
        finally:
            os.close(descriptor)


def read_json(path: str | os.PathLike, what: str = "the file"):
    """The JSON document in the UTF-8 file ``path``.

    A file that cannot be read, is not UTF-8 text or is not JSON raises a
    :class:`~motion_tensor.errors.MotionTensorError` naming the file, the line
    (and column) where the JSON breaks and ``what`` the file was to be, e.g.
    ``walk.json:3: the bone map is not JSON: Expecting ',' delimiter (column 5)``.
    """
    shown = os.fspath(path)
    try:
        with open(shown, encoding="utf-8") as file:
            return json.load(file)
    except OSError as err:
        raise MotionTensorError(f"{shown}: cannot read {what}: {err.strerror or err}") from None
    except UnicodeDecodeError as err:
        raise MotionTensorError(f"{shown}: {what} is not UTF-8 text ({err.reason} at byte {err.start})") \
            from None
    except json.JSONDecodeError as err:
        raise MotionTensorError(f"{shown}:{err.lineno}: {what} is not JSON: {err.msg} (column {err.colno})") \
            from None
