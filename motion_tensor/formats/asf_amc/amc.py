"""Reading Acclaim AMC motion files, and finding the ASF skeleton that belongs to one.

Frames are parsed in one vectorised pass (:func:`_frames_uniform`: a byte
matrix of the lines and one float conversion of every value); a file whose
frames are not uniform or that is malformed goes through the precise
line-by-line scan (:func:`_frames_scan`).
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import MissingSkeletonError, MocapFormatError, MocapFormatWarning
from ...rotations import euler_to_quat, quat_to_matrix
from ...skeleton import Motion, Skeleton
from ..naming import asf_candidates, fps_from_name
from .asf import read_asf
from .text import NUMBER_BYTES, decoded, finite_number, read_lines

__all__ = ["read_amc", "find_skeleton"]

_DEFAULT_FPS = 120.0  # CMU's capture rate, stated nowhere in its files
# Above this many cells the byte matrix of an AMC body is not worth building
# (a line of binary junk would make it huge); the scan handles such files.
_MAX_MATRIX_CELLS = 50_000_000


def find_skeleton(amc_path: str | os.PathLike) -> Path:
    """The ASF file that belongs to an AMC file.

    Looks for HDM05's ``HDM_<actor>.asf`` in the clip's folder or a sibling
    ``asf/`` folder, for CMU's ``<subject>.asf`` beside ``<subject>_<trial>.amc``,
    and otherwise for the only ``.asf`` file in the clip's folder.

    Raises
    ------
    MocapFormatError
        No skeleton found; the message lists where it looked.
    """
    amc_path = Path(amc_path)
    candidates = [amc_path.parent / name for name in asf_candidates(amc_path.stem)]
    candidates += [amc_path.parent.parent / "asf" / name for name in asf_candidates(amc_path.stem)
                   if name.startswith("HDM_")]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    try:
        local = sorted(p for p in amc_path.parent.iterdir() if p.suffix.lower() == ".asf")
    except OSError:
        local = []
    if len(local) == 1:
        return local[0]
    looked = ", ".join(str(c) for c in candidates) or "(the clip's name follows no known pattern)"
    raise MissingSkeletonError(
        f"no skeleton for this AMC file: looked for {looked}"
        + (f" and found {len(local)} .asf files in its folder" if local else
           " and found no .asf file in its folder"), amc_path)


@dataclass
class _Layout:
    """Where each AMC bone's values go: joint index and value count, by bone name."""

    joint: dict[bytes, int]
    count: dict[bytes, int]

    @classmethod
    def of(cls, skeleton: Skeleton) -> "_Layout":
        names = [n.encode("latin-1", "replace") for n in skeleton.names]
        return cls(joint={n: j for j, n in enumerate(names)},
                   count={n: len(skeleton.channels[j]) for j, n in enumerate(names)})

    def required(self) -> set[bytes]:
        return {n for n, c in self.count.items() if c}


