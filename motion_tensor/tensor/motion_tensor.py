"""The motion tensor: aligned clips stacked over technical and natural modes (:class:`MotionTensor`).

:func:`~motion_tensor.tensor.build.build_tensor` makes one from labelled
clips; a tensor holds its array with its mode names and labels, turns any
cell (or any array in its layout, such as a model's reconstruction) back
into a :class:`~motion_tensor.Motion`, and records how its clips were
prepared (:class:`Preparation`), so that new clips can be prepared alike.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import MotionTensorError
from ..skeleton import Motion, Skeleton
from .representation import Representation

__all__ = ["MotionTensor", "Preparation", "TECHNICAL_MODES"]

TECHNICAL_MODES = {"frame_dof": ("frame", "dof"), "data": ("data",)}


@dataclass(frozen=True)
class Preparation:
    """How a tensor's clips were prepared before they were stacked, to prepare a new clip the same way.

    Attributes
    ----------
    align : {"dtw", None, "custom"}
        The paper's filter, time warp and root normalisation; the clips as
        they were; or a caller's alignment function (which a model cannot
        repeat on a new clip).
    features : str, tuple of str or None
        The warping's feature spec by name (a preset or feature names);
        None when it was not given by name.
    group_size : int or None
        The warping's unit scaling of the feature vectors (``"dtw"`` only:
        None there means the raw vectors).
    repair_glitches : bool
        Whether capture glitches were repaired first.
    references : {"one", "auto", "per_style"} or None
        ``"dtw"`` only: whether all clips were warped onto one reference
        (``"one"``) or styles onto references of their own (the
        ``build_tensor`` option; the groups are in ``reference["references"]``).
    """

    align: str | None
    features: str | tuple[str, ...] | None
    group_size: int | None = None
    repair_glitches: bool = False
    references: str | None = None

    def to_dict(self) -> dict:
        """As model files store it (``reference["preparation"]``): ``group_size`` and ``references`` only
        for ``"dtw"``."""
        out = {"align": self.align, "features": list(self.features) if isinstance(self.features, tuple)
               else self.features, "repair_glitches": self.repair_glitches}
        if self.align == "dtw":
            out["group_size"] = self.group_size
            out["references"] = self.references
        return out

    @classmethod
    def from_dict(cls, stored: Mapping) -> "Preparation":
        """From :meth:`to_dict`'s form.  Files from before the group size was recorded unit-scaled the
        features' 3-vectors, those from before glitch repair repaired nothing, and those from before
        references per style warped onto one."""
        features, warped = stored["features"], stored["align"] == "dtw"
        return cls(align=stored["align"], features=tuple(features) if isinstance(features, list) else features,
                   group_size=stored.get("group_size", 3 if warped else None),
                   repair_glitches=bool(stored.get("repair_glitches", False)),
                   references=stored.get("references", "one" if warped else None))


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
    preparation : Preparation, optional
        How the clips were prepared, so that a new clip can be prepared the
        same way; None for a tensor built before it was recorded.

    Attributes
    ----------
    modes : tuple of str
        All mode names in axis order, technical first.
    """

    def __init__(self, data, natural_modes, labels, skeletons, cell_skeleton,
                 representation="quaternion", layout="frame_dof", fps=30.0, observed=None,
                 reference=None, names=None, warp_times=None, reference_motion=None,
                 group_references=None, preparation=None):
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
        self.preparation = preparation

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
           "observed", "reference", "names", "warp_times", "reference_motion",
           "group_references", "preparation")
