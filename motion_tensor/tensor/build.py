"""Motion tensors: aligned clips stacked over technical and natural modes.

:func:`build_tensor` groups labelled motions into the grid of their natural
modes (actor, style, repetition, ...), aligns them to a reference clip and
stacks their per-frame DOF vectors into a dense array (Krüger et al. 2008,
§2 and §4.2).  :class:`MotionTensor` holds that array with its mode names
and labels, and turns any cell (or any array in the tensor's layout, such as
a model's reconstruction) back into a :class:`~motion_tensor.Motion`.

Two representations of a pose are supported:

``"quaternion"``
    4 numbers per rotating joint (the root included, DOF-less joints such as
    HDM05's hip joints left out) followed by the 3 root-translation
    coordinates in metres: 4 * 29 + 3 = 119 for HDM05.  Each clip's
    quaternions are continuous in time, a joint on another calibration
    (turned more than 120° about its bone from the other clips') is turned
    back with its limb kept in place, and each clip gets one sign per joint
    against a robust mean of all clips (:func:`consistent_quaternions`), so
    that a blend never passes through a near-zero quaternion.
``"euler"``
    The file's DOFs: root translation, then per rotating joint its rotation
    channels in file order, in radians (HDM05: 62).  ASF joints are decoded
    as M = C^-1 L C with C the joint's ``axis`` frame, angles about fixed
    axes in the dof order; BVH joints as intrinsic rotations in channel
    order.  Angles are unwrapped in time and shifted by whole turns to stay
    closest to the reference.

Both describe a pose by its rotations and root translation: each cell keeps
its own skeleton (bone lengths), and per-frame animated offsets of non-root
joints (rare BVH channels) are not modelled.

Examples
--------
>>> from motion_tensor.synthetic import synthetic_motions
>>> tensor = build_tensor(synthetic_motions(n_actors=2, n_styles=2, n_repetitions=2), align=None)
>>> tensor.modes, tensor.data.shape
(('frame', 'dof', 'actor', 'style', 'repetition'), (60, 119, 2, 2, 2))
>>> tensor.motion({"actor": "A1", "style": "grab", "repetition": 2}).labels["actor"]
'A1'
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import MissingCellsError, MotionTensorError
from ..glitches import repair_glitches as repaired_clip
from ..rotations import euler_to_quat, quat_conjugate, quat_multiply, quat_normalize, quat_to_euler
from ..signs import consistent_quaternions
from ..skeleton import Motion, Skeleton
from ..physics.features import feature_preset_for
from ..preprocess import at_rate, normalize_root, orientation_filter, resample
from ..retarget import find_bone_map, retarget as retarget_motion
from .decomposition import impute_missing
from .takes import choose_takes
from .timing import source_times
from ..warping.align import reference_groups

__all__ = ["build_tensor", "MotionTensor", "Representation", "build_report"]

TECHNICAL_MODES = {"frame_dof": ("frame", "dof"), "data": ("data",)}
REPRESENTATIONS = ("quaternion", "euler")
_ASF_FORMATS = ("asf", "amc", "asf/amc", "asf_amc")


def _is_asf(skeleton: Skeleton) -> bool:
    """Whether the skeleton's rotation channels follow the ASF convention (fixed axes, C frames)."""
    fmt = str(skeleton.metadata.get("format", "")).lower()
    return fmt in _ASF_FORMATS or not np.allclose(skeleton.axis_rotations, [1.0, 0.0, 0.0, 0.0])


