"""Skeletons, motions and forward kinematics.

A :class:`Skeleton` is a joint tree in rest pose; a :class:`Motion` animates
it with per-frame local rotations (w-first unit quaternions) and a root
translation.  Joints are indexed in the skeleton's order everywhere, parents
always come before their children, and time is axis 0.  Units are metres and
seconds; the up axis is the file's (``"y"`` for the files we read).

Forward kinematics runs level by level through the tree, each level a few
vectorised passes over all its joints and frames, so there is no Python loop
over frames.

Examples
--------
>>> import numpy as np
>>> skel = Skeleton(names=["root", "spine"], parents=[-1, 0],
...                 offsets=[[0, 0, 0], [0, 0.5, 0]])
>>> rot = np.tile([1.0, 0, 0, 0], (2, 2, 1))
>>> motion = Motion(skel, fps=30, root_translation=np.zeros((2, 3)), rotations=rot)
>>> motion.positions()[0, 1]
array([0. , 0.5, 0. ])
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from .errors import MotionTensorError
from .rotations import quat_normalize, quat_to_spinor, spinor_to_quat

__all__ = ["Skeleton", "Motion", "json_safe"]

#: Version of the layout :meth:`Skeleton.to_dict` writes; :meth:`Skeleton.from_dict` refuses newer ones.
SKELETON_DICT_VERSION = 1


@dataclass(eq=False)
class Skeleton:
    """A joint hierarchy in rest pose.

    Parameters
    ----------
    names : sequence of str
        Joint names, unique.  Parents come before their children.
    parents : sequence of int
        Parent index of each joint, ``-1`` for the root (exactly one).
    offsets : array_like, shape (J, 3)
        Rest offset of each joint's origin from its parent's origin, in
        metres, in the parent's frame (all rest rotations are identity).  The
        root's offset is its rest position.
    channels : sequence of tuple of str, optional
        Per joint, the animation channels as read, BVH-style names
        (``"Xposition"``, ``"Zrotation"``, ...) in file order; kept so that an
        exporter writes the same channels and rotation order back.
    end_sites : dict of int to array_like (3,), optional
        Offsets of end sites (tips of leaf bones) from their joint, metres.
    up_axis : str
        ``"y"`` or ``"z"``: the file's up axis, kept as read.
    axis_rotations : array_like, shape (J, 4), optional
        ASF ``axis`` frames C as w-first quaternions (identity for BVH), so
        that the file's DOF values ``M`` can be recovered from local
        rotations ``L = C M C^-1``.
    metadata : dict
        Free-form facts about the source (format, units, scale).
    """

    names: tuple[str, ...]
    parents: np.ndarray
    offsets: np.ndarray
    channels: tuple[tuple[str, ...], ...] = ()
    end_sites: dict[int, np.ndarray] = field(default_factory=dict)
    up_axis: str = "y"
    axis_rotations: np.ndarray | None = None
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        self.names = tuple(str(n) for n in self.names)
        self.parents = np.asarray(self.parents, dtype=np.int64).reshape(-1)
        self.offsets = np.asarray(self.offsets, dtype=float).reshape(-1, 3)
        n = len(self.names)
        if not self.channels:
            self.channels = tuple(() for _ in range(n))
        self.channels = tuple(tuple(c) for c in self.channels)
        if self.axis_rotations is None:
            self.axis_rotations = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        self.axis_rotations = np.asarray(self.axis_rotations, dtype=float).reshape(n, 4)
        self.end_sites = {int(k): np.asarray(v, dtype=float).reshape(3)
                          for k, v in self.end_sites.items()}
        if self.up_axis not in ("y", "z"):
            raise MotionTensorError(f"skeleton up axis must be 'y' or 'z', got {self.up_axis!r}")
        if not (len(self.parents) == len(self.offsets) == len(self.channels) == n):
            raise MotionTensorError(
                f"skeleton arrays disagree: {n} names, {len(self.parents)} parents, "
                f"{len(self.offsets)} offsets, {len(self.channels)} channel lists")
        if len(set(self.names)) != n:
            raise MotionTensorError("skeleton joint names must be unique")
        if n == 0 or np.count_nonzero(self.parents < 0) != 1 or self.parents[0] != -1:
            raise MotionTensorError("skeleton needs exactly one root, as joint 0")
        if np.any(self.parents[1:] >= np.arange(1, n)):
            raise MotionTensorError("skeleton parents must come before their children")
        self._levels = _tree_levels(self.parents)
        self.has_children = np.zeros(n, dtype=bool)
        self.has_children[self.parents[1:]] = True

    @property
    def n_joints(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """Index of the joint called ``name``."""
        try:
            return self.names.index(name)
        except ValueError:
            raise MotionTensorError(f"skeleton has no joint {name!r}") from None

    def children(self, joint: int) -> list[int]:
        """Indices of the direct children of ``joint``."""
        return [int(c) for c in np.flatnonzero(self.parents == joint)]

    def rotation_channels(self, joint: int) -> tuple[str, ...]:
        """The rotation channels of ``joint`` in file order (e.g. ``("Zrotation", "Xrotation")``)."""
        return tuple(c for c in self.channels[joint] if c.endswith("rotation"))

    def rotating_joints(self) -> np.ndarray:
        """Indices of joints with at least one rotation channel (all joints if channels are unknown)."""
        known = any(self.channels)
        return np.array([j for j in range(self.n_joints)
                         if not known or self.rotation_channels(j)], dtype=np.int64)

    def layout_differences(self, other: "Skeleton", channels: bool = False) -> list[str]:
        """What keeps ``other`` from sharing a model with this skeleton, one line per mismatch.

        Empty when both have the same joint names in the same order, the same
        parents and the same rotating joints (:meth:`rotating_joints`), which
        is what a quaternion pose vector depends on, and the same up axis (the
        axes its rotations are in); bone lengths may differ.
        With ``channels``, the rotation channels of every joint must agree
        too (Euler-angle pose vectors depend on them).

        Examples
        --------
        >>> a = Skeleton(names=["root", "hip"], parents=[-1, 0], offsets=[[0, 1, 0], [0, 0, 0]],
        ...              channels=[("Xposition", "Yposition", "Zposition", "Xrotation"), ()])
        >>> b = Skeleton(names=["root", "hip"], parents=[-1, 0], offsets=[[0, 1, 0], [0, 0, 0]],
        ...              channels=[("Xposition", "Yposition", "Zposition", "Xrotation"),
        ...                        ("Zrotation", "Xrotation", "Yrotation")])
        >>> a.layout_differences(b)
        ["joint 'hip' rotates in one skeleton only"]
        """
        if self.names != other.names:
            only_here = [n for n in self.names if n not in other.names]
            only_there = [n for n in other.names if n not in self.names]
            found = [f"joints only in one skeleton: {', '.join(only_here)}"] if only_here else []
            found += [f"joints only in the other skeleton: {', '.join(only_there)}"] if only_there \
                else []
            return found or ["the same joints in a different order"]
        found = [f"joint {name!r} has parent {_parent_name(self, j)!r} in one skeleton, "
                 f"{_parent_name(other, j)!r} in the other"
                 for j, name in enumerate(self.names) if self.parents[j] != other.parents[j]]
        if self.up_axis != other.up_axis:  # the same rotation is another turn in other axes
            found.append(f"up axis {self.up_axis!r} in one skeleton, {other.up_axis!r} in the other")
        here, there = set(self.rotating_joints().tolist()), set(other.rotating_joints().tolist())
        found += [f"joint {self.names[j]!r} rotates in one skeleton only"
                  for j in sorted(here ^ there)]
        if channels:
            found += [f"joint {name!r} has rotation channels "
                      f"{' '.join(self.rotation_channels(j)) or '(none)'} in one skeleton, "
                      f"{' '.join(other.rotation_channels(j)) or '(none)'} in the other"
                      for j, name in enumerate(self.names)
                      if self.rotation_channels(j) != other.rotation_channels(j)]
        return found

    def rest_positions(self) -> np.ndarray:
        """Rest-pose joint origins ``(J, 3)`` in metres."""
        pos = np.zeros((self.n_joints, 3))
        for level in self._levels:
            parent = self.parents[level]
            pos[level] = np.where((parent >= 0)[:, None], pos[np.maximum(parent, 0)], 0.0) \
                + self.offsets[level]
        return pos

    def to_dict(self) -> dict[str, Any]:
        """The skeleton as plain JSON values, for :meth:`from_dict`.

        Lists, strings, numbers and dicts with string keys only, so
        ``json.dumps`` takes it as it is (Python's ``json`` writes and reads
        back the infinite DOF limits ASF files may declare).  Floats are kept
        as they are, so ``Skeleton.from_dict(json.loads(json.dumps(d)))``
        gives back every array bit for bit.  ``metadata`` goes through
        :func:`json_safe` (tuples become lists, numpy values plain numbers).

        Examples
        --------
        >>> skeleton = Skeleton(names=["root", "head"], parents=[-1, 0],
        ...                     offsets=[[0, 1, 0], [0, 0.5, 0]], end_sites={1: [0, 0.2, 0]})
        >>> d = skeleton.to_dict()
        >>> d["names"], d["end_sites"]
        (['root', 'head'], {'1': [0.0, 0.2, 0.0]})
        >>> Skeleton.from_dict(d).offsets.tolist() == skeleton.offsets.tolist()
        True
        """
        return {
            "version": SKELETON_DICT_VERSION,
            "names": list(self.names),
            "parents": self.parents.tolist(),
            "offsets": self.offsets.tolist(),
            "channels": [list(c) for c in self.channels],
            "end_sites": {str(j): self.end_sites[j].tolist() for j in sorted(self.end_sites)},
            "up_axis": self.up_axis,
            "axis_rotations": self.axis_rotations.tolist(),
            "metadata": json_safe(self.metadata),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Skeleton":
        """The skeleton :meth:`to_dict` described.

        Raises
        ------
        MotionTensorError
            ``data`` is not such a description (not a mapping, a field missing
            or malformed, a newer ``version``), or describes an inconsistent
            skeleton; the message names the field.
        """
        if not isinstance(data, Mapping):
            raise MotionTensorError(f"a skeleton description must be a dict, got "
                                    f"{type(data).__name__}")
        version = data.get("version", SKELETON_DICT_VERSION)
        if not isinstance(version, int) or not 1 <= version <= SKELETON_DICT_VERSION:
            raise MotionTensorError(f"skeleton description version {version!r} is not supported "
                                    f"(this MotionTensor reads up to {SKELETON_DICT_VERSION})")
        missing = [key for key in ("names", "parents", "offsets") if key not in data]
        if missing:
            raise MotionTensorError(f"skeleton description lacks {', '.join(missing)}")
        fields = {}
        for key in ("names", "parents", "offsets", "channels", "end_sites", "up_axis",
                    "axis_rotations", "metadata"):
            if key not in data:
                continue
            value = data[key]
            if key == "end_sites":
                if not isinstance(value, Mapping):
                    raise MotionTensorError("skeleton description: end_sites must map joint "
                                            "indices to offsets")
                try:
                    value = {int(joint): offset for joint, offset in value.items()}
                except (TypeError, ValueError):
                    raise MotionTensorError("skeleton description: end_sites keys must be joint "
                                            f"indices, got {list(value)[:5]}") from None
            elif key == "metadata":
                value = dict(value)
            fields[key] = value
        try:
            return cls(**fields)
        except MotionTensorError:
            raise
        except (TypeError, ValueError) as error:
            raise MotionTensorError(f"skeleton description is malformed: {error}") from None

    def _plan(self, oriented: np.ndarray) -> tuple[tuple[_Level, ...], np.ndarray]:
        """The forward-kinematics plan for the joints flagged in ``oriented``, cached."""
        oriented = np.asarray(oriented, dtype=bool)
        plans = self.__dict__.setdefault("_plans", {})  # also for skeletons unpickled from before the cache
        key = oriented.tobytes()
        if key not in plans:
            plans[key] = _kinematic_plan(self.parents, self._levels, oriented)
        return plans[key]


# Quaternions normalised per pass in Motion (2 MB): a long clip costs one copy, not three.
_NORMALISE_BLOCK = 1 << 16


def _unit_quaternions(rotations) -> np.ndarray:
    """A normalised copy of ``rotations`` (zero quaternions become the identity), as
    :func:`~motion_tensor.rotations.quat_normalize` gives it, made a block at a time."""
    q = np.array(rotations, dtype=float)
    if q.ndim == 0 or q.shape[-1] != 4:
        return quat_normalize(q)  # the shape check of Motion reports it
    flat = q.reshape(-1, 4)
    for start in range(0, len(flat), _NORMALISE_BLOCK):
        block = flat[start:start + _NORMALISE_BLOCK]
        block[...] = quat_normalize(block)
    return q


def _parent_name(skeleton: Skeleton, joint: int) -> str:
    parent = int(skeleton.parents[joint])
    return skeleton.names[parent] if parent >= 0 else "(none: the root)"


def json_safe(value: Any) -> Any:
    """``value`` as plain JSON values: mappings with string keys, lists, strings, numbers, None.

    Tuples and numpy arrays become lists, numpy scalars Python numbers, paths
    strings; any other object its ``str``.  Floats are kept exactly,
    infinities included.
    """
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return str(value)


def _rows(index: Sequence[int]) -> slice | np.ndarray:
    """``index`` as a slice when it is one row repeated or a run of rows (no gather), else an array."""
    index = np.asarray(index, dtype=np.int64)
    if len(index) and np.all(index == index[0]):
        return slice(int(index[0]), int(index[0]) + 1)  # broadcasts over the level
    if len(index) and np.all(np.diff(index) == 1):
        return slice(int(index[0]), int(index[-1]) + 1)
    return index


@dataclass(frozen=True)
class _Level:
    """One tree level of the forward kinematics, with its gathers precomputed."""

    joints: np.ndarray                    # the level's joints (skeleton order)
    rows: slice                           # their rows of the orientation array (and of _vector_terms)
    parent_rows: slice | np.ndarray       # the parents' rows of the orientation array
    oriented_rows: slice                  # rows receiving an orientation at this level
    oriented_joints: slice | np.ndarray   # those joints' rows of the local rotations
    oriented_parent_rows: slice | np.ndarray


def _kinematic_plan(parents: np.ndarray, levels: list[np.ndarray], oriented: np.ndarray
                    ) -> tuple[tuple[_Level, ...], np.ndarray]:
    """Levels below the root, and the orientation row of each joint.

    Orientation rows follow the levels, oriented joints first and siblings
    together, so that each level writes one run of rows and reads its
    parents' rows as a run where the tree allows it.
    """
    row = np.zeros(len(parents), dtype=np.int64)
    plan = []
    next_row = 1
    for level in levels[1:]:
        level = np.array(sorted(level, key=lambda j: (not oriented[j], row[parents[j]])),
                         dtype=np.int64)
        row[level] = np.arange(next_row, next_row + len(level))
        n_oriented = int(np.count_nonzero(oriented[level]))
        plan.append(_Level(
            joints=level, rows=slice(next_row, next_row + len(level)), parent_rows=_rows(row[parents[level]]),
            oriented_rows=slice(next_row, next_row + n_oriented),
            oriented_joints=_rows(level[:n_oriented]),
            oriented_parent_rows=_rows(row[parents[level[:n_oriented]]])))
        next_row += len(level)
    return tuple(plan), row


def _compose(a: np.ndarray, b: np.ndarray, local: np.ndarray, out: np.ndarray) -> None:
    """``out = (a + b j) local``, spinors: ``a, b (k, F)``, ``local, out (k, 2, F)``."""
    np.multiply(a, local[:, 0], out=out[:, 0])
    scratch = np.conjugate(local[:, 1])
    scratch *= b
    out[:, 0] -= scratch
    np.multiply(a, local[:, 1], out=out[:, 1])
    np.conjugate(local[:, 0], out=scratch)
    scratch *= b
    out[:, 1] += scratch


def _vector_terms(v: np.ndarray) -> tuple[np.ndarray, ...]:
    """What :func:`_rotate` takes of vectors ``v (k, 3)`` or ``(k, 3, F)``: ``x``, ``p = y + z i``, ``p̄``,
    ``-i x`` and ``-2 i x`` (``(k, 1)`` or ``(k, F)``), found once for all the levels of the rest offsets."""
    x = v[:, 0, None] if v.ndim == 2 else v[:, 0]
    p = v[:, 1, None] + 1j * v[:, 2, None] if v.ndim == 2 else v[:, 1] + 1j * v[:, 2]
    return x, p, np.conjugate(p), -1j * x, -2j * x


def _rotate(a: np.ndarray, b: np.ndarray, x: np.ndarray, p: np.ndarray, p_conjugate: np.ndarray,
            minus_ix: np.ndarray, minus_2ix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vectors (:func:`_vector_terms`) rotated by unit spinors ``(a, b)``: ``x (k, F)`` and ``y + z i (k, F)``.

    With ``p = y + z i``, ``x' = x (|a|^2 - |b|^2) + 2 Im(a conj(b) p)`` and
    ``p' = a^2 p + b^2 conj(p) - 2 i x a b``, evaluated as
    ``x' = 2 Im(a conj(b p̄ - i x a)) - x`` (unit spinors) and
    ``p' = a (a p - 2 i x b) + b (b p̄)`` to share products.
    """
    bp = b * p_conjugate
    scratch = a * minus_ix
    scratch += bp
    np.conjugate(scratch, out=scratch)
    scratch *= a
    x_rotated = scratch.imag * 2.0
    x_rotated -= x
    p_rotated = a * p
    np.multiply(b, minus_2ix, out=scratch)
    p_rotated += scratch
    p_rotated *= a
    bp *= b
    p_rotated += bp
    return x_rotated, p_rotated