def read_amc(path: str | os.PathLike, skeleton: Skeleton | None = None,
             fps: float | None = None) -> Motion:
    """Read an Acclaim motion file.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.amc`` file.
    skeleton : Skeleton, optional
        The skeleton from :func:`read_asf`; found with :func:`find_skeleton`
        when omitted.
    fps : float, optional
        Frame rate used when neither a ``:SAMPLES-PER-SECOND`` line nor an
        HDM05 name suffix (``..._120.amc``) states it; default 120 (CMU).

    Returns
    -------
    Motion
        Local rotations ``C M C⁻¹`` per joint (identity for joints without
        rotation DOFs), the root translation in metres, ``name`` the file
        stem, ``source`` the path; ``metadata`` records ``format``,
        ``units``, ``metres_per_unit``, ``angle_unit``, ``fps_source``
        (``"file"``, ``"name"`` or ``"argument"``/``"default"``),
        ``first_frame`` and ``skeleton_source``.

    Raises
    ------
    MocapFormatError
        Empty or binary files, no complete frame, a frame number out of
        sequence, a bone unknown to the skeleton or listed twice in a frame,
        a frame lacking a bone that has DOFs, a wrong number of values on a
        line, a non-numeric or non-finite value, or a skeleton that is not
        an Acclaim one.

    Warns
    -----
    MocapFormatWarning
        The file's end is damaged (cut off inside a frame, or garbage after
        the last complete frame) and no frame number follows the damage: the
        complete frames are loaded, and the warning is kept in
        ``metadata["warnings"]``, for the reason :func:`~motion_tensor.formats.bvh.read_bvh`
        gives.  Damage followed by more frames is refused.

    Examples
    --------
    >>> motion = read_amc("02_01.amc")               # doctest: +SKIP
    >>> motion.fps, motion.rotations.shape             # doctest: +SKIP
    (120.0, (343, 31, 4))
    """
    path = Path(path)
    if skeleton is None:
        skeleton = read_asf(find_skeleton(path))
    if "metres_per_unit" not in skeleton.metadata:
        raise MissingSkeletonError("the skeleton does not come from an ASF file (no 'metres_per_unit' "
                                   "in its metadata)", path)
    lines = read_lines(path, "AMC")
    while lines and not lines[-1]:
        lines.pop()
    header, first = _read_header(lines, path)
    layout = _Layout.of(skeleton)
    parsed = _frames_uniform(lines, first, layout)
    if parsed is None:
        parsed = _frames_scan(lines, first, layout, path)
    first_frame, n_frames, values, warning = parsed

    angle_unit = header.get("angle_unit", skeleton.metadata.get("angle_unit", "deg"))
    rotations, root_translation = _kinematics(skeleton, n_frames, values, angle_unit == "deg")
    if "fps" in header:
        rate, fps_source = header["fps"], "file"
    elif fps_from_name(path.stem) is not None:
        rate, fps_source = fps_from_name(path.stem), "name"
    else:
        rate, fps_source = (fps, "argument") if fps is not None else (_DEFAULT_FPS, "default")
    if not np.isfinite(rate) or rate <= 0:
        raise MocapFormatError(f"expected a positive frame rate, got {rate}", path)
    metadata = {
        "format": "AMC", "units": skeleton.metadata.get("units", ""),
        "metres_per_unit": skeleton.metadata["metres_per_unit"], "angle_unit": angle_unit,
        "fps_source": fps_source, "first_frame": first_frame,
        "skeleton_source": skeleton.metadata.get("source"),
    }
    if warning is not None:
        message, line = warning
        metadata["warnings"] = [f"line {line}: {message}"]
        warnings.warn(MocapFormatWarning(message, path, line), stacklevel=2)
    return Motion(skeleton=skeleton, fps=rate, root_translation=root_translation,
                  rotations=rotations, name=path.stem, source=str(path), metadata=metadata)


def _read_header(lines: list[bytes], path: Path) -> tuple[dict, int]:
    """Header keywords and the index of the first frame-number line."""
    header: dict = {}
    for index, raw in enumerate(lines):
        if raw.isdigit():
            return header, index
        if not raw or raw.startswith(b"#"):
            continue
        if not raw.startswith(b":"):
            raise MocapFormatError(
                f"expected a header line (':FULLY-SPECIFIED', ':DEGREES', ':RADIANS', "
                f"':SAMPLES-PER-SECOND <rate>', '# comment') or a frame number, "
                f"found {decoded(raw)[:40]!r}", path, index + 1)
        tokens = decoded(raw).split()
        keyword = tokens[0].upper()
        if keyword == ":DEGREES":
            header["angle_unit"] = "deg"
        elif keyword == ":RADIANS":
            header["angle_unit"] = "rad"
        elif keyword == ":SAMPLES-PER-SECOND":
            if len(tokens) != 2:
                raise MocapFormatError("expected ':SAMPLES-PER-SECOND <rate>'", path, index + 1)
            header["fps"] = finite_number(tokens[1], path, index + 1, "the frame rate")
        # :FULLY-SPECIFIED and other keywords change nothing in how frames read.
    raise MocapFormatError("no frames: expected a frame number line after the header",
                           path, len(lines))


