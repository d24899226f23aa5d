"""Reading BVH files: the HIERARCHY parsed to a joint tree, the frames to a Motion in metres.

See :mod:`motion_tensor.formats.bvh` for the format's conventions; units are
inferred by :func:`~motion_tensor.formats.units.length_units`.
"""

from __future__ import annotations

import math
import os
import re
import warnings
from dataclasses import dataclass, field

import numpy as np

from ...errors import MocapFormatError, MocapFormatWarning, MotionTensorError
from ...rotations import euler_to_quat
from ...skeleton import Motion, Skeleton
from ..units import length_units
from .text import Blocks, FrameValues, is_count, last_content_line, read_head, shorten

__all__ = ["read_bvh"]

_CHANNELS = {f"{axis}{kind}": f"{axis.upper()}{kind}"
             for axis in "xyz" for kind in ("position", "rotation")}

# Values converted to quaternions per pass.
_CONVERT_BLOCK_VALUES = 1 << 16

_FRAMES_LINE = re.compile(r"^\s*frames\s*:\s*(\S+)\s*$", re.IGNORECASE)
_FRAME_TIME_LINE = re.compile(r"^\s*frame\s+time\s*:\s*(\S+)\s*$", re.IGNORECASE)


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
            raise MocapFormatError(f"expected '{keyword}', found {shorten(word)!r}", self.path, line)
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
            raise MocapFormatError(f"expected {what}, found {shorten(word)!r}",
                                   self.path, line) from None
        if not math.isfinite(value):
            raise MocapFormatError(f"expected a finite {what}, found {word!r}", self.path, line)
        return value

    def vector(self, what: str) -> tuple[float, float, float]:
        return tuple(self.number(f"{what} {axis} value (a number)") for axis in "xyz")


def _parse_hierarchy(lines: list[str], path: str) -> _Hierarchy:
    """Parse the lines before ``MOTION``; errors name the line and what was expected."""
    tokens = _TokenStream(lines, path)
    if tokens.at_end():
        raise MocapFormatError("empty file; expected a BVH file starting with 'HIERARCHY'", path, 1)
    word, line = tokens.take("'HIERARCHY'")
    if word.lower() != "hierarchy":
        raise MocapFormatError(
            f"not a BVH file: expected 'HIERARCHY' as the first word, found {shorten(word)!r}",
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
                f"found {shorten(word)!r}", path, line)
    if not tokens.at_end():
        word, line = tokens.peek()
        if word.lower() == "root":
            raise MocapFormatError("a second ROOT; only one skeleton per file is supported", path, line)
        raise MocapFormatError(f"expected 'MOTION' after the hierarchy, found {shorten(word)!r}",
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


def _parse_channels(tokens: _TokenStream, joint_name: str) -> tuple[str, ...]:
    word, count_line = tokens.take("the channel count")
    if not is_count(word) or not 0 <= int(word) <= 6:
        raise MocapFormatError(f"expected a channel count 0-6 for joint {joint_name!r}, "
                               f"found {shorten(word)!r}", tokens.path, count_line)
    channels = []
    for k in range(int(word)):
        name, name_line = tokens.take(f"channel {k + 1} of {word} of joint {joint_name!r}")
        canonical = _CHANNELS.get(name.lower())
        if canonical is None:
            raise MocapFormatError(
                f"expected a channel name (Xposition ... Zrotation), channel {k + 1} of {word} "
                f"of joint {joint_name!r}, found {shorten(name)!r}", tokens.path, name_line)
        if canonical in channels:
            raise MocapFormatError(f"channel {canonical} repeated for joint {joint_name!r}",
                                   tokens.path, name_line)
        channels.append(canonical)
    return tuple(channels)


def _parse_end_site(tokens: _TokenStream, hierarchy: _Hierarchy, joint: int, line: int) -> None:
    word, site_line = tokens.take("'Site' after 'End'")
    if word.lower() != "site":
        raise MocapFormatError(f"expected 'Site' after 'End', found {shorten(word)!r}",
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
                                   path, last_content_line(lines))
        match = pattern.match(lines[index])
        if match is None:
            raise MocapFormatError(f"expected '{label}', found {shorten(lines[index].strip())!r}",
                                   path, index + 1)
        values.append((match.group(1), index + 1))
        index += 1
    (count_word, count_line), (time_word, time_line) = values
    if not is_count(count_word):
        raise MocapFormatError(f"expected a frame count (a non-negative integer), "
                               f"found {shorten(count_word)!r}", path, count_line)
    if int(count_word) == 0:
        raise MocapFormatError("the file has no frames ('Frames: 0'); expected a clip of at least one frame",
                               path, count_line)
    try:
        frame_time = float(time_word)
    except ValueError:
        raise MocapFormatError(f"expected a frame time in seconds, found {shorten(time_word)!r}",
                               path, time_line) from None
    if not math.isfinite(frame_time) or frame_time < 0:
        raise MocapFormatError(f"expected a non-negative frame time in seconds, found {time_word!r}",
                               path, time_line)
    return int(count_word), frame_time, time_line, index


def read_bvh(path: str | os.PathLike, scale: float | None = None, fps: float | None = None) -> Motion:
    """Read a BVH file into a :class:`~motion_tensor.skeleton.Motion` in metres.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.bvh`` file.
    scale : float, optional
        Metres per file unit (``0.01`` for centimetres, ``0.0254`` for
        inches).  By default the unit is inferred among the units of
        :data:`~motion_tensor.formats.units.UNIT_SCALES`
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
        blocks = Blocks(file, path)
        lines = read_head(blocks)
        motion_index = next((i for i, line in enumerate(lines) if line.strip().lower() == "motion"),
                            len(lines))
        hierarchy = _parse_hierarchy(lines[:motion_index], path)
        if motion_index == len(lines):
            raise MocapFormatError("missing MOTION section after the hierarchy", path,
                                   last_content_line(lines))
        n_frames, frame_time, time_line, first_data_index = _parse_motion_header(
            lines, motion_index, path)
        frames = FrameValues(n_frames, hierarchy.channel_labels(), path,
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
    units = length_units(scale, hierarchy.rest_extent(), path)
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
