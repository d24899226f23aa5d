"""atomic_write: complete files or none, the user's umask, one clear error naming the target."""

from __future__ import annotations

import errno
import io
import os
import pickle
import stat

import pytest

from motion_tensor import FileWriteError, MotionTensorError
from motion_tensor.files import atomic_write

pytestmark = pytest.mark.skipif(os.name != "posix", reason="permission bits and umask are POSIX")


@pytest.fixture
def umask():
    """Set the process umask for one test, restoring it afterwards."""
    previous = os.umask(0o022)
    os.umask(previous)

    def set_umask(value):
        os.umask(value)
    yield set_umask
    os.umask(previous)


def leftovers(folder):
    return sorted(name for name in os.listdir(folder) if name.endswith(".tmp"))


def mode_of(path):
    return stat.S_IMODE(os.stat(path).st_mode)


def test_writes_binary_and_text(tmp_path):
    with atomic_write(tmp_path / "a.bin") as f:
        f.write(b"\x00\x01")
    with atomic_write(tmp_path / "b.txt", "w", newline="\n") as f:
        f.write("caf\u00e9\n")
    assert (tmp_path / "a.bin").read_bytes() == b"\x00\x01"
    assert (tmp_path / "b.txt").read_bytes() == "caf\u00e9\n".encode("utf-8")
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("mask, expected", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_new_files_get_the_umask_mode(tmp_path, umask, mask, expected):
    umask(mask)
    with atomic_write(tmp_path / "new.bvh") as f:
        f.write(b"x")
    assert mode_of(tmp_path / "new.bvh") == expected


def test_an_existing_file_keeps_its_mode(tmp_path, umask):
    umask(0o022)
    target = tmp_path / "private.bvh"
    target.write_bytes(b"old")
    os.chmod(target, 0o600)
    with atomic_write(target) as f:
        f.write(b"new")
    assert target.read_bytes() == b"new" and mode_of(target) == 0o600


def test_a_symlink_is_followed(tmp_path):
    real = tmp_path / "real.bvh"
    real.write_bytes(b"old")
    link = tmp_path / "link.bvh"
    link.symlink_to(real)
    with atomic_write(link) as f:
        f.write(b"new")
    assert link.is_symlink() and real.read_bytes() == b"new"


def check_failure(error, target, reason_part):
    message = str(error.value)
    assert message.startswith(f"cannot write {target}: "), message
    assert reason_part in message
    assert ".tmp" not in message
    assert isinstance(error.value, MotionTensorError) and isinstance(error.value, OSError)
    assert error.value.filename == str(target)


def test_missing_folder(tmp_path):
    target = tmp_path / "nowhere" / "deeper" / "y.bvh"
    with pytest.raises(FileWriteError) as error:
        with atomic_write(target) as f:
            f.write(b"x")
    check_failure(error, target, f"the folder {target.parent} does not exist")
    assert error.value.errno == errno.ENOENT
    assert list(tmp_path.iterdir()) == []


def test_parent_is_a_file(tmp_path):
    (tmp_path / "clip.bvh").write_bytes(b"old")
    target = tmp_path / "clip.bvh" / "sub" / "y.bvh"
    with pytest.raises(FileWriteError) as error:
        with atomic_write(target) as f:
            f.write(b"x")
    check_failure(error, target, f"{tmp_path / 'clip.bvh'} is a file, not a folder")
    assert (tmp_path / "clip.bvh").read_bytes() == b"old"


def test_target_is_a_folder(tmp_path):
    (tmp_path / "takes").mkdir()
    with pytest.raises(FileWriteError) as error:
        with atomic_write(tmp_path / "takes") as f:
            f.write(b"x")
    check_failure(error, tmp_path / "takes", "it is a folder")
    assert leftovers(tmp_path) == []


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores permission bits")
def test_read_only_folder(tmp_path):
    folder = tmp_path / "locked"
    folder.mkdir()
    os.chmod(folder, 0o500)
    try:
        with pytest.raises(FileWriteError) as error:
            with atomic_write(folder / "y.bvh") as f:
                f.write(b"x")
    finally:
        os.chmod(folder, 0o700)
    check_failure(error, folder / "y.bvh", "Permission denied")
    assert list(folder.iterdir()) == []


def enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


@pytest.mark.parametrize("where", ["write", "fsync", "replace"])
def test_device_full_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch, where):
    target = tmp_path / "y.bvh"
    target.write_bytes(b"old contents")
    if where == "replace":
        monkeypatch.setattr(os, "replace", enospc)
    elif where == "fsync":
        monkeypatch.setattr(os, "fsync", enospc)
    with pytest.raises(FileWriteError) as error:
        with atomic_write(target, "w") as f:
            f.write("new " * 10)
            if where == "write":
                monkeypatch.setattr(f, "write", enospc)
                f.write("more")
    check_failure(error, target, "No space left on device")
    assert error.value.errno == errno.ENOSPC
    assert target.read_bytes() == b"old contents"
    assert leftovers(tmp_path) == []