def _frames_uniform(lines: list[bytes], first: int, layout: _Layout):
    """Vectorised parse of a body whose frames all list the same bones in the same order.

    Returns ``(first frame number, frame count, {joint: values (F, n)})``, or ``None`` when
    the body is irregular or malformed in any way (the scan then reads it or
    says exactly what is wrong).
    """
    body = lines[first:]
    n_lines = len(body)
    width = max(map(len, body))
    if n_lines * width > _MAX_MATRIX_CELLS:
        return None
    table = np.array(body, dtype=f"S{width}")
    cells = table.view(np.uint8).reshape(n_lines, width)
    # Bone names start with a letter, so rows starting with a digit are the frame numbers.
    frame_rows = np.flatnonzero((cells[:, 0] >= ord("0")) & (cells[:, 0] <= ord("9")))
    period = int(frame_rows[1]) if len(frame_rows) > 1 else n_lines
    n_frames = len(frame_rows)
    if period < 2 or n_lines != n_frames * period \
            or not np.array_equal(frame_rows, np.arange(n_frames) * period):
        return None
    frame_cells = cells[frame_rows]
    digits = (frame_cells >= ord("0")) & (frame_cells <= ord("9"))
    if not (digits | (frame_cells == 0)).all() or digits.sum(axis=1).max() > 15:  # int64-safe
        return None
    numbers = table[frame_rows].astype(np.int64)
    if np.any(np.diff(numbers) != 1):
        return None

    bones = cells.reshape(n_frames, period, width)[:, 1:]  # (F, K, width)
    reference = bones[0]
    blank = reference == ord(" ")
    name_end = np.where(blank.any(axis=1), blank.argmax(axis=1), (reference != 0).sum(axis=1))
    # Every frame must repeat frame 0's name and separator in each slot, and its number of values.
    name_width = min(int(name_end.max()) + 1, width)
    name_part = np.arange(name_width) <= name_end[:, None]  # (K, name_width)
    if np.any((bones[..., :name_width] != reference[:, :name_width]) & name_part):
        return None
    separators = np.count_nonzero(bones == ord(" "), axis=2)
    if np.any(separators != separators[0]):
        return None
    names = [reference[k, :name_end[k]].tobytes() for k in range(period - 1)]
    counts = separators[0]
    if len(set(names)) != len(names) or set(layout.required()) - set(names) \
            or any(n not in layout.count or layout.count[n] != c for n, c in zip(names, counts)):
        return None

    # Blank out frame numbers, names and padding: what remains is every value, in file order.
    numeric = cells.copy()
    numeric[frame_rows] = ord(" ")
    value_cells = numeric.reshape(n_frames, period, width)[:, 1:]
    value_cells[..., :name_width][np.broadcast_to(name_part, value_cells[..., :name_width].shape)] \
        = ord(" ")
    numeric[numeric == 0] = ord(" ")
    if np.bincount(numeric.ravel(), minlength=256)[~NUMBER_BYTES].any():
        return None
    n_values = int(counts.sum())
    with warnings.catch_warnings():
        # A malformed token ('1e', '--1') stops the conversion early, which numpy reports with a
        # DeprecationWarning; the count check below catches it, and the scan then names the token.
        warnings.simplefilter("ignore", DeprecationWarning)
        values = np.fromstring(numeric.tobytes(), dtype=np.float64, sep=" ")
    # Each token of the allowed bytes converts to exactly one number or stops the conversion
    # ('1.2.3' gives two), so the count confirms every token was a well-formed number.
    if values.size != n_frames * n_values or not np.isfinite(values).all():
        return None
    values = values.reshape(n_frames, n_values)
    result, column = {}, 0
    for name, count in zip(names, counts):
        result[layout.joint[name]] = values[:, column:column + count]
        column += count
    return int(numbers[0]), n_frames, result, None


