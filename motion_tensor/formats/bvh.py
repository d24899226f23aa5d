"""BVH (Biovision Hierarchy) motion files: reading and writing.

A BVH file holds a joint tree (``HIERARCHY``: per joint an ``OFFSET`` from
its parent and the ``CHANNELS`` animated on it, leaf tips as ``End Site``)
and one line of channel values per frame (``MOTION``).  The rotation order
of a joint is the order of its rotation channels, read as moving axes:
``Zrotation Xrotation Yrotation`` means ``R = Rz Rx Ry`` (scipy sequence
``"ZXY"``), and it may differ between joints of one file.  Position channels
give the joint's local position, replacing its ``OFFSET``; the root's become
the motion's root translation.  Units are not declared in the format: they
are inferred from the rest height of the skeleton unless ``scale`` is given.

:func:`read_bvh` returns a :class:`~motion_tensor.skeleton.Motion` in metres
with w-first local quaternions; :func:`save_bvh` writes one back, so that this
reader and Blender's ``io_anim_bvh`` importer reproduce its world joint
positions.

Examples
--------
>>> import os, tempfile
>>> import numpy as np
>>> from motion_tensor import Motion, Skeleton
>>> skeleton = Skeleton(names=["hips", "spine", "head"], parents=[-1, 0, 1],
...                     offsets=[[0, 0.9, 0], [0, 0.5, 0], [0, 0.3, 0]],
...                     end_sites={2: [0, 0.2, 0]})
>>> motion = Motion(skeleton, fps=30, root_translation=[[0, 0.9, 0]] * 2,
...                 rotations=np.tile([1.0, 0, 0, 0], (2, 3, 1)))
>>> path = os.path.join(tempfile.mkdtemp(), "stand.bvh")
>>> save_bvh(motion, path)
>>> again = read_bvh(path)
>>> again.skeleton.names, again.metadata["units"]
(('hips', 'spine', 'head'), 'm')
>>> bool(np.allclose(again.positions(), motion.positions(), atol=1e-9))
True
"""

from __future__ import annotations

import math
import os
import re
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import MocapFormatError, MocapFormatWarning, MotionTensorError
from ..files import atomic_write
from ..rotations import euler_to_quat, quat_normalize, quat_to_euler
from ..skeleton import Motion, Skeleton

__all__ = ["read_bvh", "save_bvh", "UNIT_SCALES"]

#: Metres per file unit of the length units BVH files are found in.  ``cmu`` is the length
#: unit of CMU's ASF files (``:units length 0.45``: 1/0.45 inch), which the most widely shared
#: BVH conversion of the CMU database keeps.
UNIT_SCALES = {"m": 1.0, "cm": 0.01, "inch": 0.0254, "cmu": 0.0254 / 0.45}

# A rest skeleton's largest extent (its height, or a T-pose's arm span) in metres, for people from
# a four-year-old child (about 1 m) to a tall adult's arm span (about 2.1 m).  The range is
# narrower than the factor 2.22 between the two closest candidate units (inch and cmu), so at
# most one unit puts a file in it; rigs outside it for every unit get the unit nearest the
# typical height (ratio-wise).
_PLAUSIBLE_HEIGHT_M = (0.95, 2.1)
_TYPICAL_HUMAN_HEIGHT_M = 1.7

_CHANNELS = {f"{axis}{kind}": f"{axis.upper()}{kind}"
             for axis in "xyz" for kind in ("position", "rotation")}

# Used for joints that have no rotation channels to copy the order from.
_DEFAULT_ROTATION_ORDER = "ZXY"

# Values formatted per write in save_bvh (about 1 MB of text), values converted to quaternions
# per pass in read_bvh, and bytes read per block of lines.
_WRITE_BLOCK_VALUES = 1 << 16
_CONVERT_BLOCK_VALUES = 1 << 16
_READ_BLOCK_BYTES = 1 << 20

_FRAMES_LINE = re.compile(r"^\s*frames\s*:\s*(\S+)\s*$", re.IGNORECASE)
_FRAME_TIME_LINE = re.compile(r"^\s*frame\s+time\s*:\s*(\S+)\s*$", re.IGNORECASE)


# --------------------------------------------------------------------------- reading