def _tree_levels(parents: np.ndarray) -> list[np.ndarray]:
    depth = np.zeros(len(parents), dtype=np.int64)
    for j in range(1, len(parents)):  # parents precede children, so one pass suffices
        depth[j] = depth[parents[j]] + 1
    return [np.flatnonzero(depth == d) for d in range(depth.max() + 1)]


@dataclass(eq=False)
class Motion:
    """An animated skeleton.

    Parameters
    ----------
    skeleton : Skeleton
    fps : float
        Frames per second.
    root_translation : array_like, shape (F, 3)
        World position of the root joint per frame, metres.
    rotations : array_like, shape (F, J, 4)
        Local joint rotations per frame, w-first quaternions, normalised on
        construction.  The root's is its world orientation.
    name : str
        Clip name (usually the file stem).
    source : str, optional
        Path the clip was read from.
    labels : dict
        Natural-mode labels such as ``actor``, ``style``, ``repetition``.
    offsets : array_like, shape (F, J, 3), optional
        Per-frame local joint offsets, for files that animate non-root joint
        translations; ``None`` uses the skeleton's rest offsets.
    metadata : dict
        Free-form facts (detected units, scale, take number, ...).
    """

    skeleton: Skeleton
    fps: float
    root_translation: np.ndarray
    rotations: np.ndarray
    name: str = ""
    source: str | None = None
    labels: dict[str, Any] = field(default_factory=dict)
    offsets: np.ndarray | None = None
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        self.fps = float(self.fps)
        self.root_translation = np.asarray(self.root_translation, dtype=float)
        # Unit quaternions once, here, so kinematics and metrics can rely on it.
        self.rotations = _unit_quaternions(self.rotations)
        n_joints = self.skeleton.n_joints
        if self.rotations.ndim != 3 or self.rotations.shape[1:] != (n_joints, 4):
            raise MotionTensorError(
                f"motion {self.name!r}: rotations must have shape (F, {n_joints}, 4), "
                f"got {self.rotations.shape}")
        n_frames = self.rotations.shape[0]
        if self.root_translation.shape != (n_frames, 3):
            raise MotionTensorError(
                f"motion {self.name!r}: root_translation must have shape ({n_frames}, 3), "
                f"got {self.root_translation.shape}")
        if self.offsets is not None:
            self.offsets = np.asarray(self.offsets, dtype=float)
            if self.offsets.shape != (n_frames, n_joints, 3):
                raise MotionTensorError(
                    f"motion {self.name!r}: offsets must have shape ({n_frames}, {n_joints}, 3), "
                    f"got {self.offsets.shape}")
        if not np.isfinite(self.fps) or self.fps <= 0:
            raise MotionTensorError(f"motion {self.name!r}: fps must be positive, got {self.fps}")

    @property
    def n_frames(self) -> int:
        return self.rotations.shape[0]

    @property
    def duration(self) -> float:
        """Length in seconds, ``n_frames / fps``."""
        return self.n_frames / self.fps

    def __len__(self) -> int:
        return self.n_frames

    def __getitem__(self, frames) -> "Motion":
        """Frame slicing: ``motion[10:50]``, ``motion[::4]`` or an index array."""
        if isinstance(frames, (int, np.integer)):
            frames = slice(frames, frames + 1 if frames != -1 else None)
        step = frames.step if isinstance(frames, slice) and frames.step else 1
        return self.copy(
            fps=self.fps / step,
            root_translation=self.root_translation[frames].copy(),
            rotations=self.rotations[frames].copy(),
            offsets=None if self.offsets is None else self.offsets[frames].copy(),
        )

    def copy(self, **changes) -> "Motion":
        """A copy with some fields replaced; arrays not replaced are copied, labels and metadata too."""
        fields = dict(
            skeleton=self.skeleton, fps=self.fps, name=self.name, source=self.source,
            labels=dict(self.labels), metadata=dict(self.metadata),
        )
        for key in ("root_translation", "rotations", "offsets"):
            if key not in changes:
                value = getattr(self, key)
                fields[key] = None if value is None else value.copy()
        fields.update(changes)
        return Motion(**fields)

    def local_offsets(self) -> np.ndarray:
        """Local joint offsets ``(F, J, 3)``: rest offsets, or the animated ones."""
        if self.offsets is not None:
            return self.offsets
        return np.broadcast_to(self.skeleton.offsets, (self.n_frames,) + self.skeleton.offsets.shape)

    def _forward_kinematics(self, all_rotations: bool = False, end_sites: Sequence[int] = ()
                            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World orientations, their rows, and points ``(J + E, F, 3)``.

        Orientations are spinors ``(J, 2, F)`` (see
        :func:`~motion_tensor.rotations.quat_to_spinor`) in the plan's row
        order, ``rows[j]`` being joint ``j``'s row.  Points are the joint
        origins, then the end sites of the joints in ``end_sites``.  Time is
        last so that each tree level is a few passes over contiguous rows;
        complex arithmetic does four to six flops per pass, which halves the
        passes of real quaternion arithmetic.  Orientations of leaves without
        a requested end site are only computed with ``all_rotations``, since
        no point needs them.
        """
        skel = self.skeleton
        end_joints = np.asarray(end_sites, dtype=np.int64).reshape(-1)
        missing = [skel.names[j] for j in end_joints if j not in skel.end_sites]
        if missing:
            raise MotionTensorError(f"joints without an end site: {missing}")
        oriented = np.ones(skel.n_joints, dtype=bool) if all_rotations else skel.has_children.copy()
        oriented[end_joints] = True
        plan, rows = skel._plan(oriented)
        n_joints, n_frames = skel.n_joints, self.n_frames
        # One workspace block: freeing it whole keeps numpy's temporaries in reused heap memory.
        work = np.empty((4 * n_joints, n_frames), dtype=np.complex128)
        local = work[:2 * n_joints].reshape(n_joints, 2, n_frames)
        local[...] = quat_to_spinor(self.rotations).transpose(1, 2, 0)
        world = work[2 * n_joints:].reshape(n_joints, 2, n_frames)
        world[0] = local[0]
        # Points in the orientation rows' order while placed (each level writes a run of rows and
        # reads its parents' rows, often as a run too), then the end sites.
        placed = np.empty((n_joints + len(end_joints), n_frames, 3))
        placed[0] = self.root_translation
        x, yz = placed[..., 0], placed[..., 1:].view(np.complex128)[..., 0]
        animated = None if self.offsets is None else self.offsets.transpose(1, 2, 0)

        def place(targets, parent_rows, terms):
            parent = world[parent_rows]
            x_rotated, yz_rotated = _rotate(parent[:, 0], parent[:, 1], *terms)
            np.add(x_rotated, x[parent_rows], out=x[targets])
            np.add(yz_rotated, yz[parent_rows], out=yz[targets])

        if animated is None:   # the rest offsets' terms in row order: each level's a run of them
            by_row = np.empty_like(skel.offsets)
            by_row[rows] = skel.offsets
            rest = _vector_terms(by_row)
        for level in plan:
            if level.oriented_rows.stop > level.oriented_rows.start:
                parent = world[level.oriented_parent_rows]
                _compose(parent[:, 0], parent[:, 1], local[level.oriented_joints],
                         world[level.oriented_rows])
            terms = (tuple(term[level.rows] for term in rest) if animated is None
                     else _vector_terms(animated[level.joints]))
            place(level.rows, level.parent_rows, terms)
        if len(end_joints):
            tips = np.stack([skel.end_sites[j] for j in end_joints])
            place(slice(n_joints, None), rows[end_joints], _vector_terms(tips))
        points = placed[np.concatenate([rows, np.arange(n_joints, n_joints + len(end_joints))])]
        return world, rows, points

    def positions(self, end_sites: Sequence[int] = ()) -> np.ndarray:
        """World joint origins ``(F, J, 3)`` in metres.

        With ``end_sites`` (joint indices), the end sites of those joints follow
        the joint origins, in that order: ``(F, J + len(end_sites), 3)`` from
        one kinematics pass.
        """
        return self._forward_kinematics(end_sites=end_sites)[2].transpose(1, 0, 2)

    def world_rotations(self) -> np.ndarray:
        """World joint orientations ``(F, J, 4)``, w-first unit quaternions."""
        world, rows, _ = self._forward_kinematics(all_rotations=True)
        return spinor_to_quat(world[rows].transpose(2, 0, 1))

    def end_site_positions(self) -> dict[int, np.ndarray]:
        """World positions ``(F, 3)`` of each end site, keyed by its joint."""
        joints = sorted(self.skeleton.end_sites)
        points = self.positions(end_sites=joints)[:, self.skeleton.n_joints:]
        return {j: points[:, k] for k, j in enumerate(joints)}