class FullDevice(io.RawIOBase):
    """A file descriptor on a device that is full: every write fails with ENOSPC."""

    def __init__(self, descriptor):
        self.descriptor = descriptor

    def writable(self):
        return True

    def fileno(self):
        return self.descriptor

    def write(self, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    def close(self):
        if not self.closed:
            os.close(self.descriptor)
        super().close()


def test_enospc_while_buffered_data_is_flushed(tmp_path, monkeypatch):
    target = tmp_path / "y.bvh"
    monkeypatch.setattr(os, "fdopen", lambda descriptor, mode, **kwargs:
                        io.BufferedWriter(FullDevice(descriptor)))
    with pytest.raises(FileWriteError, match="No space left on device"):
        with atomic_write(target) as f:
            f.write(b"x" * 100)   # buffered: the failure shows when the helper flushes
    assert not target.exists() and leftovers(tmp_path) == []


def test_an_exception_in_the_block_propagates_unchanged(tmp_path):
    target = tmp_path / "y.bvh"
    target.write_bytes(b"old")
    with pytest.raises(KeyError, match="mine"):
        with atomic_write(target) as f:
            f.write(b"half")
            raise KeyError("mine")
    assert target.read_bytes() == b"old" and leftovers(tmp_path) == []


def test_bad_modes_are_refused(tmp_path):
    for mode in ("r", "a", "w+", "xb"):
        with pytest.raises(MotionTensorError, match="mode"):
            with atomic_write(tmp_path / "y", mode):
                pass
    with pytest.raises(MotionTensorError, match="text modes"):
        with atomic_write(tmp_path / "y", "wb", encoding="utf-8"):
            pass
    assert list(tmp_path.iterdir()) == []


def test_the_error_pickles_with_its_fields():
    error = pickle.loads(pickle.dumps(FileWriteError("/x/y.bvh", "the folder /x does not exist",
                                                     errno.ENOENT)))
    assert str(error) == "cannot write /x/y.bvh: the folder /x does not exist"
    assert (error.path, error.errno, error.filename) == ("/x/y.bvh", errno.ENOENT, "/x/y.bvh")


def test_read_json_names_the_file_the_line_and_what_it_was_to_be(tmp_path):
    from motion_tensor.files import read_json
    path = tmp_path / "preset.json"
    path.write_text('{"a": [1, 2],\n "b": 3\n "c": 4}\n', encoding="utf-8")
    with pytest.raises(MotionTensorError, match=r"preset\.json:3: the bone map is not JSON: Expecting ',' "
                                                r"delimiter \(column 2\)"):
        read_json(path, "the bone map")
    path.write_bytes(b'{"name": "Gr\xfcn"}')  # Latin-1, as old exporters wrote
    with pytest.raises(MotionTensorError, match=r"preset\.json: the session is not UTF-8 text \(invalid start "
                                                r"byte at byte 12\)"):
        read_json(path, "the session")
    with pytest.raises(MotionTensorError, match=r"missing\.json: cannot read segment override: No such file"):
        read_json(tmp_path / "missing.json", "segment override")
    path.write_text('{"name": "Grün", "values": [1.5, null]}', encoding="utf-8")
    assert read_json(path) == {"name": "Grün", "values": [1.5, None]}