@dataclass
class _Hierarchy:
    """The HIERARCHY section as parsed, lengths still in file units."""

    names: list[str] = field(default_factory=list)
    parents: list[int] = field(default_factory=list)
    offsets: list[tuple[float, float, float]] = field(default_factory=list)
    channels: list[tuple[str, ...]] = field(default_factory=list)
    end_sites: dict[int, tuple[float, float, float]] = field(default_factory=dict)

    def channel_labels(self) -> list[str]:
        """``"<joint> <channel>"`` for every value of a frame line, in file order."""
        return [f"{name} {channel}" for name, chans in zip(self.names, self.channels)
                for channel in chans]

    def rest_extent(self) -> float:
        """Largest extent along one axis of the rest pose (joints and end sites), file units."""
        offsets = np.asarray(self.offsets, dtype=float)
        world = np.zeros_like(offsets)
        for j, parent in enumerate(self.parents):
            world[j] = offsets[j] + (world[parent] if parent >= 0 else 0.0)
        tips = [world[j] + np.asarray(off) for j, off in self.end_sites.items()]
        points = np.vstack([world] + tips) if tips else world
        return float(np.max(np.ptp(points, axis=0)))


class _TokenStream:
    """Whitespace-separated words of the hierarchy lines, each with its 1-based line number."""

    def __init__(self, lines: list[str], path: str):
        self.items = [(word, number) for number, line in enumerate(lines, 1)
                      for word in line.split()]
        self.path = path
        self.pos = 0
        self.last_line = self.items[-1][1] if self.items else 1

    def at_end(self) -> bool:
        return self.pos >= len(self.items)

    def peek(self) -> tuple[str, int]:
        return self.items[self.pos]

    def take(self, expected: str) -> tuple[str, int]:
        if self.at_end():
            raise MocapFormatError(f"file ends inside the hierarchy; expected {expected}",
                                   self.path, self.last_line)
        item = self.items[self.pos]
        self.pos += 1
        return item

    def expect(self, keyword: str) -> int:
        word, line = self.take(f"'{keyword}'")
        if word.lower() != keyword.lower():
            raise MocapFormatError(f"expected '{keyword}', found {_shorten(word)!r}", self.path, line)
        return line

    def rest_of_line(self, line: int) -> list[str]:
        words = []
        while not self.at_end() and self.items[self.pos][1] == line:
            words.append(self.items[self.pos][0])
            self.pos += 1
        return words

    def number(self, what: str) -> float:
        word, line = self.take(what)
        try:
            value = float(word)
        except ValueError:
            raise MocapFormatError(f"expected {what}, found {_shorten(word)!r}",
                                   self.path, line) from None
        if not math.isfinite(value):
            raise MocapFormatError(f"expected a finite {what}, found {word!r}", self.path, line)
        return value

    def vector(self, what: str) -> tuple[float, float, float]:
        return tuple(self.number(f"{what} {axis} value (a number)") for axis in "xyz")


def _shorten(word: str, limit: int = 40) -> str:
    return word if len(word) <= limit else word[:limit] + "..."


def _parse_hierarchy(lines: list[str], path: str) -> _Hierarchy:
    """Parse the lines before ``MOTION``; errors name the line and what was expected."""
    tokens = _TokenStream(lines, path)
    if tokens.at_end():
        raise MocapFormatError("empty file; expected a BVH file starting with 'HIERARCHY'", path, 1)
    word, line = tokens.take("'HIERARCHY'")
    if word.lower() != "hierarchy":
        raise MocapFormatError(
            f"not a BVH file: expected 'HIERARCHY' as the first word, found {_shorten(word)!r}",
            path, line)
    root_line = tokens.expect("ROOT")
    hierarchy = _Hierarchy()
    # The joints whose braces are open, innermost last, each with the line of its brace.
    stack: list[tuple[int, int]] = []
    has_offset: list[bool] = []
    _open_joint(tokens, hierarchy, stack, has_offset, parent=-1, keyword_line=root_line)
    while stack:
        joint, brace_line = stack[-1]
        name = hierarchy.names[joint]
        word, line = tokens.take(f"'}}' closing joint {name!r} (opened on line {brace_line})")
        key = word.lower()
        if key == "}":
            if not has_offset[joint]:
                raise MocapFormatError(f"joint {name!r} has no OFFSET", path, line)
            stack.pop()
        elif key == "offset":
            if has_offset[joint]:
                raise MocapFormatError(f"second OFFSET for joint {name!r}", path, line)
            hierarchy.offsets[joint] = tokens.vector("OFFSET")
            has_offset[joint] = True
        elif key == "channels":
            hierarchy.channels[joint] = _parse_channels(tokens, name)
        elif key == "joint":
            _open_joint(tokens, hierarchy, stack, has_offset, parent=joint, keyword_line=line)
        elif key == "end":
            _parse_end_site(tokens, hierarchy, joint, line)
        elif key == "root":
            raise MocapFormatError("a second ROOT inside a joint; expected 'JOINT' or 'End Site'",
                                   path, line)
        else:
            raise MocapFormatError(
                f"expected OFFSET, CHANNELS, JOINT, End Site or '}}' in joint {name!r}, "
                f"found {_shorten(word)!r}", path, line)
    if not tokens.at_end():
        word, line = tokens.peek()
        if word.lower() == "root":
            raise MocapFormatError("a second ROOT; only one skeleton per file is supported", path, line)
        raise MocapFormatError(f"expected 'MOTION' after the hierarchy, found {_shorten(word)!r}",
                               path, line)
    return hierarchy