class Representation:
    """How one pose becomes a DOF vector and back, for one skeleton layout.

    Parameters
    ----------
    skeleton : Skeleton
        Any skeleton with the joint names, parents and channels of the clips
        (bone lengths may differ between actors).
    kind : {"quaternion", "euler"}

    Attributes
    ----------
    joints : ndarray of int
        The rotating joints, in skeleton order.
    dof_names : list of str
        ``"<joint>.<component>"`` per DOF, e.g. ``"lfemur.qw"``,
        ``"lfemur.Xrotation"``, ``"root.Xposition"``.
    """

    def __init__(self, skeleton: Skeleton, kind: str = "quaternion"):
        if kind not in REPRESENTATIONS:
            raise MotionTensorError(f"representation must be one of {REPRESENTATIONS}, got {kind!r}")
        self.kind = kind
        self.n_joints = skeleton.n_joints
        self.joints = skeleton.rotating_joints()
        self.static_joints = np.setdiff1d(np.arange(self.n_joints), self.joints)
        root = skeleton.names[0]
        translation = [f"{root}.{c}position" for c in "XYZ"]
        if kind == "quaternion":
            self.dof_names = [f"{skeleton.names[j]}.q{c}" for j in self.joints for c in "wxyz"] \
                + translation
            return
        self.axis_rotations = skeleton.axis_rotations[self.joints]
        extrinsic = _is_asf(skeleton)
        self.sequences, self.n_angles = [], []
        for j in self.joints:
            axes = "".join(c[0].lower() for c in skeleton.rotation_channels(j)) or "xyz"
            # Pad to three distinct axes; the padding angles stay zero for motions
            # the joint's channels can express.
            padded = axes + "".join(a for a in "xyz" if a not in axes)
            self.sequences.append(padded if extrinsic else padded.upper())
            self.n_angles.append(len(axes))
        self.dof_names = translation + [
            f"{skeleton.names[j]}.{c}" for j in self.joints
            for c in (skeleton.rotation_channels(j) or ("Xrotation", "Yrotation", "Zrotation"))]

    @property
    def n_dofs(self) -> int:
        return len(self.dof_names)

    def encode(self, motion: Motion) -> np.ndarray:
        """DOF vectors ``(F, D)`` of a motion, before alignment to a reference."""
        rotations = quat_normalize(motion.rotations[:, self.joints])
        if self.kind == "quaternion":
            return np.concatenate([rotations.reshape(motion.n_frames, -1),
                                   motion.root_translation], axis=1)
        dof_values = quat_multiply(quat_multiply(quat_conjugate(self.axis_rotations), rotations),
                                   self.axis_rotations)
        angles = [quat_to_euler(dof_values[:, k], seq)[:, :n]
                  for k, (seq, n) in enumerate(zip(self.sequences, self.n_angles))]
        angles = np.unwrap(np.concatenate(angles, axis=1), axis=0)
        return np.concatenate([motion.root_translation, angles], axis=1)

    def align_to(self, encoded: np.ndarray, reference: np.ndarray) -> np.ndarray:
        """Euler encodings ``(..., F, D)`` shifted by whole turns to an encoded reference's ``(F, D)`` branch.

        Each DOF by its mean difference over frames.  Quaternion encodings are made consistent
        on the rotations instead (:func:`consistent_quaternions`).
        """
        if self.kind == "quaternion":
            raise MotionTensorError("align_to shifts Euler angles; quaternion clips are made consistent "
                                    "with consistent_quaternions")
        turns = np.round(np.mean(reference[..., 3:] - encoded[..., 3:], axis=-2, keepdims=True)
                         / (2 * np.pi))
        return np.concatenate([encoded[..., :3], encoded[..., 3:] + 2 * np.pi * turns], axis=-1)

    def _quaternion_block(self, encoded: np.ndarray) -> np.ndarray:
        return encoded[..., :4 * len(self.joints)].reshape(encoded.shape[:-1] + (len(self.joints), 4))

    def decode(self, encoded: np.ndarray, unit: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Local rotations ``(..., F, J, 4)`` (all joints) and root translation ``(..., F, 3)``.

        Quaternions are renormalised unless ``unit`` is False (for callers
        that hand them to :class:`Motion`, which normalises on construction);
        DOF-less joints get the identity.
        """
        encoded = np.asarray(encoded, dtype=float)
        lead = encoded.shape[:-1]
        rotations = np.empty(lead + (self.n_joints, 4))
        rotations[..., self.static_joints, :] = (1.0, 0.0, 0.0, 0.0)
        if self.kind == "quaternion":
            block = self._quaternion_block(encoded)
            rotations[..., self.joints, :] = _unit_quaternions(block) if unit else block
            return rotations, encoded[..., -3:]
        start = 3
        decoded = []
        for seq, n in zip(self.sequences, self.n_angles):
            angles = np.zeros(lead + (3,))
            angles[..., :n] = encoded[..., start:start + n]
            decoded.append(euler_to_quat(angles, seq))
            start += n
        dof_values = np.stack(decoded, axis=-2)
        rotations[..., self.joints, :] = quat_multiply(
            quat_multiply(self.axis_rotations, dof_values), quat_conjugate(self.axis_rotations))
        return rotations, encoded[..., :3]


def _unit_quaternions(q: np.ndarray) -> np.ndarray:
    """``q`` normalised, zero quaternions becoming the identity.

    Same result as :func:`motion_tensor.rotations.quat_normalize`, cheaper
    on one motion (one einsum, and no masking when no quaternion is zero),
    which matters for synthesis: it runs on every call.
    """
    norm = np.sqrt(np.einsum("...i,...i->...", q, q))  # einsum: numpy's sum over a length-4 axis is slow
    if norm.all():
        return q / norm[..., None]
    unit = q / np.where(norm > 0, norm, 1.0)[..., None]
    unit[norm == 0] = (1.0, 0.0, 0.0, 0.0)
    return unit


def _label_key(value: Any):
    # Sort numbers numerically and everything else as text, numbers first.
    return (0, value, "") if isinstance(value, (int, float, np.integer, np.floating)) \
        else (1, 0, str(value))


class MotionTensor:
    """A dense tensor of aligned motions over technical and natural modes.

    Built by :func:`build_tensor`; the constructor takes the pieces as they
    are and checks their shapes.

    Parameters
    ----------
    data : ndarray
        Shape ``(F, D, n_1, ..., n_N)`` for layout ``"frame_dof"`` or
        ``(F * D, n_1, ..., n_N)`` for ``"data"`` (frame-major: entry
        ``f * D + d``).
    natural_modes : sequence of str
    labels : mapping of str to list
        Values of each natural mode, in axis order.
    skeletons : list of Skeleton
        Skeletons of the cells (actors differ in bone lengths).
    cell_skeleton : ndarray of int, shape ``(n_1, ..., n_N)``
        Index into ``skeletons`` per cell.
    representation : {"quaternion", "euler"}
    layout : {"frame_dof", "data"}
    fps : float
        Frame rate of the aligned clips (the reference's timing).
    observed : ndarray of bool, shape ``(n_1, ..., n_N)``, optional
        False for cells that were imputed; all True by default.
    reference : dict, optional
        Facts about the reference clip (name, labels, original frame count).
    names : ndarray of str, shape ``(n_1, ..., n_N)``, optional
        Source clip name per cell.
    warp_times : ndarray, shape ``(F, n_1, ..., n_N)``, optional
        Per cell, the time (seconds, from the clip's first frame) in the
        cell's own clip at each tensor frame: its warping path onto the
        reference at the tensor's rate.  None for tensors built before it
        was kept.
    reference_motion : Motion, optional
        The filtered reference clip at its capture rate, which new clips are
        warped onto as the tensor's were (:mod:`motion_tensor.analysis`).
    group_references : mapping of str to Motion, optional
        With styles warped onto references of their own (``reference["references"]``), each
        group's filtered reference clip by name, which new clips of its styles are warped onto.

    Attributes
    ----------
    modes : tuple of str
        All mode names in axis order, technical first.
    """

    def __init__(self, data, natural_modes, labels, skeletons, cell_skeleton,
                 representation="quaternion", layout="frame_dof", fps=30.0, observed=None,
                 reference=None, names=None, warp_times=None, reference_motion=None,
                 group_references=None):
        if layout not in TECHNICAL_MODES:
            raise MotionTensorError(f"layout must be one of {tuple(TECHNICAL_MODES)}, got {layout!r}")
        self.data = np.asarray(data, dtype=float)
        self.layout = layout
        self.natural_modes = tuple(natural_modes)
        self.modes = TECHNICAL_MODES[layout] + self.natural_modes
        self.labels = {m: list(labels[m]) for m in self.natural_modes}
        self.skeletons = list(skeletons)
        self.representation = representation
        self.codec = Representation(self.skeletons[0], representation)
        self.fps = float(fps)
        self.reference = dict(reference or {})
        grid = tuple(len(self.labels[m]) for m in self.natural_modes)
        n_technical = len(TECHNICAL_MODES[layout])
        if self.data.ndim != n_technical + len(grid) or self.data.shape[n_technical:] != grid:
            raise MotionTensorError(
                f"tensor data of shape {self.data.shape} does not fit layout {layout!r} "
                f"and natural modes {dict(zip(self.natural_modes, grid))}")
        n_dofs = self.codec.n_dofs
        if (layout == "frame_dof" and self.data.shape[1] != n_dofs) or \
                (layout == "data" and self.data.shape[0] % n_dofs):
            raise MotionTensorError(f"tensor data of shape {self.data.shape} does not hold "
                                    f"{n_dofs} DOFs of the {representation} representation")
        self.n_frames = self.data.shape[0] if layout == "frame_dof" else self.data.shape[0] // n_dofs
        self.cell_skeleton = np.asarray(cell_skeleton, dtype=np.int64).reshape(grid)
        self.observed = np.ones(grid, bool) if observed is None else np.asarray(observed, bool)
        self.names = np.full(grid, "", dtype=object) if names is None \
            else np.asarray(names, dtype=object).reshape(grid)
        self.warp_times = None if warp_times is None else np.asarray(warp_times, dtype=float)
        if self.warp_times is not None and self.warp_times.shape != (self.n_frames,) + grid:
            raise MotionTensorError(f"warp_times of shape {self.warp_times.shape} do not fit "
                                    f"{self.n_frames} frames and the grid {grid}")
        self.reference_motion = reference_motion
        self.group_references = dict(group_references or {})

    @property
    def grid_shape(self) -> tuple[int, ...]:
        """Sizes of the natural modes."""
        return self.data.shape[len(TECHNICAL_MODES[self.layout]):]

    @property
    def n_dofs(self) -> int:
        return self.codec.n_dofs

    @property
    def dof_names(self) -> list[str]:
        return list(self.codec.dof_names)

    @property
    def n_motions(self) -> int:
        return int(np.prod(self.grid_shape))

    def frames_dofs(self, data: np.ndarray | None = None) -> np.ndarray:
        """``data`` (default: the tensor's) viewed as ``(F, D, n_1, ..., n_N)`` whatever the layout."""
        data = self.data if data is None else np.asarray(data)
        if self.layout == "frame_dof":
            return data
        return data.reshape((self.n_frames, self.n_dofs) + data.shape[1:])

    def cell_index(self, cell) -> tuple[int, ...]:
        """Grid indices of a cell given as labels (``{"actor": "bd", ...}``) or as indices.

        Natural modes with a single value may be left out of a label dict.
        """
        if isinstance(cell, Mapping):
            unknown = set(cell) - set(self.natural_modes)
            if unknown:
                raise MotionTensorError(f"cell {dict(cell)} names modes {sorted(unknown)} the tensor "
                                        f"does not have; its natural modes are {self.natural_modes}")
            index = []
            for mode in self.natural_modes:
                values = self.labels[mode]
                if mode not in cell:
                    if len(values) == 1:
                        index.append(0)
                        continue
                    raise MotionTensorError(f"cell {dict(cell)} does not say which {mode!r}: "
                                            f"one of {values}")
                if cell[mode] not in values:
                    raise MotionTensorError(f"cell {dict(cell)}: {mode} {cell[mode]!r} is not in "
                                            f"the tensor's labels {values}")
                index.append(values.index(cell[mode]))
            return tuple(index)
        index = tuple(int(i) for i in np.atleast_1d(cell))
        if len(index) != len(self.grid_shape) or \
                any(not 0 <= i < n for i, n in zip(index, self.grid_shape)):
            raise MotionTensorError(f"cell index {index} does not fit the grid {self.grid_shape}")
        return index

    def cell_labels(self, index: Sequence[int]) -> dict:
        """The label dict of the cell at grid ``index``."""
        return {m: self.labels[m][i] for m, i in zip(self.natural_modes, index)}

    def cells(self) -> list[tuple[int, ...]]:
        """Grid indices of all cells, in C order."""
        return [tuple(int(i) for i in idx) for idx in np.ndindex(*self.grid_shape)]

    @property
    def reference_cell(self) -> tuple[int, ...] | None:
        """Grid indices of the reference clip's cell; None when the tensor has no reference facts (hand-made)."""
        labels = self.reference.get("labels", {})
        try:
            return self.cell_index({m: labels[m] for m in self.natural_modes if m in labels})
        except MotionTensorError:
            return None

    @property
    def reference_skeleton(self) -> Skeleton:
        """The skeleton of the reference clip's cell (the first skeleton if its cell is unknown)."""
        index = self.reference_cell
        return self.skeletons[0] if index is None else self.skeletons[self.cell_skeleton[index]]

    def replace(self, **changes) -> "MotionTensor":
        """A new tensor with some constructor arguments changed, the others this one's (as
        :func:`dataclasses.replace`); arrays not changed are shared, not copied.

        E.g. ``tensor.replace(data=extended, labels=..., observed=...)``.
        """
        unknown = sorted(set(changes) - set(_FIELDS))
        if unknown:
            raise MotionTensorError(f"MotionTensor.replace: no field(s) {unknown}; the fields are {_FIELDS}")
        return MotionTensor(**{**{name: getattr(self, name) for name in _FIELDS}, **changes})

    def subset(self, mode: int, keep: np.ndarray) -> "MotionTensor":
        """The tensor with only the entries ``keep`` (a boolean mask) of natural mode ``mode`` (its index)."""
        keep = np.asarray(keep, dtype=bool)
        name = self.natural_modes[mode]
        grid_axis = len(TECHNICAL_MODES[self.layout]) + mode
        return self.replace(
            data=np.compress(keep, self.data, axis=grid_axis),
            labels={**self.labels, name: [v for v, k in zip(self.labels[name], keep) if k]},
            cell_skeleton=np.compress(keep, self.cell_skeleton, axis=mode),
            observed=np.compress(keep, self.observed, axis=mode), names=np.compress(keep, self.names, axis=mode),
            warp_times=None if self.warp_times is None else np.compress(keep, self.warp_times, axis=mode + 1))

    def checked_skeleton(self, skeleton: Skeleton) -> Skeleton:
        """``skeleton`` if it has the joints, parents and channels of the tensor's clips, else an error."""
        first = self.skeletons[0]
        if not isinstance(skeleton, Skeleton):
            raise MotionTensorError(f"expected a Skeleton, got {type(skeleton).__name__}")
        if any(skeleton is s for s in self.skeletons):
            return skeleton
        differences = first.layout_differences(skeleton, channels=self.representation == "euler")
        if differences:
            raise MotionTensorError(
                f"skeleton with joints {skeleton.names[:4]}... (of {skeleton.n_joints}) does not "
                f"have the joints, parents and channels of the tensor's clips ({first.n_joints} "
                f"joints, {first.names[:4]}...): {'; '.join(differences)}; use a skeleton of the "
                f"tensor's joint layout, or "
                f"retarget onto it (motion_tensor.retarget)")
        return skeleton

    def cell_data(self, cell) -> np.ndarray:
        """The ``(F, D)`` DOF vectors stored in one cell."""
        return self.frames_dofs()[(slice(None), slice(None)) + self.cell_index(cell)]

    def to_motion(self, frame_dofs: np.ndarray, skeleton: Skeleton | None = None, name: str = "",
                  labels: dict | None = None, metadata: dict | None = None) -> Motion:
        """A :class:`Motion` from DOF vectors ``(F, D)`` in this tensor's representation.

        Quaternions are renormalised, so any model output (reconstruction,
        synthesis) is a valid motion.
        """
        rotations, root = self.codec.decode(frame_dofs, unit=False)  # Motion normalises them
        return Motion(skeleton or self.skeletons[0], fps=self.fps, root_translation=root,
                      rotations=rotations, name=name, labels=dict(labels or {}),
                      metadata=dict(metadata or {}))

    def motion(self, cell) -> Motion:
        """The aligned motion stored in ``cell`` (labels dict or grid indices)."""
        index = self.cell_index(cell)
        labels = self.cell_labels(index)
        return self.to_motion(
            self.cell_data(index), self.skeletons[self.cell_skeleton[index]],
            name=self.names[index] or "_".join(str(v) for v in labels.values()), labels=labels,
            metadata={"tensor_cell": labels, "imputed": not bool(self.observed[index])})

    def all_rotations(self, data: np.ndarray | None = None) -> np.ndarray:
        """Decoded local rotations of every cell, ``(n_1, ..., n_N, F, J, 4)``."""
        cells_first = np.moveaxis(self.frames_dofs(data), (0, 1), (-2, -1))
        return self.codec.decode(cells_first)[0]

    def __repr__(self) -> str:
        sizes = ", ".join(f"{m}={n}" for m, n in zip(self.modes, self.data.shape))
        return f"MotionTensor({sizes}; {self.representation}, {self.n_motions - int((~self.observed).sum())}" \
               f" recorded cells)"


#: What :meth:`MotionTensor.replace` can change: the constructor's arguments.
_FIELDS = ("data", "natural_modes", "labels", "skeletons", "cell_skeleton", "representation", "layout", "fps",
           "observed", "reference", "names", "warp_times", "reference_motion", "group_references")


def _named_features(features) -> bool:
    """Whether ``features`` is a feature spec by name (a preset or a list of names), which a
    tensor can record."""
    return isinstance(features, str) or (isinstance(features, (list, tuple))
                                         and all(isinstance(f, str) for f in features))


def _paper_alignment(motions: list[Motion], reference: int, features, group_size: int | None | str,
                     groups: list[int] | None) -> tuple[list[Motion], dict[int, int]]:
    """The paper's preprocessing up to the warping (§4.2): filter, time-warp to the reference (each of
    ``groups`` to its own), root-normalise; and ``{group: its reference's index}`` (None: the one group).

    The steps of :func:`motion_tensor.preprocess.preprocess` in its order,
    run on the whole set so the reference is filtered once.
    """
    from ..warping.align import align_motions, group_references
    filtered = [orientation_filter(m) for m in motions]
    references = {None: reference} if groups is None else group_references(filtered, groups, reference)
    return [normalize_root(m) for m in align_motions(filtered, reference=references if groups else reference,
                                                     features=features, group_size=group_size,
                                                     groups=groups)], references


def build_tensor(motions: Sequence[Motion], modes: Sequence[str] = ("actor", "style", "repetition"),
                 layout: str = "frame_dof", representation: str = "quaternion", reference: int | str = 0,
                 features="auto", n_frames: int | None = None, fps: float | None = 30.0,
                 fill: str | None = None,
                 align: Callable[[list[Motion], int], list[Motion]] | str | None = "dtw",
                 impute_ranks: Sequence[int | None] | None = None, *,
                 skeleton: Skeleton | None = None, retarget: bool = True,
                 group_size: int | None | str = 3, takes: str = "common",
                 repair_glitches: bool = True, references: str = "auto") -> MotionTensor:
    """Stack labelled motions into a :class:`MotionTensor`.

    Parameters
    ----------
    motions : sequence of Motion
        Clips with ``labels`` for every mode in ``modes`` (as
        :func:`motion_tensor.load_many` gives them).  Clips sharing the
        joint layout (names, parents, channels) of the model's skeleton are
        taken as they are (bone lengths may differ); clips on other rigs are
        retargeted onto it (see ``retarget``).  Clips at another frame rate
        than the reference clip's (keys at a scene's 24 fps beside a
        capture's 120) are resampled to the reference's before aligning.
    modes : sequence of str
        The natural modes, in axis order.  Their values are sorted.  A mode
        with a single value is kept as an axis of size 1: it costs nothing
        (rank 1), keeps every cell's labels explicit and lets tensors of one
        class and of several classes be handled alike.
    layout : {"frame_dof", "data"}
        ``"frame_dof"``: modes ``("frame", "dof", *modes)``; ``"data"``: modes
        ``("data", *modes)`` with frame x DOF flattened frame-major.
    representation : {"quaternion", "euler"}
        See the module docstring.
    reference : int or str
        The clip everything is aligned to: an index into ``motions`` or a
        clip name.  It must be among the takes kept (see ``takes``).
    features
        Feature spec for the time warping (:func:`motion_tensor.physics.motion_features`);
        ``"auto"`` takes the paper's preset for the clips' motion class
        (:func:`motion_tensor.physics.features.feature_preset_for`).  The spec
        used is kept in ``reference["preparation"]["features"]``.
    group_size : int, None or "auto"
        The warping's unit scaling of the feature vectors
        (:func:`motion_tensor.warping.align_motions`), by default 3 (unit-scaled); ``"auto"`` keeps the
        raw vectors of the paper's presets (its cosine cost) and unit-scales
        the 3-vectors of ``"full"`` and of feature lists; 3 unit-scales any
        spec's 3-vectors, None none.  With ``align="dtw"`` the value used is
        kept in ``reference["preparation"]["group_size"]``.
    n_frames : int, optional
        Resample the aligned clips to exactly this many frames.
    fps : float or None
        Otherwise resample the aligned clips to this rate (the paper's
        30 Hz by default; clips already at it are left alone); None keeps
        the aligned rate.
    fill : {None, "impute"}
        Missing grid cells raise an error listing them (``None``), or are
        filled by low-rank imputation (:func:`~motion_tensor.tensor.decomposition.impute_missing`).
    takes : {"common", "all"}
        When actors recorded a style a different number of times:
        ``"common"`` keeps the first k takes of every group (k the fewest a
        group has, :func:`~motion_tensor.tensor.takes.choose_takes`, as the
        Blender extension's Build does), so only groups without any take
        are missing cells; ``reference["takes"]`` says what was kept and
        ``reference["unused"]`` names the clips left out.  ``"all"`` keeps
        every clip, so fewer takes are missing cells too (refused, or
        imputed with ``fill="impute"``).
    align : "dtw", None or callable
        ``"dtw"`` runs the paper's preprocessing and multiscale-DTW alignment
        (orientation filter, :func:`motion_tensor.warping.align_motions`
        on ``features``, root normalisation); ``None`` takes the
        clips as they are (they must have equal lengths); a callable
        ``align(motions, reference_index) -> motions`` replaces the step.
    impute_ranks : sequence, optional
        Ranks of the imputation model (one per tensor axis), see
        :func:`~motion_tensor.tensor.decomposition.impute_missing`.
    skeleton : Skeleton, optional
        The rig the model is built on; default the reference clip's.
    retarget : bool
        Clips whose joint layout differs from ``skeleton``'s are retargeted
        onto it (:func:`motion_tensor.retarget`, with
        :func:`motion_tensor.retarget.find_bone_map`'s map, from each rig's
        rest pose) before preprocessing; ``reference["retargeted"]`` lists them
        (clip name: source root joint) and ``reference["bone_maps"]`` gives the
        map's summary per source rig.  False refuses clips on another layout than the
        first clip's.
    references : {"auto", "one", "per_style"}
        With ``align="dtw"``: styles whose median durations differ by more than
        :data:`~motion_tensor.warping.align.DURATION_RATIO` (different motion classes: a hop and
        a jog) are each warped onto a reference of their own (``"auto"``; the given ``reference``
        keeps its style's group, the others take their take nearest the group's median duration)
        and stretched evenly onto the longest group reference's frame count, so that no style
        loses samples; ``warp_times`` keeps each cell's own timing.  ``"per_style"`` gives every
        style its own reference, ``"one"`` warps all onto ``reference``.  Recorded in
        ``reference["preparation"]["references"]``, the groups in ``reference["references"]``.
    repair_glitches : bool
        Take capture glitches out of each clip first, at its own rate
        (:func:`motion_tensor.repair_glitches`); ``reference["repairs"]`` lists
        them per clip (:meth:`Glitch.to_dict <motion_tensor.glitches.Glitch.to_dict>`).

    Quaternion tensors make each clip's track continuous, turn a joint that
    sits more than 120° about its bone from the other clips' back (its limb
    kept where it is; ``reference["aligned_twists"]`` lists clip: [joint,
    degrees]) and give each cell one sign per joint, against a robust mean of
    all cells (:func:`consistent_quaternions`).  :func:`build_report` puts
    both in words.

    Returns
    -------
    MotionTensor

    Raises
    ------
    MotionTensorError
        Unlabelled clips, two clips in one cell, missing cells (without
        ``fill``), clips on different skeleton layouts (without
        ``retarget``) or whose landmarks have no partner on ``skeleton``,
        unequal lengths.
    """
    motions = list(motions)
    modes = tuple(modes)
    if not motions:
        raise MotionTensorError("build_tensor needs at least one motion")
    if layout not in TECHNICAL_MODES:
        raise MotionTensorError(f"layout must be one of {tuple(TECHNICAL_MODES)}, got {layout!r}")
    if representation not in REPRESENTATIONS:
        raise MotionTensorError(f"representation must be one of {REPRESENTATIONS}, got {representation!r}")
    if fill not in (None, "impute"):
        raise MotionTensorError(f"fill must be None or 'impute', got {fill!r}")
    if len(set(modes)) != len(modes) or set(modes) & {"frame", "dof", "data"}:
        raise MotionTensorError(f"natural modes {modes} must be distinct and not technical mode names")
    unlabelled = [f"{m.name or i} (has {sorted(m.labels)})" for i, m in enumerate(motions)
                  if any(mode not in m.labels for mode in modes)]
    if unlabelled:
        raise MotionTensorError(f"motions lack labels for modes {modes}: {', '.join(unlabelled)}")
    reference_index = _reference_index(motions, reference)
    selection = choose_takes([m.labels for m in motions], modes, takes)
    unused = [motions[i].name or f"motion {i}" for i in selection.unused]
    if reference_index not in selection.kept:
        raise MotionTensorError(f"reference clip {unused[selection.unused.index(reference_index)]!r} is "
                                f"among the takes left unused ({selection.summary()}); choose another "
                                "reference or pass takes='all'")
    reference_index = selection.kept.index(reference_index)
    motions = [motions[i] for i in selection.kept]
    repairs = {}
    if repair_glitches:
        motions = [repaired_clip(m) for m in motions]
        repairs = {m.name: m.metadata["glitches_repaired"] for m in motions
                   if m.metadata.get("glitches_repaired")}

    if retarget:
        motions, retargeted, bone_maps = _onto_one_skeleton(
            motions, motions[reference_index].skeleton if skeleton is None else skeleton,
            channels=representation == "euler")
    elif skeleton is not None:
        raise MotionTensorError("build_tensor: a chosen skeleton needs retarget=True")
    else:
        retargeted, bone_maps = {}, {}
        _refuse_other_layouts(motions, representation)
    first = motions[0].skeleton
    rate = motions[reference_index].fps
    motions = [at_rate(m, rate) for m in motions]

    labels = {mode: sorted({m.labels[mode] for m in motions}, key=_label_key) for mode in modes}
    grid = tuple(len(labels[mode]) for mode in modes)
    cell_of = [tuple(labels[mode].index(m.labels[mode]) for mode in modes) for m in motions]
    occupant: dict[tuple, int] = {}
    for i, cell in enumerate(cell_of):
        if cell in occupant:
            raise MotionTensorError(
                f"motions {motions[occupant[cell]].name!r} and {motions[i].name!r} both have labels "
                f"{dict(zip(modes, (labels[m][k] for m, k in zip(modes, cell))))}; one motion per cell")
        occupant[cell] = i
    observed = np.zeros(grid, bool)
    observed[tuple(np.array(cell_of).T)] = True
    if fill is None and not observed.all():
        missing = [dict(zip(modes, (labels[m][k] for m, k in zip(modes, idx))))
                   for idx in zip(*np.nonzero(~observed))]
        raise MissingCellsError(missing, observed.size)

    if isinstance(features, str) and features == "auto":
        features = feature_preset_for(motions)
    groups = reference_groups(motions, "style", references) \
        if align == "dtw" and ("style" in modes or references == "per_style") else None
    if align == "dtw":
        aligned, group_refs = _paper_alignment(motions, reference_index, features, group_size, groups)
    elif align is None:
        aligned = motions
    elif callable(align):
        aligned = list(align(motions, reference_index))
    else:
        raise MotionTensorError(f"align must be 'dtw', None or a callable, got {align!r}")
    warped = aligned
    if n_frames is not None:
        aligned = [resample(m, n_frames=int(n_frames)) for m in aligned]
    elif fps is not None:
        aligned = [at_rate(m, fps) for m in aligned]
    lengths = {m.n_frames for m in aligned}
    if len(lengths) != 1:
        raise MotionTensorError(f"aligned motions must have equal lengths, got frame counts "
                                f"{sorted(lengths)}; align them or pass align='dtw'")

    codec = Representation(first, representation)
    turned = []
    if representation == "quaternion":
        rotations, turned, _ = consistent_quaternions(np.stack([m.rotations for m in aligned]),
                                                      [m.skeleton for m in aligned])
        encoded = np.stack([codec.encode(m.copy(rotations=r)) for m, r in zip(aligned, rotations)])
    else:
        encoded = codec.align_to(np.stack([codec.encode(m) for m in aligned]),
                                 codec.encode(aligned[reference_index]))
    frames = encoded.shape[1]
    stacked = np.zeros((frames, codec.n_dofs) + grid)
    cell_axes = tuple(np.array(cell_of).T)
    stacked[(slice(None), slice(None)) + cell_axes] = np.moveaxis(encoded, 0, -1)

    skeletons, cell_skeleton = [], np.zeros(grid, np.int64)
    for motion, cell in zip(motions, cell_of):
        if not any(motion.skeleton is s for s in skeletons):
            skeletons.append(motion.skeleton)
        cell_skeleton[cell] = next(k for k, s in enumerate(skeletons) if s is motion.skeleton)
    cell_skeleton[~observed] = cell_skeleton[cell_of[reference_index]]
    names = np.full(grid, "", dtype=object)
    for motion, cell in zip(motions, cell_of):
        names[cell] = motion.name

    if fill == "impute" and not observed.all():
        stacked, _ = impute_missing(stacked, observed, impute_ranks)
    data = stacked if layout == "frame_dof" else stacked.reshape((-1,) + grid)
    ref = motions[reference_index]
    reference_info = {"name": ref.name, "labels": dict(ref.labels), "source_frames": ref.n_frames,
                      "source_fps": ref.fps, "n_frames": frames, "fps": aligned[reference_index].fps}
    if selection.per_group is not None:
        reference_info["takes"] = selection.summary()
        reference_info["unused"] = unused
    # How the clips were prepared, so that new clips can be prepared the same way (analysis).
    if retargeted:
        reference_info["retargeted"] = retargeted
        reference_info["bone_maps"] = bone_maps
    reference_info["preparation"] = {
        "align": align if align in ("dtw", None) else "custom",
        "features": features if _named_features(features) else None,
        "repair_glitches": bool(repair_glitches)}
    reference_info["repairs"] = repairs
    reference_info["aligned_twists"] = {m.name: [list(t) for t in turns]
                                        for m, turns in zip(motions, turned) if turns}
    if align == "dtw":   # how the warping weighed the features, for clips aligned later
        reference_info["preparation"]["group_size"] = warped[reference_index].metadata[
            "warping_group_size"]
        reference_info["preparation"]["references"] = "one" if groups is None else references
    warp_times = np.zeros((frames,) + grid)
    warp_times[(slice(None),) + cell_axes] = np.stack(
        [source_times(m, a, frames) for m, a in zip(motions, warped)], axis=-1)
    if fill == "impute" and not observed.all():   # an imputed cell takes its group reference's timing
        group_of_style = {m.labels["style"]: g for m, g in zip(motions, groups)} if groups else {}
        for cell in zip(*np.nonzero(~observed)):
            group = group_of_style.get(dict(zip(modes, (labels[m][k] for m, k in zip(modes, cell)))).get("style"))
            source = cell_of[reference_index if group is None else group_refs[group]]
            warp_times[(slice(None),) + tuple(cell)] = warp_times[(slice(None),) + source]
    reference_motion = orientation_filter(ref) if align == "dtw" else None
    group_references = {}
    if groups is not None:
        group_references = {motions[i].name: orientation_filter(motions[i]) for i in group_refs.values()}
        reference_info["references"] = {"mode": "style", "groups": [
            {"styles": sorted({m.labels["style"] for m, g in zip(motions, groups) if g == group}, key=_label_key),
             "name": motions[index].name, "labels": dict(motions[index].labels),
             "source_frames": motions[index].n_frames, "source_fps": motions[index].fps,
             "median_seconds": float(np.median([(m.n_frames - 1) / m.fps
                                               for m, g in zip(motions, groups) if g == group]))}
            for group, index in sorted(group_refs.items())]}
    return MotionTensor(data, modes, labels, skeletons, cell_skeleton, representation, layout,
                        fps=aligned[reference_index].fps, observed=observed,
                        reference=reference_info, names=names, warp_times=warp_times,
                        reference_motion=reference_motion, group_references=group_references)


def _clip_group(name: str) -> str:
    """``HDM_bd_hopBothLegs1hops_*`` for ``HDM_bd_hopBothLegs1hops_001_120``: the clip name up to its take."""
    parts = name.split("_")
    numbered = [k for k, part in enumerate(parts) if part.isdigit()]
    return "_".join(parts[:numbered[0]]) + "_*" if numbered and numbered[0] > 0 else name


def build_report(tensor: MotionTensor) -> list[str]:
    """What building the tensor changed in its clips, one line per clip (or group of takes).

    ``"HDM_bk_depositFloorR_007_120: rfemur flip, frames 138–206, repaired"``;
    ``"HDM_bd_hopBothLegs1hops_*: lwrist turned ~160° about the bone against the other clips; aligned"``;
    styles of different durations on references of their own: ``"hopBothLegs1hops (0.75 s), throwBasketball
    (3.21 s): styles more than 2x apart in duration, each warped onto a reference of its own
    (HDM_bd_hopBothLegs1hops_001_120, HDM_bk_throwBasketball_005_120)"``.
    """
    lines = []
    groups = tensor.reference.get("references", {}).get("groups", [])
    if groups:
        from ..warping.align import DURATION_RATIO
        lines.append(", ".join(f"{'+'.join(map(str, g['styles']))} ({g['median_seconds']:.2f} s)" for g in groups)
                     + (f": styles more than {DURATION_RATIO:g}x apart in duration"
                        if tensor.reference["preparation"].get("references") == "auto" else ": styles")
                     + f", each warped onto a reference of its own ({', '.join(g['name'] for g in groups)})")
    for name, glitches in tensor.reference.get("repairs", {}).items():
        lines.append(f"{name}: " + "; ".join(
            f"{g['joint']} {g['kind']}, frames {g['start']}–{g['stop']}" for g in glitches) + ", repaired")
    groups: dict[tuple[str, str], dict[str, float]] = {}
    for name, turns in tensor.reference.get("aligned_twists", {}).items():
        for joint, degrees in turns:
            groups.setdefault((_clip_group(name), joint), {})[name] = abs(float(degrees))
    for (group, joint), clips in groups.items():
        angles = list(clips.values())
        lines.append(f"{group if len(clips) > 1 else next(iter(clips))}: {joint} turned ~{np.mean(angles):.0f}° about the bone against the other "
                     f"clips; aligned")
    return lines


def _refuse_other_layouts(motions: list[Motion], representation: str) -> None:
    first = motions[0].skeleton
    for m in motions:
        differences = first.layout_differences(m.skeleton, channels=representation == "euler")
        if differences:
            raise MotionTensorError(
                f"motion {m.name!r} cannot share a tensor with {motions[0].name!r}: "
                f"{'; '.join(differences)}; build from clips of one joint layout"
                + (" and the same rotation channels (or use the quaternion representation)"
                   if representation == "euler" else "")
                + ", e.g. by retargeting the other clips first (motion_tensor.retarget)")


def _onto_one_skeleton(motions: list[Motion], skeleton: Skeleton, channels: bool
                       ) -> tuple[list[Motion], dict[str, str], dict[str, str]]:
    """The clips on ``skeleton``'s joint layout, those on other rigs retargeted onto it.

    Clips already of its layout (with its rotation channels if ``channels``:
    the Euler representation encodes them) are returned as they are; the others
    are retargeted (frame for frame, at their own rate).  Returns the clips,
    ``{clip name: source root joint}`` of the retargeted ones and the bone-map
    summary per source rig.
    """
    if not isinstance(skeleton, Skeleton):
        raise MotionTensorError(f"skeleton must be a Skeleton, got {type(skeleton).__name__}")
    maps = []  # (rig, its bone map): rigs of one layout share the map found on their first clip
    out, retargeted, summaries = [], {}, {}
    for m in motions:
        if m.skeleton is skeleton or not skeleton.layout_differences(m.skeleton, channels=channels):
            out.append(m)
            continue
        found = next((found for rig, found in maps
                      if not rig.layout_differences(m.skeleton, channels=channels)), None)
        if found is None:
            found = find_bone_map(m, skeleton)
            maps.append((m.skeleton, found))
        if found.unmapped_landmarks:
            raise MotionTensorError(
                f"motion {m.name!r} cannot be retargeted onto the model's skeleton (root "
                f"{skeleton.names[0]!r}, {skeleton.n_joints} joints): landmarks without a partner: "
                f"{', '.join(found.unmapped_landmarks)}; leave the clip out, or retarget it "
                f"yourself with an edited bone map (motion_tensor.retarget)")
        out.append(retarget_motion(m, skeleton, found))
        retargeted[m.name] = m.skeleton.names[0]
        summaries.setdefault(f"{m.skeleton.names[0]} ({m.skeleton.n_joints} joints)", found.summary())
    return out, retargeted, summaries


def _reference_index(motions: list[Motion], reference: int | str) -> int:
    if isinstance(reference, str):
        names = [m.name for m in motions]
        if reference not in names:
            raise MotionTensorError(f"reference clip {reference!r} is not among the motions {names}")
        return names.index(reference)
    index = int(reference)
    if not -len(motions) <= index < len(motions):
        raise MotionTensorError(f"reference index {index} is out of range for {len(motions)} motions")
    return index % len(motions)
