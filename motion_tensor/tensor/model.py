"""The multilinear motion model: a Tucker decomposition of a MotionTensor you can steer.

``MotionModel(tensor)`` decomposes the tensor by N-mode SVD (or HOOI) and
keeps the core and one factor matrix per mode.  Row ``i`` of a natural mode's
factor describes that mode's ``i``-th entry (an actor, a style, a take), so a
motion is synthesised from one weight vector per natural mode (Krüger et al.
2008, §2, §4.5-4.6; Vasilescu & Terzopoulos 2002 for the multilinear
synthesis):

    motion(w_1, ..., w_N) = C  x_frame U_frame  x_dof U_dof  x_1 (w_1^T U_1) ... x_N (w_N^T U_N)

One-hot weights reconstruct a recorded cell; any real weights interpolate
or extrapolate; a mode left out uses the mean of its rows.  The product of
the core with the technical factors is precomputed, so a synthesis is one
matrix-vector product with the Kronecker product of the small weight rows.

Examples
--------
>>> from motion_tensor.synthetic import synthetic_motions
>>> from motion_tensor.tensor import build_tensor
>>> tensor = build_tensor(synthetic_motions(n_actors=3, n_styles=2, n_repetitions=2), align=None)
>>> model = MotionModel(tensor)
>>> model.ranks["actor"], model.truncate({"dof": 20}).ranks["dof"]
(3, 20)
>>> blend = model.synthesize({"style": {"grab": 0.5, "deposit": 0.5}, "actor": {"A1": 1.0}})
>>> blend.n_frames, round(model.e_total(), 9)
(60, 0.0)
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from collections.abc import Mapping, Sequence
from typing import BinaryIO

import numpy as np

from ..errors import ModelFileError, MotionTensorError
from ..files import atomic_write
from ..skeleton import Motion, Skeleton
from .motion_tensor import TECHNICAL_MODES, MotionTensor, Preparation
from .decomposition import full_ranks, hooi, hosvd, multi_mode_dot, single_blas_thread
from .metrics import memory_percent, tensor_rotation_errors
from .timing import blended_timing, retime

__all__ = ["MotionModel", "load_model", "MODEL_FORMAT", "MODEL_FORMAT_VERSION"]

MODEL_FORMAT = "motion-tensor-model"
MODEL_FORMAT_VERSION = 3
# Version 1 stored only the model's own (possibly truncated) core and factors, so a loaded
# model had to decompose its tensor again before it could be truncated differently.
# Version 2 stores the full-rank HOSVD of HOSVD models (their ranks select its corner).
METHODS = ("hosvd", "hooi")


class MotionModel:
    """A (truncated) Tucker model of a :class:`MotionTensor`.

    Parameters
    ----------
    tensor : MotionTensor
    ranks : mapping of mode name to int, optional
        Ranks of some modes; the others keep full rank.
    method : {"hosvd", "hooi"}
        Truncated N-mode SVD, or HOOI refinement from it (same ranks, fit at
        least as good).

    Attributes
    ----------
    tensor : MotionTensor
    core : ndarray
    factors : dict of str to ndarray
        Mode name -> ``(n_k, r_k)`` orthonormal factor.
    method : str
    """

    def __init__(self, tensor: MotionTensor, ranks: Mapping[str, int] | None = None,
                 method: str = "hosvd", *, _decomposition=None):
        if method not in METHODS:
            raise MotionTensorError(f"method must be one of {METHODS}, got {method!r}")
        self.tensor = tensor
        self.method = method
        if _decomposition is not None:
            core, factors, self._full_hosvd = _decomposition
        else:
            rank_list = self._rank_list(ranks)
            self._full_hosvd = None
            if method == "hosvd":
                self._full_hosvd = hosvd(tensor.data)
                core, factors = _corner(self._full_hosvd, rank_list)
            else:
                core, factors, _ = hooi(tensor.data, rank_list)
        self.core = core
        self.factors = dict(zip(tensor.modes, factors))
        self._prepare_synthesis()

    # -- structure -----------------------------------------------------------------

    def _rank_list(self, ranks: Mapping[str, int] | None) -> list[int | None]:
        ranks = dict(ranks or {})
        unknown = set(ranks) - set(self.tensor.modes)
        if unknown:
            raise MotionTensorError(f"ranks name modes {sorted(unknown)}; the tensor's modes are "
                                    f"{self.tensor.modes}")
        top = dict(zip(self.tensor.modes, full_ranks(self.tensor.data.shape)))
        for mode, rank in ranks.items():
            if int(rank) != rank or not 1 <= rank <= top[mode]:
                raise MotionTensorError(f"rank of mode {mode!r} must be an integer in 1..{top[mode]}, "
                                        f"got {rank!r}")
        return [None if m not in ranks else int(ranks[m]) for m in self.tensor.modes]

    @property
    def modes(self) -> tuple[str, ...]:
        return self.tensor.modes

    @property
    def ranks(self) -> dict[str, int]:
        """Mode name -> rank (core size)."""
        return dict(zip(self.tensor.modes, self.core.shape))

    @property
    def full_ranks(self) -> dict[str, int]:
        """Mode name -> the largest possible rank."""
        return dict(zip(self.tensor.modes, full_ranks(self.tensor.data.shape)))

    def truncate(self, ranks: Mapping[str, int]) -> "MotionModel":
        """A new model with some modes truncated; modes not named keep full rank.

        HOSVD models slice the one full decomposition (exact: truncated HOSVD
        factors are leading columns); HOOI models are refitted.
        """
        rank_list = self._rank_list(ranks)
        if self.method == "hooi":
            return MotionModel(self.tensor, ranks, method="hooi")
        full = self._full_decomposition()
        core, factors = _corner(full, rank_list)
        return MotionModel(self.tensor, method="hosvd", _decomposition=(core, factors, full))

    def _full_decomposition(self):
        """The full-rank HOSVD ``(core, factors)`` HOSVD models are corners of.

        Models built here or loaded from a version-2 file carry it; a model
        read from a version-1 file decomposes its tensor once, on first need.
        """
        if self._full_hosvd is None:
            self._full_hosvd = hosvd(self.tensor.data)
        return self._full_hosvd

    def memory_percent(self) -> float:
        """Storage of core + factors relative to the full tensor, in percent."""
        return memory_percent(self.tensor.data.shape, self.core.shape)

    def __repr__(self) -> str:
        ranks = ", ".join(f"{m}={r}" for m, r in self.ranks.items())
        return f"MotionModel({ranks}; {self.method}, {self.memory_percent():.2f} % memory)"

    # -- synthesis -----------------------------------------------------------------

    def _prepare_synthesis(self):
        """Contract the core with the technical factors once: ``(F * D, prod natural ranks)``."""
        technical = len(TECHNICAL_MODES[self.tensor.layout])
        factors = [self.factors[m] for m in self.modes]
        basis = multi_mode_dot(self.core, factors[:technical] + [None] * (len(factors) - technical))
        self._basis = np.ascontiguousarray(basis.reshape(-1, int(np.prod(self.core.shape[technical:]))))
        self._natural = [self.factors[m] for m in self.tensor.natural_modes]

    def weight_rows(self, weights: Mapping) -> list[np.ndarray]:
        """Per natural mode, the weight vector over its entries (mean weights where left out).

        ``weights`` as :meth:`synthesize` takes them: mode -> ``{label: weight}``
        (labels not named get 0) or one weight per entry.
        """
        unknown = set(weights) - set(self.tensor.natural_modes)
        if unknown:
            raise MotionTensorError(f"weights name modes {sorted(unknown)}; the natural modes are "
                                    f"{self.tensor.natural_modes}")
        rows = []
        for mode in self.tensor.natural_modes:
            values = self.tensor.labels[mode]
            given = weights.get(mode)
            if given is None:
                rows.append(np.full(len(values), 1.0 / len(values)))
                continue
            if isinstance(given, Mapping):
                missing = [v for v in given if v not in values]
                if missing:
                    raise MotionTensorError(f"weights for mode {mode!r} name {missing}, not among "
                                            f"its labels {values}")
                row = np.array([float(given.get(v, 0.0)) for v in values])
            else:
                row = np.asarray(given, dtype=float).reshape(-1)
                if row.shape != (len(values),):
                    raise MotionTensorError(f"weights for mode {mode!r} need {len(values)} entries "
                                            f"({values}), got {row.shape[0]}")
            if not np.all(np.isfinite(row)):
                raise MotionTensorError(f"weights for mode {mode!r} must be finite, got {row}")
            rows.append(row)
        return rows

    def weights_by_label(self, rows: Sequence[np.ndarray]) -> dict[str, dict]:
        """``{mode: {label: weight}}`` of weight rows (one per natural mode): the one form weights take
        outside the model (:meth:`synthesize`'s input and its motion's ``metadata["weights"]``,
        :func:`motion_tensor.analysis.project`'s result, the JSON Blender keeps on an Action)."""
        return {m: {label: float(w) for label, w in zip(self.tensor.labels[m], row)}
                for m, row in zip(self.tensor.natural_modes, rows)}

    def _combine(self, coefficient_rows: Sequence[np.ndarray]) -> np.ndarray:
        kron = coefficient_rows[0]
        for row in coefficient_rows[1:]:
            kron = np.multiply.outer(kron, row).reshape(-1)
        # One thread, as for the decompositions: a BLAS worker woken here would still be spinning
        # when the next slider update or HOSVD starts (see decomposition's module docstring).
        with single_blas_thread():
            flat = self._basis @ kron
        return flat.reshape(self.tensor.n_frames, self.tensor.n_dofs)

    def synthesize_data(self, weights: Mapping | None = None) -> np.ndarray:
        """The un-normalised synthesis ``(F, D)`` in the tensor's representation.

        Linear in each mode's weights (multilinear overall): this is the
        model's raw output before quaternions are renormalised.
        """
        rows = self.weight_rows(weights or {})
        return self._combine([w @ u for w, u in zip(rows, self._natural)])

    def reconstruct_data(self, cell) -> np.ndarray:
        """The un-normalised reconstruction ``(F, D)`` of one cell (labels dict or grid indices)."""
        index = self.tensor.cell_index(cell)
        return self._combine([u[i] for u, i in zip(self._natural, index)])

    def reconstruct(self, cell, skeleton: Skeleton | None = None) -> Motion:
        """The model's version of a recorded cell, e.g. ``{"actor": "bd", "repetition": 1}``.

        Natural modes with a single value may be left out.  The motion uses
        the cell's own skeleton unless ``skeleton`` is given (one with the
        tensor's joints and channels, e.g. ``tensor.reference_skeleton``).
        """
        index = self.tensor.cell_index(cell)
        labels = self.tensor.cell_labels(index)
        if skeleton is None:
            skeleton = self.tensor.skeletons[self.tensor.cell_skeleton[index]]
        return self.tensor.to_motion(
            self.reconstruct_data(index), self.tensor.checked_skeleton(skeleton),
            name="rec_" + "_".join(str(v) for v in labels.values()), labels=labels,
            metadata={"model": "reconstruction", "ranks": self.ranks, "method": self.method})

    def synthesize(self, weights: Mapping | None = None, name: str = "synthesized",
                   skeleton: Skeleton | None = None, timing: bool = False) -> Motion:
        """A new motion from weights over the entries of the natural modes.

        Parameters
        ----------
        weights : mapping
            Mode -> weights, either ``{label: weight}`` (labels not named get
            0) or a sequence with one weight per entry.  Any real values
            (interpolation, extrapolation); modes left out use the mean of
            their factor rows.  E.g. ``{"style": {"grabHighR": 0.5,
            "depositFloorR": 0.5}, "actor": {"bd": 1.0}}``.
        name : str
        skeleton : Skeleton, optional
            The skeleton to put the motion on, with the tensor's joints and
            channels (e.g. ``tensor.reference_skeleton``, so that every
            synthesis shows on one armature).  Default: the skeleton of the
            cell with the largest weight in every mode.
        timing : bool
            Also blend the cells' time-warp curves with the same weights
            (:func:`motion_tensor.tensor.timing.blended_timing`), so the motion
            takes the blended duration instead of the reference's.  Needs a
            tensor that kept its warping paths (built by this version).

        Returns
        -------
        Motion
            Quaternions renormalised, root translation synthesised too.
        """
        weights = dict(weights or {})
        rows = self.weight_rows(weights)
        index = tuple(int(np.argmax(np.abs(w))) for w in rows)
        if skeleton is None:
            skeleton = self.tensor.skeletons[self.tensor.cell_skeleton[index]]
        skeleton = self.tensor.checked_skeleton(skeleton)
        data = self._combine([w @ u for w, u in zip(rows, self._natural)])
        labels = {m: self.tensor.labels[m][i] for m, i in zip(self.tensor.natural_modes, index)
                  if m in weights}
        motion = self.tensor.to_motion(data, skeleton, name=name, labels=labels, metadata={
            "model": "synthesis", "ranks": self.ranks, "method": self.method,
            "weights": self.weights_by_label(rows)})
        if not timing:
            return motion
        return retime(motion, blended_timing(self.tensor, rows))

    # -- errors --------------------------------------------------------------------

    def reconstruction(self) -> np.ndarray:
        """The whole reconstructed tensor, in the tensor's layout."""
        return multi_mode_dot(self.core, [self.factors[m] for m in self.modes])

    def cell_errors(self) -> np.ndarray:
        """E_mot of every cell (degrees), grid-shaped; imputed cells are ``nan``."""
        errors = tensor_rotation_errors(self.tensor, self.reconstruction())
        return np.where(self.tensor.observed, errors, np.nan)

    def e_total(self) -> float:
        """The paper's E_total (degrees): mean E_mot over the tensor's recorded (aligned) motions."""
        return float(np.nanmean(self.cell_errors()))

    # -- persistence ---------------------------------------------------------------

    def save(self, destination: str | os.PathLike | BinaryIO) -> None:
        """Write the model (and its tensor) as ``.npz`` with JSON metadata to a path or binary file object.

        Format version 3: the tensor, and for HOSVD models the full-rank
        decomposition with the model's ranks in the metadata (the loaded
        model is its corner, and truncates to other ranks without a new
        HOSVD); HOOI models store their own core and factors.  Skeletons are
        stored as :meth:`Skeleton.to_dict <motion_tensor.skeleton.Skeleton.to_dict>`
        in the JSON metadata (versions 1 and 2 kept their arrays beside it,
        and still load).

        A path is written atomically (:func:`motion_tensor.files.atomic_write`):
        a failure raises :class:`~motion_tensor.errors.FileWriteError` naming
        the path and leaves no temporary file and any existing file
        untouched.  A file object (e.g. ``io.BytesIO``, to pack the model
        into a .blend without a temporary file) is written from its current
        position and left open.
        """
        arrays = self._arrays()
        if hasattr(destination, "write"):
            _write_npz(destination, arrays)
            return
        with atomic_write(destination, "wb") as file:
            _write_npz(file, arrays)

    def _arrays(self) -> dict[str, np.ndarray]:
        """Everything :meth:`save` writes: the arrays, and the JSON metadata as bytes."""
        tensor = self.tensor
        # HOSVD models store the full decomposition, so a loaded model truncates to any ranks
        # by slicing it, like the model that was saved; HOOI models store their own fit.
        core, factors = self._full_decomposition() if self.method == "hosvd" else \
            (self.core, [self.factors[m] for m in self.modes])
        arrays = {"core": core, "data": tensor.data, "observed": tensor.observed,
                  "cell_skeleton": tensor.cell_skeleton}
        if tensor.warp_times is not None:
            arrays["warp_times"] = tensor.warp_times
        if tensor.reference_motion is not None:
            arrays["reference_rotations"] = tensor.reference_motion.rotations
            arrays["reference_root_translation"] = tensor.reference_motion.root_translation
        for k, group in enumerate(tensor.reference.get("references", {}).get("groups", [])):
            arrays[f"group_reference_{k}_rotations"] = tensor.group_references[group["name"]].rotations
            arrays[f"group_reference_{k}_root_translation"] = \
                tensor.group_references[group["name"]].root_translation
        arrays.update({f"factor_{k}": f for k, f in enumerate(factors)})
        metadata = {
            "format": MODEL_FORMAT, "format_version": MODEL_FORMAT_VERSION,
            "modes": list(self.modes), "natural_modes": list(tensor.natural_modes),
            "labels": {m: [_json_safe(v) for v in tensor.labels[m]] for m in tensor.natural_modes},
            "layout": tensor.layout, "representation": tensor.representation,
            "fps": tensor.fps, "reference": _json_safe(_stored_reference(tensor)),
            "ranks": self.ranks, "method": self.method,
            "skeletons": [s.to_dict() for s in tensor.skeletons],
            "names": [str(n) for n in tensor.names.reshape(-1)],
        }
        arrays["metadata"] = np.frombuffer(json.dumps(metadata).encode("utf-8"), dtype=np.uint8)
        return arrays


def _stored_reference(tensor: MotionTensor) -> dict:
    """The reference facts as files store them: with the tensor's preparation as ``"preparation"``."""
    if tensor.preparation is None:
        return tensor.reference
    return {**tensor.reference, "preparation": tensor.preparation.to_dict()}


def _write_npz(file: BinaryIO, arrays: Mapping[str, np.ndarray]) -> None:
    """The archive ``np.savez`` writes (one uncompressed ``.npy`` member per array), closed on failure too.

    ``np.savez`` leaves its ZipFile open when a write fails; collected later,
    it seeks in the file the caller has closed by then and raises from its
    finaliser.
    """
    with zipfile.ZipFile(file, "w", zipfile.ZIP_STORED, allowZip64=True) as archive:
        for name, array in arrays.items():
            with archive.open(f"{name}.npy", "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(array), allow_pickle=False)


def _corner(decomposition, ranks: Sequence[int | None]):
    """Truncate a full HOSVD to ``ranks`` (None = full) by slicing core and factors."""
    core, factors = decomposition
    ranks = [f.shape[1] if r is None else r for f, r in zip(factors, ranks)]
    return (np.ascontiguousarray(core[tuple(slice(r) for r in ranks)]),
            [np.ascontiguousarray(f[:, :r]) for f, r in zip(factors, ranks)])


def _json_safe(value):
    """Plain JSON values from labels and metadata (numpy scalars unwrapped, other objects as text)."""
    if isinstance(value, Mapping):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return str(value)


def load_model(source: str | os.PathLike | BinaryIO) -> MotionModel:
    """Read a model written by :meth:`MotionModel.save` from a path or a binary file object.

    A file object (e.g. ``io.BytesIO`` of the bytes packed in a .blend) is
    read from its current position to its end; errors name it by its
    ``name`` if it has one, else by its type.

    Raises
    ------
    ModelFileError
        The file is missing, not a MotionTensor model (foreign), of a newer
        format version, or corrupted (unreadable, truncated, arrays missing
        or of the wrong shape).
    """
    if hasattr(source, "read"):
        path = str(getattr(source, "name", None) or f"<{type(source).__name__}>")
        try:
            raw = source.read()
        except OSError as exc:
            raise ModelFileError(f"cannot read the model: {exc.strerror or exc}", path) from None
        if isinstance(raw, str):
            raise ModelFileError("needs a binary file object, got text from read()", path)
    else:
        path = os.fspath(source)
        try:
            with open(path, "rb") as f:
                raw = f.read()
        except OSError as exc:
            raise ModelFileError(f"cannot read the model file: {exc.strerror or exc}", path) from None
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as archive:
            arrays = {name: archive[name] for name in archive.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise ModelFileError(f"not a readable .npz model file ({exc.__class__.__name__}: {exc})",
                             path) from None
    if "metadata" not in arrays:
        raise ModelFileError("foreign .npz file: no MotionTensor model metadata", path)
    try:
        metadata = json.loads(arrays.pop("metadata").tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, ValueError) as exc:
        raise ModelFileError(f"corrupted model metadata ({exc})", path) from None
    if not isinstance(metadata, dict) or metadata.get("format") != MODEL_FORMAT:
        raise ModelFileError(f"foreign file: format is {metadata.get('format') if isinstance(metadata, dict) else None!r}, "
                             f"expected {MODEL_FORMAT!r}", path)
    version = metadata.get("format_version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise ModelFileError(f"corrupted model metadata: format_version {version!r}", path)
    if version > MODEL_FORMAT_VERSION:
        raise ModelFileError(f"model format version {version} is newer than this MotionTensor "
                             f"reads ({MODEL_FORMAT_VERSION}); update MotionTensor", path)
    try:
        return _model_from_parts(metadata, arrays)
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise ModelFileError(f"corrupted model file: {exc.__class__.__name__}: {exc}", path) from None


def _model_from_parts(metadata: dict, arrays: dict) -> MotionModel:
    skeletons = [Skeleton.from_dict(s) if "offsets" in s else _skeleton_before_version_3(s, k, arrays)
                 for k, s in enumerate(metadata["skeletons"])]
    natural = metadata["natural_modes"]
    grid = tuple(len(metadata["labels"][m]) for m in natural)
    reference_motion = None
    if "reference_rotations" in arrays:   # files written before analysis have neither
        reference_motion = _reference_motion(metadata, skeletons, arrays)
    group_references = {   # styles warped onto references of their own (files before them have none)
        group["name"]: _reference_motion(metadata, skeletons, arrays, group, f"group_reference_{k}_")
        for k, group in enumerate(metadata["reference"].get("references", {}).get("groups", []))}
    reference = dict(metadata["reference"])
    preparation = reference.pop("preparation", None)   # files written before analysis have none
    tensor = MotionTensor(
        arrays["data"], natural, metadata["labels"], skeletons, arrays["cell_skeleton"],
        metadata["representation"], metadata["layout"], fps=metadata["fps"],
        observed=arrays["observed"], reference=reference,
        names=np.array(metadata["names"], dtype=object).reshape(grid),
        warp_times=arrays.get("warp_times"), reference_motion=reference_motion,
        group_references=group_references,
        preparation=None if preparation is None else Preparation.from_dict(preparation))
    modes = tuple(metadata["modes"])
    if modes != tensor.modes:
        raise ValueError(f"modes {modes} disagree with the layout's {tensor.modes}")
    core = arrays["core"]
    factors = [arrays[f"factor_{k}"] for k in range(len(modes))]
    if core.shape != tuple(f.shape[1] for f in factors) or \
            any(f.shape[0] != n for f, n in zip(factors, tensor.data.shape)):
        raise ValueError(f"core {core.shape} and factors {[f.shape for f in factors]} do not fit "
                         f"the tensor {tensor.data.shape}")
    method = metadata["method"]
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}")
    ranks = metadata["ranks"]
    if not isinstance(ranks, dict) or list(ranks) != list(modes):
        raise ValueError(f"ranks {ranks!r} must name the modes {list(modes)} in order")
    ranks = tuple(ranks[m] for m in modes)
    if metadata["format_version"] == 1 or method == "hooi":  # the model's own core and factors
        if core.shape != ranks:
            raise ValueError(f"core {core.shape} does not have the model's ranks {ranks}")
        return MotionModel(tensor, method=method, _decomposition=(core, factors, None))
    if core.shape != full_ranks(tensor.data.shape):
        raise ValueError(f"core {core.shape} is not the full-rank decomposition "
                         f"{full_ranks(tensor.data.shape)} of the tensor {tensor.data.shape}")
    if any(not isinstance(r, int) or not 1 <= r <= n for r, n in zip(ranks, core.shape)):
        raise ValueError(f"ranks {ranks} do not fit the full ranks {core.shape}")
    corner, corner_factors = _corner((core, factors), ranks)
    return MotionModel(tensor, method=method, _decomposition=(corner, corner_factors, (core, factors)))


def _skeleton_before_version_3(description: dict, k: int, arrays: dict) -> Skeleton:
    """Skeleton ``k`` of a version 1 or 2 file: JSON fields, and arrays beside the metadata."""
    ends = arrays[f"skeleton_{k}_end_sites"]
    return Skeleton(
        names=description["names"], parents=description["parents"],
        offsets=arrays[f"skeleton_{k}_offsets"],
        channels=[tuple(c) for c in description["channels"]], up_axis=description["up_axis"],
        end_sites={j: ends[i] for i, j in enumerate(description["end_site_joints"])},
        axis_rotations=arrays[f"skeleton_{k}_axis_rotations"], metadata=description["metadata"])


def _reference_motion(metadata: dict, skeletons: list[Skeleton], arrays: dict,
                      reference: dict | None = None, prefix: str = "reference_") -> Motion:
    """The filtered reference clip a model file stores (``reference``: a group's, under ``prefix``),
    on its cell's skeleton."""
    reference = metadata["reference"] if reference is None else reference
    natural = metadata["natural_modes"]
    index = tuple(metadata["labels"][m].index(reference["labels"][m]) for m in natural)
    skeleton = skeletons[int(arrays["cell_skeleton"][index])]
    motion = Motion(skeleton, fps=reference["source_fps"], name=reference["name"],
                    root_translation=arrays[f"{prefix}root_translation"],
                    rotations=arrays[f"{prefix}rotations"], labels=dict(reference["labels"]))
    # Stored unit already: normalising again moves last bits, and a loaded model would save other bytes.
    motion.rotations = arrays[f"{prefix}rotations"]
    return motion