def _open_joint(tokens: _TokenStream, hierarchy: _Hierarchy, stack: list, has_offset: list,
                parent: int, keyword_line: int) -> None:
    words = tokens.rest_of_line(keyword_line)
    brace_on_line = bool(words) and words[-1] == "{"
    if brace_on_line:
        words = words[:-1]
    if not words:
        raise MocapFormatError("expected a joint name after ROOT/JOINT", tokens.path, keyword_line)
    # Blender's importer also joins names containing spaces with underscores.
    name = "_".join(words)
    if name in hierarchy.names:
        raise MocapFormatError(f"duplicate joint name {name!r}", tokens.path, keyword_line)
    brace_line = keyword_line if brace_on_line else tokens.expect("{")
    hierarchy.names.append(name)
    hierarchy.parents.append(parent)
    hierarchy.offsets.append((0.0, 0.0, 0.0))
    hierarchy.channels.append(())
    has_offset.append(False)
    stack.append((len(hierarchy.names) - 1, brace_line))


def _is_count(word: str) -> bool:
    """Whether ``word`` is a count: ASCII digits (``str.isdigit`` also takes '²'), at most 18 of them."""
    return word.isascii() and word.isdigit() and len(word) <= 18


def _parse_channels(tokens: _TokenStream, joint_name: str) -> tuple[str, ...]:
    word, count_line = tokens.take("the channel count")
    if not _is_count(word) or not 0 <= int(word) <= 6:
        raise MocapFormatError(f"expected a channel count 0-6 for joint {joint_name!r}, "
                               f"found {_shorten(word)!r}", tokens.path, count_line)
    channels = []
    for k in range(int(word)):
        name, name_line = tokens.take(f"channel {k + 1} of {word} of joint {joint_name!r}")
        canonical = _CHANNELS.get(name.lower())
        if canonical is None:
            raise MocapFormatError(
                f"expected a channel name (Xposition ... Zrotation), channel {k + 1} of {word} "
                f"of joint {joint_name!r}, found {_shorten(name)!r}", tokens.path, name_line)
        if canonical in channels:
            raise MocapFormatError(f"channel {canonical} repeated for joint {joint_name!r}",
                                   tokens.path, name_line)
        channels.append(canonical)
    return tuple(channels)


def _parse_end_site(tokens: _TokenStream, hierarchy: _Hierarchy, joint: int, line: int) -> None:
    word, site_line = tokens.take("'Site' after 'End'")
    if word.lower() != "site":
        raise MocapFormatError(f"expected 'Site' after 'End', found {_shorten(word)!r}",
                               tokens.path, site_line)
    words = tokens.rest_of_line(site_line)  # some exporters name the end site; it carries no data
    if not (words and words[-1] == "{"):
        tokens.expect("{")
    if joint in hierarchy.end_sites:
        raise MocapFormatError(f"second End Site for joint {hierarchy.names[joint]!r}",
                               tokens.path, line)
    tokens.expect("OFFSET")
    hierarchy.end_sites[joint] = tokens.vector("End Site OFFSET")
    tokens.expect("}")


