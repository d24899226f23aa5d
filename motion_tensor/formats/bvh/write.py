"""Writing BVH files: a Motion as a HIERARCHY and frame lines that read back to its world positions."""

from __future__ import annotations

import math
import os
import warnings

import numpy as np

from ...errors import MotionTensorError
from ...files import atomic_write
from ...rotations import quat_normalize, quat_to_euler
from ...skeleton import Motion, Skeleton

__all__ = ["save_bvh"]

# Used for joints that have no rotation channels to copy the order from.
_DEFAULT_ROTATION_ORDER = "ZXY"
# Values formatted per write (about 1 MB of text).
_WRITE_BLOCK_VALUES = 1 << 16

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
