"""BVH text: the file read in blocks of numbered lines, and its frame lines parsed into values.

The file is never held whole (:class:`Blocks`); the frame lines go through
numpy's C parser a block at a time, and a block it rejects is scanned line by
line for the first line that is not a complete frame (:class:`FrameValues`),
which decides between loading the frames before it and refusing the file.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ...errors import MocapFormatError

#: Bytes read per block of lines.
READ_BLOCK_BYTES = 1 << 20


def shorten(word: str, limit: int = 40) -> str:
    """A word of the file to quote in a message, cut to ``limit`` characters."""
    return word if len(word) <= limit else word[:limit] + "..."


def is_count(word: str) -> bool:
    """Whether ``word`` is a count: ASCII digits (``str.isdigit`` also takes '²'), at most 18 of them."""
    return word.isascii() and word.isdigit() and len(word) <= 18


def last_content_line(lines: list[str]) -> int:
    """1-based number of the last line that is not blank (where an early end of file shows)."""
    return next((i + 1 for i in range(len(lines) - 1, -1, -1) if lines[i].strip()), 1)


class Blocks:
    """A BVH file read in blocks of lines: bytes decoded, CR and CRLF made LF, lines numbered from 1.

    The file is never held whole, so a long clip costs the memory of its
    values, not of its text.
    """

    def __init__(self, file, path: str):
        self.file = file
        self.path = path
        self.pending = b""
        self.next_number = 1
        self.at_end = False

    def next(self, encoding: str = "latin-1") -> tuple[int, list[str]] | None:
        """``(number of the first line, lines)`` of the next block, or ``None`` after the last.

        NUL bytes are kept: frame lines take them as any other bad character
        (a crash can leave a file's end zero-filled, which is damage at its
        end); :func:`read_head` refuses them before the frames.
        """
        while not self.at_end:
            try:
                data = self.file.read(READ_BLOCK_BYTES)
            except OSError as err:
                raise MocapFormatError(f"cannot read the BVH file: {err.strerror or err}",
                                       self.path) from err
            if data:
                data = self.pending + data
                # A CR ending the block may be the first half of a CRLF: keep it for the next block.
                keep = 1 if data.endswith(b"\r") else 0
                data, self.pending = data[:len(data) - keep], data[len(data) - keep:]
                if b"\r" in data:  # searching is cheap, replacing is not
                    data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
                cut = data.rfind(b"\n")
                if cut < 0:
                    self.pending = data + self.pending
                    continue
                data, self.pending = data[:cut], data[cut + 1:] + self.pending
            else:
                self.at_end = True
                data = self.pending.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
                self.pending = b""
                if not data:
                    return None
            first = self.next_number
            self.next_number += data.count(b"\n") + 1
            if encoding != "latin-1":
                try:
                    return first, data.decode(encoding).split("\n")
                except UnicodeDecodeError:
                    pass  # names from old exporters; every byte maps to a Latin-1 character
            return first, data.decode("latin-1").split("\n")
        return None


def read_head(blocks: Blocks) -> list[str]:
    """The first blocks of lines: through the two lines after ``MOTION`` (or the whole file).

    A NUL byte before the frames means a binary file, refused; in the frames
    it is damage like any other bad character (see :class:`Blocks`).
    """
    lines: list[str] = []
    motion_at = None
    while True:
        block = blocks.next(encoding="utf-8")
        if block is None:
            end = len(lines)
            break
        lines += block[1]
        if motion_at is None:
            motion_at = next((i for i, line in enumerate(lines)
                              if line.strip().lower() == "motion"), None)
        if motion_at is not None:
            header = [i for i in range(motion_at + 1, len(lines)) if lines[i].strip()][:2]
            if len(header) == 2:
                end = header[1] + 1
                break
    binary = next((i for i in range(end) if "\0" in lines[i]), None)
    if binary is not None:
        raise MocapFormatError("binary data (NUL bytes); expected a text BVH file", blocks.path,
                               binary + 1)
    return lines


class FrameValues:
    """The frame lines as an ``(F, n_channels)`` array, with the leniency of :func:`read_bvh`.

    Blocks of lines go through numpy's C parser at once; a block it rejects
    is scanned line by line, which finds the first line that is not a
    complete frame and decides between loading the frames before it (when
    no complete frame follows: the file was cut off, or has garbage at its
    end) and refusing the file (a bad line between frames).
    """

    def __init__(self, n_frames: int, labels: list[str], path: str, file_size: int,
                 header_end_line: int):
        self.n_frames = n_frames
        self.labels = labels
        self.path = path
        # A frame line takes at least two bytes per value (a digit and a separator or line end),
        # so a wrong 'Frames:' count cannot make this array larger than the file allows.
        capacity = (file_size + 1) // max(1, 2 * len(labels))
        self.values = np.empty((min(n_frames, capacity), len(labels)))
        self.count = 0
        self.last_line = header_end_line   # the last non-blank line so far
        self.problem: tuple[str, int] | None = None   # the first line that is not a complete frame
        self.warning: tuple[str, int] | None = None

    def add(self, first: int, lines: list[str]) -> bool:
        """Take a block of lines starting at line ``first``; ``False`` once the rest can be ignored."""
        rows = [(first + k, line) for k, line in enumerate(lines) if line and not line.isspace()]
        if not rows:
            return True
        self.last_line = rows[-1][0]
        if self.problem is not None:
            return self._after_problem(rows)
        room = self.n_frames - self.count
        frames, extra = rows[:room], rows[room:]
        parsed = self._parse(frames)
        if parsed is None:
            return self._scan(frames + extra)
        self._store(parsed)
        if extra:
            self._ignore_rest(extra[0][0])
            return False
        return True

    def _parse(self, rows: list[tuple[int, str]]) -> np.ndarray | None:
        if not rows or not self.labels:
            return None
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # numpy warns on lines it then rejects anyway
                values = np.loadtxt([line for _, line in rows], dtype=float, comments=None,
                                    ndmin=2)
        except ValueError:
            return None
        if values.shape != (len(rows), len(self.labels)) or not np.isfinite(values).all():
            return None
        return values

    def _store(self, values: np.ndarray) -> None:
        self.values[self.count:self.count + len(values)] = values
        self.count += len(values)

    def _scan(self, rows: list[tuple[int, str]]) -> bool:
        for index, (number, line) in enumerate(rows):
            if self.count == self.n_frames:
                self._ignore_rest(number)
                return False
            row, problem = self._frame(line)
            if problem is not None:
                self.problem = (problem, number)
                return self._after_problem(rows[index + 1:])
            self._store(np.asarray(row, dtype=float).reshape(1, -1))
        return True

    def _frame(self, line: str) -> tuple[list[float] | None, str | None]:
        """A line's values, or what makes it no complete frame."""
        words = line.split()
        frame = self.count + 1
        if len(words) != len(self.labels):
            return None, (f"frame {frame} has {len(words)} values; expected {len(self.labels)} "
                          "(one per channel of the hierarchy)")
        row = []
        for word, label in zip(words, self.labels):
            try:
                value = float(word)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                return None, (f"frame {frame}, channel {label}: expected a finite number, "
                              f"found {shorten(word)!r}")
            row.append(value)
        return row, None

    def _after_problem(self, rows: list[tuple[int, str]]) -> bool:
        """After a bad line, a complete frame means a damaged middle: refuse the file."""
        for _, line in rows:
            if len(line.split()) == len(self.labels) and self._frame(line)[1] is None:
                raise MocapFormatError(*self.problem[:1], self.path, self.problem[1])
        return True

    def _ignore_rest(self, line: int) -> None:
        self.warning = (f"ignored the lines from here on: the {self.n_frames} frames that "
                        "'Frames:' declares end before them", line)

    def result(self) -> tuple[np.ndarray, tuple[str, int] | None]:
        """The values of the complete frames, and the warning to give (message, line), if any."""
        if self.count < self.n_frames:
            if self.count == 0:
                if self.problem is not None:
                    raise MocapFormatError(*self.problem[:1], self.path, self.problem[1])
                raise MocapFormatError(f"file ends before the first of the {self.n_frames} frames "
                                       f"declared by 'Frames:'; expected {len(self.labels)} values "
                                       "per frame line", self.path, self.last_line)
            if self.problem is not None:
                message, line = self.problem
                self.warning = (f"{message}; no complete frame follows, so the file was cut off "
                                f"or ends in garbage: loaded the {self.count} complete frames of "
                                f"the {self.n_frames} declared", line)
            else:
                self.warning = (f"file ends after {self.count} of the {self.n_frames} frames "
                                "declared by 'Frames:' (truncated?): loaded those",
                                self.last_line)
        return self.values[:self.count], self.warning