def _parse_motion_header(lines: list[str], motion_index: int,
                         path: str) -> tuple[int, float, int, int]:
    """``Frames:`` and ``Frame Time:`` after the MOTION line.

    Returns the frame count, the frame time, the line number of the frame
    time and the index of the first line after it.
    """
    index = motion_index + 1
    values = []
    for label, pattern in (("Frames: <count>", _FRAMES_LINE), ("Frame Time: <seconds>", _FRAME_TIME_LINE)):
        while index < len(lines) and not lines[index].strip():
            index += 1
        if index >= len(lines):
            raise MocapFormatError(f"file ends in the MOTION header; expected '{label}'",
                                   path, _last_content_line(lines))
        match = pattern.match(lines[index])
        if match is None:
            raise MocapFormatError(f"expected '{label}', found {_shorten(lines[index].strip())!r}",
                                   path, index + 1)
        values.append((match.group(1), index + 1))
        index += 1
    (count_word, count_line), (time_word, time_line) = values
    if not _is_count(count_word):
        raise MocapFormatError(f"expected a frame count (a non-negative integer), "
                               f"found {_shorten(count_word)!r}", path, count_line)
    if int(count_word) == 0:
        raise MocapFormatError("the file has no frames ('Frames: 0'); expected a clip of at least one frame",
                               path, count_line)
    try:
        frame_time = float(time_word)
    except ValueError:
        raise MocapFormatError(f"expected a frame time in seconds, found {_shorten(time_word)!r}",
                               path, time_line) from None
    if not math.isfinite(frame_time) or frame_time < 0:
        raise MocapFormatError(f"expected a non-negative frame time in seconds, found {time_word!r}",
                               path, time_line)
    return int(count_word), frame_time, time_line, index


class _Blocks:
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
        end); :func:`_read_head` refuses them before the frames.
        """
        while not self.at_end:
            try:
                data = self.file.read(_READ_BLOCK_BYTES)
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


def _read_head(blocks: _Blocks) -> list[str]:
    """The first blocks of lines: through the two lines after ``MOTION`` (or the whole file).

    A NUL byte before the frames means a binary file, refused; in the frames
    it is damage like any other bad character (see :class:`_Blocks`).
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


class _FrameValues:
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
                              f"found {_shorten(word)!r}")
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


def _last_content_line(lines: list[str]) -> int:
    """1-based number of the last line that is not blank (where an early end of file shows)."""
    return next((i + 1 for i in range(len(lines) - 1, -1, -1) if lines[i].strip()), 1)


def _choose_scale(scale: float | None, hierarchy: _Hierarchy, path: str) -> dict:
    """Metres per file unit, and how it was chosen, as the motion's metadata records it."""
    if scale is not None:
        scale = float(scale)
        if not math.isfinite(scale) or scale <= 0:
            raise MocapFormatError(f"scale must be a positive number of metres per file unit, "
                                   f"got {scale}", path)
        units = next((unit for unit, s in UNIT_SCALES.items() if math.isclose(s, scale)), "custom")
        return {"units": units, "scale": scale, "units_source": "argument"}
    extent = hierarchy.rest_extent()
    if not 1e-12 < extent < 1e12:
        return {"units": "m", "scale": 1.0,
                "units_source": f"default (rest height {extent:.3g} file units says nothing)"}
    heights = {unit: extent * metres for unit, metres in UNIT_SCALES.items()}
    low, high = _PLAUSIBLE_HEIGHT_M
    plausible = [unit for unit, height in heights.items() if low <= height <= high]
    if plausible:
        units = plausible[0]
        reason = f"the only unit giving a human size ({low:g}-{high:g} m)"
    else:
        units = min(heights, key=lambda unit: abs(math.log(heights[unit] / _TYPICAL_HUMAN_HEIGHT_M)))
        reason = (f"no unit gives a human size ({low:g}-{high:g} m); the one closest to "
                  f"{_TYPICAL_HUMAN_HEIGHT_M:g} m")
    return {"units": units, "scale": UNIT_SCALES[units],
            "units_source": f"inferred from rest height {extent:.6g} file units = "
                            f"{heights[units]:.3g} m in {units}: {reason}"}