def _frames_scan(lines: list[bytes], first: int, layout: _Layout, path: Path):
    """Line-by-line parse that reads irregular files and pinpoints errors.

    Returns ``(first frame number, frame count, {joint: values (F, n)}, warning)``,
    ``warning`` ``None`` or ``(message, line)`` when the file's end was damaged
    (see :func:`read_amc`) and only its complete frames are returned.
    """
    required = layout.required()
    rows: dict[bytes, list[list[float]]] = {name: [] for name in required}
    first_number = frame_number = frame_line = None
    present: dict[bytes, int] = {}

    def close_frame():
        missing = required - set(present)
        if missing:
            names = ", ".join(sorted(decoded(n) for n in missing))
            raise MocapFormatError(f"frame {frame_number} (starting on line {frame_line}) lacks "
                                   f"bones with DOFs: {names}", path, frame_line)

    try:
        for index in range(first, len(lines)):
            raw, number = lines[index], index + 1
            if not raw or raw.startswith(b"#"):
                continue
            if raw.isdigit():
                if len(raw) > 15:  # also keeps int() clear of Python's limit on digit strings
                    raise MocapFormatError(f"expected a frame number, found {len(raw)} digits",
                                           path, number)
                if frame_number is not None:
                    close_frame()
                    if int(raw) != frame_number + 1:
                        raise MocapFormatError(f"expected frame number {frame_number + 1}, "
                                               f"found {int(raw)}", path, number)
                else:
                    first_number = int(raw)
                frame_number, frame_line, present = int(raw), number, {}
                continue
            tokens = raw.split(b" ")
            name = tokens[0]
            if name not in layout.joint:
                raise MocapFormatError(
                    f"unknown bone {decoded(name)[:40]!r}: expected a frame number or one of the "
                    f"skeleton's bones ({', '.join(sorted(decoded(n) for n in layout.joint))})",
                    path, number)
            if name in present:
                raise MocapFormatError(f"bone {decoded(name)!r} appears twice in frame "
                                       f"{frame_number} (first on line {present[name]})",
                                       path, number)
            expected = layout.count[name]
            if len(tokens) - 1 != expected:
                raise MocapFormatError(f"bone {decoded(name)!r} expects {expected} values, found "
                                       f"{len(tokens) - 1}", path, number)
            if expected:
                rows[name].append([finite_number(decoded(t), path, number, f"bone {decoded(name)!r}")
                                   for t in tokens[1:]])
            present[name] = number
        close_frame()
    except MocapFormatError as error:
        # A damaged end (no frame number follows the bad line) costs only the frames it damaged.
        if any(lines[i].isdigit() for i in range(error.line, len(lines))) or frame_number is None:
            raise
        complete = frame_number - first_number + (1 if required <= set(present) else 0)
        if complete == 0:
            raise
        rows = {name: bone_rows[:complete] for name, bone_rows in rows.items()}
        message = (f"{error.message}; no frame follows, so the file was cut off or ends in "
                   f"garbage: loaded the {complete} complete frames")
        return first_number, complete, _stacked(rows, layout), (message, error.line)
    return first_number, frame_number - first_number + 1, _stacked(rows, layout), None


def _stacked(rows: dict[bytes, list[list[float]]], layout: _Layout) -> dict[int, np.ndarray]:
    return {layout.joint[name]: np.asarray(values, dtype=float).reshape(-1, layout.count[name])
            for name, values in rows.items()}


def _kinematics(skeleton: Skeleton, n_frames: int, values: dict[int, np.ndarray], degrees: bool):
    """Local rotations ``L = C M C⁻¹`` (F, J, 4) and the root translation (F, 3) in metres."""
    dof_rotations = np.zeros((n_frames, skeleton.n_joints, 4))
    dof_rotations[..., 0] = 1.0
    root_translation = np.broadcast_to(skeleton.offsets[0], (n_frames, 3)).copy()
    metres = skeleton.metadata["metres_per_unit"]
    # Joints sharing a DOF order (HDM05: five orders for 29 bones) convert in one call.
    by_order: dict[str, list[tuple[int, np.ndarray]]] = {}
    for joint, joint_values in values.items():
        channels = skeleton.channels[joint]
        rotation_columns = [k for k, c in enumerate(channels) if c.endswith("rotation")]
        for k, channel in enumerate(channels):
            if channel.endswith("position"):
                # AMC root values are absolute positions; axes without a channel keep the ASF position.
                root_translation[:, "XYZ".index(channel[0])] = joint_values[:, k] * metres
        if rotation_columns:
            seq = "".join(channels[k][0].lower() for k in rotation_columns)
            by_order.setdefault(seq, []).append((joint, joint_values[:, rotation_columns]))
    for seq, members in by_order.items():
        joints = [joint for joint, _ in members]
        angles = np.stack([angles for _, angles in members], axis=1)  # (F, n, len(seq))
        dof_rotations[:, joints] = euler_to_quat(angles, seq, degrees=degrees)
    # Conjugation C M C⁻¹ keeps M's scalar part and rotates its vector part by C.
    axis_matrices = quat_to_matrix(skeleton.axis_rotations)  # (J, 3, 3)
    rotations = np.empty_like(dof_rotations)
    rotations[..., 0] = dof_rotations[..., 0]
    # One (F, 3) @ (3, 3) product per joint: far cheaper than two quaternion products.
    rotations[..., 1:] = np.matmul(dof_rotations[..., 1:].transpose(1, 0, 2),
                                   axis_matrices.transpose(0, 2, 1)).transpose(1, 0, 2)
    return rotations, root_translation