def read_bvh(path: str | os.PathLike, scale: float | None = None, fps: float | None = None) -> Motion:
    """Read a BVH file into a :class:`~motion_tensor.skeleton.Motion` in metres.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.bvh`` file.
    scale : float, optional
        Metres per file unit (``0.01`` for centimetres, ``0.0254`` for
        inches).  By default the unit is inferred among :data:`UNIT_SCALES`
        (metres, centimetres, inches and CMU's ASF unit of 1/0.45 inch): the
        one that makes the rest skeleton's largest extent a human size,
        0.95-2.1 m (a small child's height to a tall adult's arm span; at
        most one unit can), else the one closest to 1.7 m.
    fps : float, optional
        Frame rate to use instead of the file's ``Frame Time``.

    Returns
    -------
    Motion
        Joints in file order (depth first).  ``root_translation`` holds the
        root's position channels (its ``OFFSET`` if it has none); non-root
        position channels replace that joint's rest offset and are returned
        in ``Motion.offsets`` (``None`` when no joint other than the root has
        any).  A joint's axes without a position channel are 0, as in
        Blender's importer.  ``skeleton.channels`` keeps the channel names per
        joint in file order; ``metadata`` (of the motion and the skeleton)
        records ``units``, ``scale`` (metres per file unit) and how they were
        chosen, and the file's ``frame_time``.

    Raises
    ------
    MocapFormatError
        For anything that is not a well-formed BVH file (empty, binary,
        missing sections, a malformed hierarchy, a bad line between frames,
        ``Frames: 0`` or no complete frame), with the file, the line and what
        was expected.

    Warns
    -----
    MocapFormatWarning
        The file was cut off (fewer complete frames than ``Frames:``
        declares, possibly a partial last line) or has lines after its last
        complete frame that are not frames (or lines beyond the declared
        count): the complete frames are loaded and the warning is also kept
        in ``metadata["warnings"]``; a file cut off also gets
        ``metadata["truncated"] = {"kept": frames loaded, "declared": count}``.  Blender's importer and most others
        load such files too, and an interrupted export or copy is the usual
        cause: the frames it holds are good.  A bad line *followed* by
        complete frames is refused instead, since loading around it would
        drop or shift frames in the middle of the clip.

    Notes
    -----
    The rotation of a joint with channels ``Zrotation Xrotation Yrotation``
    is ``Rz(z) Rx(x) Ry(y)`` acting on column vectors (moving axes, scipy
    sequence ``"ZXY"``), so a child's world position is its parent's plus
    the parent's world rotation applied to the child's offset.
    """
    path = os.fspath(path)
    try:
        file = open(path, "rb")
    except OSError as err:
        raise MocapFormatError(f"cannot read the BVH file: {err.strerror or err}", path) from err
    with file:
        blocks = _Blocks(file, path)
        lines = _read_head(blocks)
        motion_index = next((i for i, line in enumerate(lines) if line.strip().lower() == "motion"),
                            len(lines))
        hierarchy = _parse_hierarchy(lines[:motion_index], path)
        if motion_index == len(lines):
            raise MocapFormatError("missing MOTION section after the hierarchy", path,
                                   _last_content_line(lines))
        n_frames, frame_time, time_line, first_data_index = _parse_motion_header(
            lines, motion_index, path)
        frames = _FrameValues(n_frames, hierarchy.channel_labels(), path,
                              os.fstat(file.fileno()).st_size, time_line)
        block = (first_data_index + 1, lines[first_data_index:])
        del lines
        while block is not None and frames.add(*block):
            block = blocks.next()
    values, warning = frames.result()
    del frames
    if fps is None:
        if frame_time <= 0 or not math.isfinite(1.0 / frame_time):
            raise MocapFormatError(f"'Frame Time' is {frame_time}; expected a positive frame time, "
                                   "or pass fps= to read this file", path, time_line)
        fps = 1.0 / frame_time
    units = _choose_scale(scale, hierarchy, path)
    units["format"] = "bvh"
    units["frame_time"] = frame_time
    metadata = dict(units)
    if warning is not None:
        message, line = warning
        metadata["warnings"] = [f"line {line}: {message}"]
        if len(values) < n_frames:
            metadata["truncated"] = {"kept": len(values), "declared": n_frames}
        warnings.warn(MocapFormatWarning(message, path, line), stacklevel=2)

    length = units["scale"]
    rest_offsets = np.asarray(hierarchy.offsets, dtype=float) * length
    rotations, root_translation, offsets = _channels_to_motion(hierarchy, values, rest_offsets, length)
    del values  # before the Motion makes its own copy of the rotations
    try:
        skeleton = Skeleton(
            names=hierarchy.names, parents=hierarchy.parents, offsets=rest_offsets,
            channels=hierarchy.channels, up_axis="y", metadata=dict(units),
            end_sites={j: np.asarray(off) * length for j, off in hierarchy.end_sites.items()})
        return Motion(skeleton, fps=fps, root_translation=root_translation, rotations=rotations,
                      name=os.path.splitext(os.path.basename(path))[0], source=path,
                      offsets=offsets, metadata=metadata)
    except MotionTensorError as error:
        raise MocapFormatError(str(error), path) from None


def _channels_to_motion(hierarchy: _Hierarchy, values: np.ndarray, rest_offsets: np.ndarray,
                        length: float) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Local quaternions, root translation and animated offsets from the frame values.

    Rotations are converted a block of frames at a time, so the conversion's
    temporaries stay small next to the clip, however long it is.
    """
    n_frames, n_joints = values.shape[0], len(hierarchy.names)
    rotation_groups: dict[str, tuple[list[int], list[list[int]]]] = {}
    position_columns: list[tuple[int, int, int]] = []  # (joint, axis, column)
    column = 0
    for joint, channels in enumerate(hierarchy.channels):
        order, columns = "", []
        for channel in channels:
            axis = "XYZ".index(channel[0])
            if channel.endswith("rotation"):
                order += channel[0]
                columns.append(column)
            else:
                position_columns.append((joint, axis, column))
            column += 1
        if order:
            group = rotation_groups.setdefault(order, ([], []))
            group[0].append(joint)
            group[1].append(columns)

    rotations = np.empty((n_frames, n_joints, 4))
    rotating = [j for joints, _ in rotation_groups.values() for j in joints]
    static = np.setdiff1d(np.arange(n_joints), rotating)
    rotations[:, static] = (1.0, 0.0, 0.0, 0.0)
    block = max(1, _CONVERT_BLOCK_VALUES // max(1, len(rotating)))
    for order, (joints, columns) in rotation_groups.items():
        columns = np.asarray(columns)
        for start in range(0, n_frames, block):
            frames = slice(start, start + block)
            rotations[frames, joints] = euler_to_quat(values[frames][:, columns], order, degrees=True)

    root_translation = np.broadcast_to(rest_offsets[0], (n_frames, 3)).copy()
    animated = sorted({j for j, _, _ in position_columns if j != 0})
    offsets = None
    if animated:
        offsets = np.broadcast_to(rest_offsets, (n_frames, n_joints, 3)).copy()
        offsets[:, animated] = 0.0  # axes without a position channel are 0, as in Blender
    if any(j == 0 for j, _, _ in position_columns):
        root_translation[:] = 0.0
    for joint, axis, column in position_columns:
        target = root_translation[:, axis] if joint == 0 else offsets[:, joint, axis]
        np.multiply(values[:, column], length, out=target)
    if offsets is not None:
        offsets[:, 0] = root_translation
    return rotations, root_translation, offsets


# --------------------------------------------------------------------------- writing

# Angles are written to 1e-8 degrees: a rotation smaller than half of that is identity in the file.
_ANGLE_DIGITS = 8
_IDENTITY_ANGLE = np.radians(0.5 * 10.0 ** -_ANGLE_DIGITS)


def _export_channels(motion: Motion) -> list[tuple[str, ...]]:
    """Channels written per joint: the joints' own set, completed where a value needs it.

    A joint that rotates in the skeleton (:meth:`~motion_tensor.skeleton.Skeleton.rotating_joints`),
    or whose rotation is not the identity in some frame, gets three rotation
    channels in its own order (completed with the missing axes; ``ZXY`` when
    it has none): ASF axis frames make a one-DOF rotation a rotation about a
    tilted axis, which needs all three.  Other joints get none, so that a
    clip keeps its rotating joints (HDM05's ``lhipjoint``/``rhipjoint`` have
    no DOFs) and mixes with its source file in one model.  The root, and
    joints that had position channels or whose offsets are animated, get
    ``Xposition Yposition Zposition`` first.
    """
    skeleton = motion.skeleton
    if motion.offsets is None:
        moving = np.zeros(skeleton.n_joints, dtype=bool)
    else:
        moving = np.any(motion.offsets != skeleton.offsets, axis=(0, 2))
    rotating = np.zeros(skeleton.n_joints, dtype=bool)
    rotating[skeleton.rotating_joints()] = True
    if motion.n_frames:
        # |(x, y, z)| = sin(angle / 2), precise for small angles (w = cos(angle / 2) is not).
        sine = np.linalg.norm(quat_normalize(motion.rotations)[..., 1:], axis=-1).max(axis=0)
        rotating |= sine > math.sin(0.5 * _IDENTITY_ANGLE)
    layout = []
    for joint, channels in enumerate(skeleton.channels):
        positioned = joint == 0 or moving[joint] or any(c.endswith("position") for c in channels)
        written = [f"{axis}position" for axis in "XYZ"] if positioned else []
        if rotating[joint]:
            order = [c[0] for c in channels if c.endswith("rotation")] or list(_DEFAULT_ROTATION_ORDER)
            order += [axis for axis in "XYZ" if axis not in order]
            written += [f"{axis}rotation" for axis in order]
        layout.append(tuple(written))
    return layout


def _frame_values(motion: Motion, layout: list[tuple[str, ...]], scale: float) -> np.ndarray:
    """The ``(F, n_channels)`` frame values: positions in file units, rotations in degrees."""
    n_frames = motion.n_frames
    local_positions = motion.local_offsets().copy()
    local_positions[:, 0] = motion.root_translation
    rotations = quat_normalize(motion.rotations)
    values = np.empty((n_frames, sum(len(c) for c in layout)))
    rotation_groups: dict[str, tuple[list[int], list[int]]] = {}
    column = 0
    for joint, channels in enumerate(layout):
        if channels[:1] == ("Xposition",):
            values[:, column:column + 3] = local_positions[:, joint] / scale
            column += 3
        if channels[-1:] and channels[-1].endswith("rotation"):
            order = "".join(c[0] for c in channels[-3:])
            group = rotation_groups.setdefault(order, ([], []))
            group[0].append(joint)
            group[1].append(column)
            column += 3
    for order, (joints, starts) in rotation_groups.items():
        with warnings.catch_warnings():
            # At gimbal lock scipy still returns angles of the same rotation; nothing is lost.
            warnings.filterwarnings("ignore", message="Gimbal lock detected")
            angles = quat_to_euler(rotations[:, joints], order, degrees=True)
        # Per-channel unwrapping keeps curves free of 360-degree jumps; each angle's rotation is unchanged.
        angles = np.unwrap(angles, period=360.0, axis=0) if n_frames > 1 else angles
        columns = np.asarray(starts)[:, None] + np.arange(3)
        values[:, columns] = angles
    return values


def _hierarchy_lines(skeleton: Skeleton, layout: list[tuple[str, ...]], names: list[str],
                     scale: float, length_format: str) -> list[str]:
    """The HIERARCHY section, joints depth first (children in skeleton order)."""
    children = [skeleton.children(joint) for joint in range(skeleton.n_joints)]
    vector = " ".join([length_format] * 3)
    lines = ["HIERARCHY"]
    # Explicit stack of (joint, depth, opening?) so deep chains need no recursion.
    stack: list[tuple[int, int, bool]] = [(0, 0, True)]
    while stack:
        joint, depth, opening = stack.pop()
        indent = "\t" * depth
        if not opening:
            lines.append(f"{indent}}}")
            continue
        keyword = "ROOT" if depth == 0 else "JOINT"
        channels = layout[joint]
        lines += [f"{indent}{keyword} {names[joint]}", f"{indent}{{",
                  f"{indent}\tOFFSET {vector % tuple(skeleton.offsets[joint] / scale)}",
                  f"{indent}\tCHANNELS {' '.join([str(len(channels)), *channels])}"]
        if joint in skeleton.end_sites or not children[joint]:
            # BVH needs a tip on every leaf; without a known one it sits on the joint.
            tip = skeleton.end_sites.get(joint, np.zeros(3)) / scale
            lines += [f"{indent}\tEnd Site", f"{indent}\t{{",
                      f"{indent}\t\tOFFSET {vector % tuple(tip)}", f"{indent}\t}}"]
        stack.append((joint, depth, False))
        stack.extend((child, depth + 1, True) for child in reversed(children[joint]))
    return lines


def _depth_first_order(skeleton: Skeleton) -> list[int]:
    """Joint indices in the order :func:`_hierarchy_lines` writes them (and a reader reads them)."""
    order, stack = [], [0]
    while stack:
        joint = stack.pop()
        order.append(joint)
        stack.extend(reversed(skeleton.children(joint)))
    return order


def _file_names(skeleton: Skeleton) -> list[str]:
    """Joint names as written: whitespace becomes ``_`` (a BVH name is one word)."""
    names = ["_".join(name.split()) for name in skeleton.names]
    if any(not name for name in names):
        raise MotionTensorError("cannot write BVH: a joint has an empty name")
    if len(set(names)) != len(names):
        raise MotionTensorError("cannot write BVH: joint names collide once spaces become '_'")
    return names


def save_bvh(motion: Motion, path: str | os.PathLike, *, scale: float = 1.0) -> None:
    """Write ``motion`` as a BVH file that reads back to the same world positions.

    Parameters
    ----------
    motion : Motion
        Any motion: read from BVH, from ASF/AMC, or built in code.
    path : str or os.PathLike
        Destination, used as given: no extension is added (a script may
        want any name; the Blender operator adds ``.bvh`` to a bare name, as
        Blender's exporters do).  Written through
        :func:`~motion_tensor.files.atomic_write`: a failure leaves any
        existing file untouched and no temporary file; a new file gets the
        umask's permissions.
    scale : float, default 1.0
        Metres per file unit of the written lengths: ``1.0`` writes metres
        (what Blender's importer expects at ``global_scale=1``), ``0.01``
        centimetres.

    Notes
    -----
    Joints keep their rotating/static split: a joint that rotates (or moves
    away from the identity in some frame) gets three rotation channels in
    its own rotation order (completed with the missing axes; ``ZXY`` when
    it has none), decomposed from the full local quaternions, so ASF axis
    frames and joints with fewer DOFs lose nothing; a joint without
    rotation channels and at the identity throughout gets none, so an
    exported HDM05 clip has the rotating joints of its AMC source.  The
    root, and joints whose offsets are animated or that had position
    channels, get ``Xposition Yposition Zposition`` first.  Joint names are
    kept (whitespace becomes ``_``); joints are written depth first, which
    is the skeleton's order for skeletons read from files.  Leaf joints
    without an end site get an ``End Site`` at offset 0.  Lengths are
    written to 1e-9 m and angles to 1e-8 degrees, far below the 1e-6 m the
    round trip is held to.

    Raises
    ------
    FileWriteError
        The file cannot be written (missing folder, a parent that is a file,
        permissions, a full device); the message names ``path``.
    MotionTensorError
        If the motion has no frames or non-finite values, ``scale`` is not
        positive, or joint names cannot be written.
    """
    path = os.fspath(path)
    scale = float(scale)
    if not math.isfinite(scale) or scale <= 0:
        raise MotionTensorError(f"cannot write {path}: scale must be positive metres per unit, got {scale}")
    skeleton = motion.skeleton
    arrays = [motion.root_translation, motion.rotations, skeleton.offsets,
              *skeleton.end_sites.values()] + ([] if motion.offsets is None else [motion.offsets])
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise MotionTensorError(f"cannot write {path}: motion {motion.name!r} has non-finite values")
    if motion.n_frames == 0:  # the reader refuses 'Frames: 0': write no file it cannot read
        raise MotionTensorError(f"cannot write {path}: motion {motion.name!r} has no frames")
    names = _file_names(skeleton)
    layout = _export_channels(motion)
    length_format = f"%.{max(0, math.ceil(9 + math.log10(scale)))}f"
    values = _frame_values(motion, layout, scale)
    order = _depth_first_order(skeleton)
    columns = np.cumsum([0] + [len(c) for c in layout])
    file_columns = np.concatenate([np.arange(columns[j], columns[j + 1]) for j in order])
    row_format = " ".join(length_format if channel.endswith("position") else f"%.{_ANGLE_DIGITS}f"
                          for j in order for channel in layout[j]) + "\n"
    frame_time = repr(1.0 / motion.fps)
    header = _hierarchy_lines(skeleton, layout, names, scale, length_format)
    header += ["MOTION", f"Frames: {motion.n_frames}", f"Frame Time: {frame_time}"]
    values = values[:, file_columns]
    with atomic_write(path, "w", newline="\n") as f:
        f.write("\n".join(header) + "\n")
        # Blocks of frames keep the text in memory small next to the values, however long the clip.
        block = max(1, _WRITE_BLOCK_VALUES // len(file_columns))
        for start in range(0, motion.n_frames, block):
            rows = values[start:start + block]
            f.write((row_format * len(rows)) % tuple(rows.ravel().tolist()))
