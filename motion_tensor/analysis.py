"""Running a motion model backwards: projecting new clips, classifying them, style transfer, timing blends.

A :class:`~motion_tensor.tensor.MotionModel` synthesises a motion from one
weight vector per natural mode.  Here a new clip is prepared exactly as the
tensor's clips were (orientation filter, time warp onto the model's
reference, root normalisation, the tensor's rate and frame count) and the
weights that synthesise it best are estimated (:func:`project`); the nearest
label per mode classifies it (:func:`classify`); replacing some modes'
weights and undoing the clip's time warp transfers it to another style or
actor (:func:`transfer`).  Every tensor cell keeps the time of its own clip
at each tensor frame (its warping path), so a synthesis can blend timing
with the same weights it blends poses (:func:`blended_timing`,
:func:`retime`; :func:`source_frames` says which frame of the synthesis a
retimed or resampled motion plays).  :func:`confidence` estimates a
synthesis' error per frame from leave-one-out errors
(:func:`leave_one_out_errors`), and :func:`add` folds a new clip into a model
without warping the others again.

Projection (``method="alternating"``) solves, per natural mode ``k`` with the other modes' weights
fixed, the least-squares problem over the mode's label weights ``w_k`` with
``sum(w_k) = 1`` (the model is linear in each mode's weights, so the
columns are the syntheses with mode ``k`` one-hot), and iterates over the
modes until the residual stops falling (alternating least squares).  The
sum constraint removes the scale the modes could trade between them and
keeps the weights affine combinations of recorded entries, as the sliders
are.  ``method="joint"`` instead solves for one weight per cell and sums
them per mode.

The products here are written as ``einsum``, which numpy runs in its own
loops without waking a BLAS thread: most have a side of a handful (the
labels of a mode, the cells of a grid), and so do the solves; the model's
own products and decompositions run under its one-thread bound.

This module sits above the tensor package: it takes models and tensors as
arguments (``project(model, clip)``, not a method of the model), and the
tensor package imports nothing from here.

Examples
--------
>>> from motion_tensor.synthetic import synthetic_motions
>>> from motion_tensor.tensor import MotionModel, build_tensor
>>> clips = synthetic_motions(n_actors=3, n_styles=2, n_repetitions=2)
>>> model = MotionModel(build_tensor(clips, align=None))
>>> clip = model.tensor.motion({"actor": "A2", "style": "deposit", "repetition": 1})
>>> weights = project(model, clip)
>>> round(weights["actor"]["A2"], 6), round(weights["style"]["deposit"], 6)
(1.0, 1.0)
>>> dict(classify(model, clip))
{'actor': 'A2', 'style': 'deposit', 'repetition': 1}
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from .errors import MotionTensorError
from .preprocess import at_rate, normalize_root, orientation_filter, resample
from .physics.facing import up_rotation
from .rotations import quat_angle, quat_apply, quat_multiply
from .signs import consistent_quaternions, mean_tracks
from .skeleton import Motion
# Forward timing is the model's (tensor/timing.py); its names stay importable from here.
from .tensor.timing import TIMING_STRETCH, blended_timing, retime, source_frames, source_times

__all__ = ["source_times", "prepare_clip", "projected_weights", "project", "classify",
           "Classification", "ClassificationChecks", "classification_checks", "transfer", "blended_timing", "retime", "source_frames",
           "leave_one_out_errors", "confidence", "add", "PROJECTION_METHODS", "CLASSIFY_BY"]

PROJECTION_METHODS = ("alternating", "joint")
CLASSIFY_BY = ("error", "weights")
#: Alternating sweeps stop when the residual falls by less than this fraction.
_RELATIVE_GAIN = 1e-10
_MAX_SWEEPS = 200


# ---------------------------------------------------------------------------
# Preparing a clip as the tensor's clips were

def _reference_index(tensor) -> tuple[int, ...]:
    labels = tensor.reference.get("labels", {})
    try:
        return tensor.cell_index({m: labels[m] for m in tensor.natural_modes if m in labels})
    except MotionTensorError:   # a hand-made tensor without reference facts
        return (0,) * len(tensor.natural_modes)


def prepare_clip(tensor, motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """A new clip in the tensor's representation, on its reference's timing.

    Returns
    -------
    data : ndarray, shape ``(F, D)``
        The clip filtered, warped onto the reference, root-normalised,
        resampled and encoded as the tensor's cells were.
    times : ndarray, shape ``(F,)``
        Seconds into the clip at each tensor frame (its warping path).

    Raises
    ------
    MotionTensorError
        The clip is on another skeleton layout, or the tensor does not
        record how its clips were prepared (built by an older version, or
        with a custom alignment function).
    """
    return _prepared(tensor, motion)[:2]


def _reference_for(tensor, motion: Motion) -> tuple[Motion | None, int | None]:
    """The clip a new clip is warped onto and the frame count it is stretched to (None: the reference's).

    With styles warped onto references of their own (``tensor.reference["references"]``), the
    reference of the clip's style's group, by its style label, else of the group whose median
    duration is nearest the clip's (in ratio: the groups differ in typical duration); stretched
    onto the longest group reference's frame count, as the tensor's cells were.
    """
    grouping = tensor.reference.get("references")
    if not grouping:
        return tensor.reference_motion, None
    groups = grouping["groups"]
    label = motion.labels.get(grouping["mode"])
    chosen = next((g for g in groups if label in g["styles"]), None)
    if chosen is None:
        duration = max((motion.n_frames - 1) / motion.fps, np.finfo(float).tiny)
        chosen = min(groups, key=lambda g: abs(np.log(duration / g["median_seconds"])))
    return tensor.group_references.get(chosen["name"]), max(g["source_frames"] for g in groups)


def _prepared(tensor, motion: Motion) -> tuple[np.ndarray, np.ndarray, dict | None]:
    """:func:`prepare_clip`'s data and times, and the root normalisation applied (None: none)."""
    name = motion.name or "<clip>"
    tensor.checked_skeleton(motion.skeleton)
    preparation = tensor.reference.get("preparation")
    if preparation is not None and preparation.get("repair_glitches"):
        from .glitches import repair_glitches
        motion = repair_glitches(motion)
    if preparation is None:
        raise MotionTensorError(f"clip {name!r}: the model's tensor does not record how its clips "
                                "were prepared (built before analysis existed); rebuild the model")
    if preparation["align"] == "dtw":
        reference, n_frames = _reference_for(tensor, motion)
        if reference is None or preparation["features"] is None:
            raise MotionTensorError(f"clip {name!r}: the model's tensor keeps no reference clip or "
                                    "named warping features to align new clips to; rebuild it "
                                    "with a feature spec (a preset name or a list of names)")
        from .warping.align import align_motions
        clip = orientation_filter(motion)
        clip = at_rate(clip, reference.fps)
        # Tensors from before the group size was recorded unit-scaled the features' 3-vectors.
        warped = normalize_root(align_motions([clip], reference=reference,
                                              features=preparation["features"],
                                              group_size=preparation.get("group_size", 3),
                                              n_frames=n_frames)[0])
    elif preparation["align"] is None:
        clip = warped = motion
    else:
        raise MotionTensorError(f"clip {name!r}: the model's clips were aligned by a custom "
                                "function, which a model cannot repeat on a new clip")
    aligned = warped
    aligned = at_rate(aligned, tensor.fps)
    if aligned.n_frames != tensor.n_frames:
        aligned = resample(aligned, n_frames=tensor.n_frames)
    codec = tensor.codec
    if codec.kind == "quaternion":   # signs and calibration as the tensor's cells were made consistent
        rotations, _, _ = consistent_quaternions(aligned.rotations[None], [aligned.skeleton],
                                                 mean=mean_tracks(tensor.all_rotations()[tensor.observed]))
        data = codec.encode(aligned.copy(rotations=rotations[0]))
    else:
        data = codec.align_to(codec.encode(aligned)[None], tensor.cell_data(_reference_index(tensor)))[0]
    return data, source_times(clip, warped, tensor.n_frames), warped.metadata.get("root_normalization")


# ---------------------------------------------------------------------------
# Projection

def _affine_least_squares(columns: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``argmin ||columns @ w - target||`` subject to ``sum(w) = 1``.

    Substituting ``w_0 = 1 - sum(w_1..)`` leaves an unconstrained problem in
    the differences to the first column, solved from its small normal
    equations (least squares, so a rank-deficient mode gets the minimum-norm
    weights).
    """
    n = columns.shape[1]
    if n == 1:
        return np.ones(1)
    differences = columns[:, 1:] - columns[:, :1]
    gram = np.einsum("ij,ik->jk", differences, differences)
    right = np.einsum("ij,i->j", differences, target - columns[:, 0])
    rest = np.linalg.lstsq(gram, right, rcond=None)[0]
    return np.r_[1.0 - rest.sum(), rest]


def _weights(model, rows: Sequence[np.ndarray]) -> dict:
    return dict(zip(model.tensor.natural_modes, rows))


def _mode_columns(model, rows: list[np.ndarray], k: int) -> np.ndarray:
    """``(F * D, n_k)``: the syntheses with mode ``k`` one-hot per label and the other modes at ``rows``."""
    columns = []
    for one_hot in np.eye(len(rows[k])):
        trial = list(rows)
        trial[k] = one_hot
        columns.append(model.synthesize_data(_weights(model, trial)).reshape(-1))
    return np.stack(columns, axis=1)


def _residual(model, rows, target: np.ndarray) -> float:
    difference = model.synthesize_data(_weights(model, rows)).reshape(-1) - target
    return float(np.einsum("i,i->", difference, difference))


def projected_weights(model, data: np.ndarray, method: str = "alternating") -> list[np.ndarray]:
    """Per natural mode, the label weights (summing to 1) whose synthesis fits ``data`` ``(F, D)`` best."""
    if method not in PROJECTION_METHODS:
        raise MotionTensorError(f"projection method must be one of {PROJECTION_METHODS}, got {method!r}")
    tensor = model.tensor
    target = np.asarray(data, dtype=float).reshape(-1)
    if target.size != tensor.n_frames * tensor.n_dofs:
        raise MotionTensorError(f"projection needs ({tensor.n_frames}, {tensor.n_dofs}) data in the "
                                f"tensor's representation, got {np.shape(data)}")
    sizes = tensor.grid_shape
    if method == "joint":
        cells = tensor.cells()
        columns = np.stack([model.reconstruct_data(c).reshape(-1) for c in cells], axis=1)
        cell_weights = _affine_least_squares(columns, target).reshape(sizes)
        axes = range(len(sizes))
        return [cell_weights.sum(axis=tuple(a for a in axes if a != k)) for k in axes]
    rows = [np.full(n, 1.0 / n) for n in sizes]
    residual = _residual(model, rows, target)
    for _ in range(_MAX_SWEEPS):
        for k in range(len(rows)):
            rows[k] = _affine_least_squares(_mode_columns(model, rows, k), target)
        previous, residual = residual, _residual(model, rows, target)
        if previous - residual <= _RELATIVE_GAIN * previous:
            break
    return rows


def project(model, motion: Motion, method: str = "joint") -> dict[str, dict]:
    """How much of each label a new clip is, per natural mode.

    The clip is prepared as the tensor's clips were (:func:`prepare_clip`)
    and its weights estimated by least squares in the model's factor spaces
    (see the module docstring); they sum to 1 per mode and synthesise the
    model's best version of the clip when given to ``model.synthesize``.

    Parameters
    ----------
    model : MotionModel
    motion : Motion
        On the tensor's skeleton layout, at any frame rate.
    method : {"joint", "alternating"}
        ``"joint"`` (one weight per cell, summed per mode) names a
        left-out clip's actor more often than ``"alternating"`` (rank-one
        weights, the model's own best fit of the clip): the commit message
        of this module has the counts.

    Returns
    -------
    dict
        Mode -> {label: weight}.
    """
    data, _ = prepare_clip(model.tensor, motion)
    rows = projected_weights(model, data, method)
    return {m: {label: float(w) for label, w in zip(model.tensor.labels[m], row)}
            for m, row in zip(model.tensor.natural_modes, rows)}


class Classification(dict):
    """Mode -> nearest label, with ``confidence``: mode -> the margin, a number in [0, 1].

    The margin is the relative lead of the best label over the second best:
    0 when they tie, 1 when only one label fits (or the mode has one
    label).  It is not a probability: how often a margin names the right
    label depends on the model, which :func:`classification_checks`
    measures.  With those checks, ``checked`` maps each mode to ``(right,
    checked)``: of the model's own takes left out with a margin no larger,
    how many were named right (``None``: no take left out was that close, or
    the mode was not checked); ``not_in_model`` lists the modes a new clip
    cannot belong to (its repetition: a new clip is a new take), whose
    label says nothing.
    """

    def __init__(self, labels: Mapping, confidence: Mapping[str, float],
                 checked: Mapping[str, tuple[int, int] | None] | None = None,
                 not_in_model: Sequence[str] = ()):
        super().__init__(labels)
        self.confidence = dict(confidence)
        self.checked = dict(checked or {})
        self.not_in_model = tuple(not_in_model)


def _margins(model, rows: list[np.ndarray], target: np.ndarray, by: str) -> list[tuple[int, float]]:
    """Per natural mode of ``model``, ``(best label index, margin)`` of the projected ``rows`` (see
    :func:`classify`); a mode of one label is ``(0, 1.0)``."""
    out = []
    for k, row in enumerate(rows):
        if len(row) == 1:
            out.append((0, 1.0))
            continue
        if by == "weights":
            score = -row
        else:
            columns = _mode_columns(model, rows, k)
            score = np.sqrt(np.einsum("ij,ij->j", columns - target[:, None], columns - target[:, None]))
        order = np.argsort(score, kind="stable")
        best, second = score[order[0]], score[order[1]]
        margin = float(np.clip(second - best, 0.0, 1.0)) if by == "weights" \
            else float(1.0 - best / second) if second > 0 else 0.0
        out.append((int(order[0]), margin))
    return out


class ClassificationChecks:
    """How :func:`classify` fares on the model's own takes left out one repetition at a time.

    ``new_take_mode`` is the natural mode a new clip cannot belong to (the
    last one, the repetitions: a new clip is a new take); ``margins[mode]``
    and ``right[mode]`` are the margin and whether the label was right for
    every recorded take left out, per other mode with several labels.
    """

    def __init__(self, by: str, method: str, new_take_mode: str, margins: Mapping[str, np.ndarray],
                 right: Mapping[str, np.ndarray]):
        self.by, self.method, self.new_take_mode = by, method, new_take_mode
        self.margins = {m: np.asarray(v, dtype=float) for m, v in margins.items()}
        self.right = {m: np.asarray(v, dtype=bool) for m, v in right.items()}

    def checked(self, mode: str, margin: float) -> tuple[int, int] | None:
        """``(right, checked)`` of the left-out takes of ``mode`` whose margin is at most ``margin`` (as
        close a call or closer: a share that does not flatter a narrow lead), ``None`` when there are none."""
        if mode not in self.margins:
            return None
        # a margin equal up to rounding counts as no larger
        close = self.margins[mode] <= margin + 8 * np.finfo(float).eps * max(1.0, abs(margin))
        if not close.any():
            return None
        return int(self.right[mode][close].sum()), int(close.sum())


def classification_checks(model, by: str = "weights", method: str = "joint") -> ClassificationChecks:
    """Leave-one-out checks of :func:`classify` on the model's own clips.

    Each entry of the repetition mode (the last natural mode) is left out in
    turn; a model of the same method and ranks (capped to what the rest
    allows) is fitted to the rest, and every recorded take of the left-out
    entry is classified in it as a new clip would be (its prepared data
    projected, ``by`` and ``method`` as :func:`classify`).  Per other mode
    with several labels this gives each take's margin and whether its label
    came out right.  A model with one repetition per cell checks nothing.
    """
    if by not in CLASSIFY_BY:
        raise MotionTensorError(f"classify by must be one of {CLASSIFY_BY}, got {by!r}")
    tensor = model.tensor
    natural = tensor.natural_modes
    mode = len(natural) - 1
    checked_modes = [k for k, n in enumerate(tensor.grid_shape) if k != mode and n > 1]
    margins: dict[str, list[float]] = {natural[k]: [] for k in checked_modes}
    right: dict[str, list[bool]] = {natural[k]: [] for k in checked_modes}
    entries = tensor.grid_shape[mode] if checked_modes else 0
    for entry in range(entries if entries > 1 else 0):
        keep = np.arange(tensor.grid_shape[mode]) != entry
        held_model = type(model)(_sub_tensor(tensor, mode, keep), method=model.method)
        held_model = held_model.truncate({m: min(r, held_model.ranks[m]) for m, r in model.ranks.items()})
        for cell in tensor.cells():
            if cell[mode] != entry or not tensor.observed[cell]:
                continue
            data = tensor.cell_data(cell)
            rows = projected_weights(held_model, data, method)
            found = _margins(held_model, rows, data.reshape(-1), by)
            for k in checked_modes:
                margins[natural[k]].append(found[k][1])
                right[natural[k]].append(found[k][0] == cell[k])
    return ClassificationChecks(by, method, natural[mode], margins, right)


def classify(model, motion: Motion, by: str = "weights", method: str = "joint",
             checks: ClassificationChecks | None = None) -> Classification:
    """The nearest label per natural mode of a new clip, with a confidence per mode.

    Parameters
    ----------
    model : MotionModel
    motion : Motion
    by : {"weights", "error"}
        ``"error"``: per mode, the label whose one-hot synthesis (the other
        modes at the clip's projected weights) fits the prepared clip best;
        confidence ``1 - r_best / r_second`` of the residual norms.
        ``"weights"``: the label with the largest projected weight;
        confidence ``w_best - w_second`` clipped to [0, 1].
    method : {"joint", "alternating"}
        The projection (:func:`projected_weights`).
    checks : ClassificationChecks, optional
        :func:`classification_checks` of ``model`` (same ``by`` and
        ``method``): fills the result's ``checked`` and ``not_in_model``.
    """
    if by not in CLASSIFY_BY:
        raise MotionTensorError(f"classify by must be one of {CLASSIFY_BY}, got {by!r}")
    if checks is not None and (checks.by, checks.method) != (by, method):
        raise MotionTensorError(f"the checks were made classifying by {checks.by!r} with {checks.method!r} "
                                f"weights, not by {by!r} with {method!r}")
    tensor = model.tensor
    data, _ = prepare_clip(tensor, motion)
    rows = projected_weights(model, data, method)
    found = _margins(model, rows, data.reshape(-1), by)
    labels = {mode: tensor.labels[mode][best] for mode, (best, _) in zip(tensor.natural_modes, found)}
    confidence = {mode: margin for mode, (_, margin) in zip(tensor.natural_modes, found)}
    if checks is None:
        return Classification(labels, confidence)
    checked = {mode: checks.checked(mode, confidence[mode]) for mode in tensor.natural_modes
               if mode != checks.new_take_mode}
    return Classification(labels, confidence, checked, (checks.new_take_mode,))


# ---------------------------------------------------------------------------
# Transfer and timing

def transfer(model, motion: Motion, weights: Mapping, as_clip: bool = True,
             method: str = "alternating", fps: float | None = None) -> Motion:
    """A new clip in another style (or actor, ...): the named modes' weights replaced.

    The clip's projected weights (:func:`project`) are kept for the natural
    modes ``weights`` does not name, the named ones are replaced (any
    weights ``model.synthesize`` takes, e.g. ``{"style": {"depositFloorR":
    1.0}}``), and the synthesis is put on the clip's own skeleton.

    Parameters
    ----------
    as_clip : bool
        Undo the clip's time warp and its root normalisation, so the result
        has the clip's own timing, duration, frame rate (its frame count
        within one frame of the clip's), start position and heading; False
        keeps the model's frame: the reference's timing at the tensor's
        rate, root normalised, frame for frame comparable with the tensor's
        cells.
    fps : float, optional
        With ``as_clip``, the result's rate instead of the clip's own.

    Notes
    -----
    The time warp is undone by evaluating the model's frames at the clip's
    own frame times (:func:`retime` at the clip's rate on its warping
    path): every output frame is one slerp between two neighbouring model
    frames.  Retiming at the tensor's rate and then resampling to the
    clip's (:func:`~motion_tensor.preprocess.resample`) would interpolate
    twice, between frames that are themselves interpolated, and place the
    frames on the tensor's clock instead of the clip's.
    """
    tensor = model.tensor
    unknown = set(weights) - set(tensor.natural_modes)
    if unknown:
        raise MotionTensorError(f"transfer weights name modes {sorted(unknown)}; the natural modes "
                                f"are {tensor.natural_modes}")
    data, times, placement = _prepared(tensor, motion)
    rows = projected_weights(model, data, method)
    combined = {m: weights[m] if m in weights else row for m, row in zip(tensor.natural_modes, rows)}
    result = model.synthesize(combined, name=f"{motion.name or 'clip'}_transfer",
                              skeleton=motion.skeleton)
    result.metadata["transfer"] = {"source": motion.name, "weights": {
        m: [float(x) for x in row] for m, row in zip(tensor.natural_modes, rows)}}
    if not as_clip:
        return result
    placed = result if placement is None else _placed(result, placement)
    return retime(placed, times, fps=motion.fps if fps is None else fps)


def _placed(motion: Motion, normalization: Mapping) -> Motion:
    """``motion`` with a root normalisation (:func:`~motion_tensor.preprocess.normalize_root`'s metadata) undone."""
    turn = up_rotation(-normalization["heading"], motion.skeleton.up_axis)
    rotations = motion.rotations.copy()
    rotations[:, 0] = quat_multiply(turn, rotations[:, 0])
    return motion.copy(rotations=rotations, root_translation=quat_apply(turn, motion.root_translation)
                       - np.asarray(normalization["translation"]))


# ---------------------------------------------------------------------------
# Reliability of a synthesis

def _held_out_mode(tensor) -> int:
    """The natural mode left out one entry at a time: the last with several entries (the repetitions)."""
    several = [k for k, n in enumerate(tensor.grid_shape) if n > 1]
    if not several:
        raise MotionTensorError("leave-one-out needs a natural mode with several entries; the "
                                f"tensor's grid is {dict(zip(tensor.natural_modes, tensor.grid_shape))}")
    return several[-1]


def _sub_tensor(tensor, mode: int, keep: np.ndarray):
    """The tensor without some entries of one natural mode (same class: this module imports no tensor code)."""
    grid_axis = len(tensor.data.shape) - len(tensor.grid_shape) + mode
    name = tensor.natural_modes[mode]
    take = lambda array, axis: np.compress(keep, array, axis=axis)  # noqa: E731
    labels = dict(tensor.labels)
    labels[name] = [v for v, k in zip(tensor.labels[name], keep) if k]
    return type(tensor)(
        take(tensor.data, grid_axis), tensor.natural_modes, labels, tensor.skeletons,
        take(tensor.cell_skeleton, mode), tensor.representation, tensor.layout, fps=tensor.fps,
        observed=take(tensor.observed, mode), reference=tensor.reference,
        names=take(tensor.names, mode),
        warp_times=None if tensor.warp_times is None else take(tensor.warp_times, mode + 1),
        reference_motion=tensor.reference_motion, group_references=tensor.group_references)


def _frame_errors(tensor, original: np.ndarray, other: np.ndarray) -> np.ndarray:
    """Per-frame mean rotation error (degrees) over the rotating joints between two ``(F, D)`` encodings."""
    joints = tensor.codec.joints
    first = tensor.codec.decode(original)[0][:, joints]
    second = tensor.codec.decode(other)[0][:, joints]
    return quat_angle(first, second, degrees=True).mean(axis=1)


def leave_one_out_errors(model) -> np.ndarray:
    """Per cell and frame, how far the model is from a recording it has not seen: ``(F, n_1, ..., n_N)`` degrees.

    Each entry of the held-out mode (the last natural mode with several
    entries, the repetitions) is left out in turn: a model of the same
    method and ranks (capped to what the rest allows) is fitted to the rest,
    and every recorded cell of the left-out entry is projected into it
    (joint weights, :func:`projected_weights`); the rotation error of that
    projection per frame is the cell's entry.  Imputed cells are ``nan``.
    """
    tensor = model.tensor
    mode = _held_out_mode(tensor)
    errors = np.full((tensor.n_frames,) + tensor.grid_shape, np.nan)
    for entry in range(tensor.grid_shape[mode]):
        keep = np.arange(tensor.grid_shape[mode]) != entry
        rest = _sub_tensor(tensor, mode, keep)
        held_model = type(model)(rest, method=model.method)
        held_model = held_model.truncate({m: min(r, held_model.ranks[m]) for m, r in model.ranks.items()})
        cells = rest.cells()
        columns = np.stack([held_model.reconstruct_data(c).reshape(-1) for c in cells], axis=1)
        for cell in tensor.cells():
            if cell[mode] != entry or not tensor.observed[cell]:
                continue
            data = tensor.cell_data(cell)
            fit = np.einsum("ij,j->i", columns, _affine_least_squares(columns, data.reshape(-1)))
            errors[(slice(None),) + cell] = _frame_errors(tensor, data, fit.reshape(data.shape))
    return errors


def confidence(model, weights: Mapping | None = None, errors: np.ndarray | None = None,
               frame_positions: np.ndarray | None = None) -> np.ndarray:
    """The estimated error (degrees) per frame of ``model.synthesize(weights)``: ``(F,)``.

    The leave-one-out errors (:func:`leave_one_out_errors`, or ``errors``
    computed once before) of the cells, summed with the absolute values of
    the cells' weights (the products of their labels' weights, modes left
    out at their mean).  Inside the convex hull of the labels the weights
    are a convex combination and the estimate a weighted mean of the
    nearest cells' errors; weights outside it (negative, or not summing to
    1: extrapolation) grow it with their total absolute value.  Imputed
    cells have no leave-one-out error and do not count.

    ``frame_positions`` gives the estimate at fractional model frames
    instead (linear between them), e.g. a timing blend's own frames
    (``synthesize(weights, timing=True).metadata["timing"]["frame_positions"]``).
    """
    errors = leave_one_out_errors(model) if errors is None else errors
    rows = model._weight_rows(weights or {})
    cell_weights = np.abs(rows[0])
    for row in rows[1:]:
        cell_weights = np.multiply.outer(cell_weights, np.abs(row))
    recorded = np.isfinite(errors[0])
    curve = np.einsum("fc,c->f", errors[:, recorded], cell_weights[recorded])
    if frame_positions is None:
        return curve
    return np.interp(frame_positions, np.arange(len(curve)), curve)


# ---------------------------------------------------------------------------
# Folding a clip into a model

def _technical_projection(array: np.ndarray, factors: Sequence[np.ndarray]) -> np.ndarray:
    """``array x_1 U_1^T ... x_T U_T^T`` over its first ``len(factors)`` axes."""
    for axis, factor in enumerate(factors):
        moved = np.moveaxis(array, axis, 0)
        flat = np.einsum("nr,nx->rx", factor, moved.reshape(moved.shape[0], -1))
        array = np.moveaxis(flat.reshape((factor.shape[1],) + moved.shape[1:]), 0, axis)
    return array


def _projected_extension(model, stored: np.ndarray, old_grid: tuple, changed: list, n_technical: int):
    """The extended tensor ``stored`` times the transposed technical factors.

    The model's part is ``core x_natural U_natural`` when every natural
    factor is square (the core is the tensor times all transposed factors,
    so orthogonal natural factors undo themselves there): only the
    ``changed`` cells (grid indices) need the large product.
    """
    modes = model.modes
    technical = [model.factors[m] for m in modes[:n_technical]]
    natural = [model.factors[m] for m in modes[n_technical:]]
    if any(f.shape[0] != f.shape[1] for f in natural):
        return _technical_projection(stored, technical)
    recorded = model.core
    for k, factor in enumerate(natural):
        moved = np.moveaxis(recorded, n_technical + k, 0)
        flat = np.einsum("nr,rx->nx", factor, moved.reshape(moved.shape[0], -1))
        recorded = np.moveaxis(flat.reshape((factor.shape[0],) + moved.shape[1:]), 0, n_technical + k)
    projected = np.zeros(recorded.shape[:n_technical] + stored.shape[n_technical:])
    projected[(slice(None),) * n_technical + tuple(slice(n) for n in old_grid)] = recorded
    for cell in changed:
        at = (slice(None),) * n_technical + tuple(cell)
        projected[at] = _technical_projection(stored[at], technical)
    return projected


def _natural_decomposition(projected: np.ndarray, first: int, ranks: Sequence[int]):
    """Truncated HOSVD of ``projected`` over its axes from ``first`` on: ``(core, factors)``."""
    factors = []
    for k, rank in enumerate(ranks):
        unfolded = np.moveaxis(projected, first + k, 0).reshape(projected.shape[first + k], -1)
        values, vectors = np.linalg.eigh(np.einsum("ix,jx->ij", unfolded, unfolded))
        factors.append(np.ascontiguousarray(vectors[:, ::-1][:, :rank]))
    core = projected
    for k, factor in enumerate(factors):
        moved = np.moveaxis(core, first + k, 0)
        flat = np.einsum("nr,nx->rx", factor, moved.reshape(moved.shape[0], -1))
        core = np.moveaxis(flat.reshape((factor.shape[1],) + moved.shape[1:]), 0, first + k)
    return core, factors


def add(model, motion: Motion, cell: Mapping, compare: bool = False):
    """Fold a new clip into a model without rebuilding it.

    The clip is prepared as the tensor's clips were (:func:`prepare_clip`)
    and stored in ``cell`` (labels for every natural mode; a label the mode
    does not have yet adds an entry, whose other cells are imputed from the
    clip's projected weights, unobserved).  The technical factors (frame,
    DOF) stay fixed; the tensor projected onto them is decomposed again over
    the natural modes only, which are a few entries each, so the natural
    factors take the clip in.  Ranks are kept; a mode at full rank that
    gains an entry gains a rank.  At truncated technical ranks the fixed
    subspaces are those of the clips the model was built from, so a clip
    far outside them drifts from a rebuild: ``compare`` says how far.

    Parameters
    ----------
    model : MotionModel
    motion : Motion
    cell : mapping
        Mode -> label, e.g. ``{"actor": "bd", "style": "grabHighR", "repetition": 4}``.
    compare : bool
        Also decompose the extended tensor from scratch at the same ranks
        (a full rebuild's model) and report its E_total.

    Returns
    -------
    (MotionModel, dict)
        The new model and a report: the ``cell``'s labels and the
        ``new_labels`` it added; with ``compare`` also ``e_total`` of the new
        model, ``e_total_rebuild`` and ``drift_percent``.

    Raises
    ------
    MotionTensorError
        ``cell`` misses or adds modes, or names a cell that holds a recording.
    """
    tensor = model.tensor
    natural = tensor.natural_modes
    if set(cell) != set(natural):
        raise MotionTensorError(f"add: cell {dict(cell)} must give a label for each natural mode "
                                f"{natural}")
    data, times = prepare_clip(tensor, motion)
    old_grid = tensor.grid_shape
    grows = [cell[m] not in tensor.labels[m] for m in natural]
    index = tuple(n if new else tensor.labels[m].index(cell[m])
                  for m, n, new in zip(natural, old_grid, grows))
    if not any(grows) and tensor.observed[index]:
        raise MotionTensorError(f"add: cell {dict(cell)} already holds the recording "
                                f"{tensor.names[index]!r}; one clip per cell")
    grid = tuple(n + g for n, g in zip(old_grid, grows))
    old = tuple(slice(n) for n in old_grid)
    frames_dofs = np.zeros((tensor.n_frames, tensor.n_dofs) + grid)
    frames_dofs[(slice(None), slice(None)) + old] = tensor.frames_dofs()
    observed = np.zeros(grid, bool)
    observed[old] = tensor.observed
    warp_times = np.zeros((tensor.n_frames,) + grid)
    reference_times = tensor.warp_times[(slice(None),) + _reference_index(tensor)] \
        if tensor.warp_times is not None else np.arange(tensor.n_frames) / tensor.fps
    warp_times[(slice(None),) + old] = tensor.warp_times if tensor.warp_times is not None \
        else reference_times[(slice(None),) + (None,) * len(grid)]
    names = np.full(grid, "", dtype=object)
    names[old] = tensor.names
    skeletons = list(tensor.skeletons)
    if not any(motion.skeleton is s for s in skeletons):
        skeletons.append(motion.skeleton)
    cell_skeleton = np.zeros(grid, np.int64)
    cell_skeleton[old] = tensor.cell_skeleton
    if any(grows):
        rows = projected_weights(model, data, "alternating")
        for new_cell in np.ndindex(*grid):
            if all(i < n for i, n in zip(new_cell, old_grid)):
                continue
            weights = {m: rows[k] if grows[k] else np.eye(n)[i]
                       for k, (m, i, n) in enumerate(zip(natural, new_cell, old_grid))}
            frames_dofs[(slice(None), slice(None)) + new_cell] = model.synthesize_data(weights)
            warp_times[(slice(None),) + new_cell] = reference_times
            cell_skeleton[new_cell] = cell_skeleton[_reference_index(tensor)]
    frames_dofs[(slice(None), slice(None)) + index] = data
    observed[index] = True
    warp_times[(slice(None),) + index] = times
    names[index] = motion.name
    cell_skeleton[index] = next(k for k, s in enumerate(skeletons) if s is motion.skeleton)
    labels = {m: list(tensor.labels[m]) + ([cell[m]] if g else []) for m, g in zip(natural, grows)}
    stored = frames_dofs if tensor.layout == "frame_dof" else frames_dofs.reshape((-1,) + grid)
    extended = type(tensor)(stored, natural, labels, skeletons, cell_skeleton, tensor.representation,
                            tensor.layout, fps=tensor.fps, observed=observed,
                            reference=tensor.reference, names=names, warp_times=warp_times,
                            reference_motion=tensor.reference_motion,
                            group_references=tensor.group_references)

    n_technical = len(tensor.modes) - len(natural)
    technical = [model.factors[m] for m in tensor.modes[:n_technical]]
    ranks = []
    for m, g, n in zip(natural, grows, grid):
        rank = model.ranks[m] + (1 if g and model.ranks[m] == model.full_ranks[m] else 0)
        ranks.append(min(rank, n, int(np.prod([r.shape[1] for r in technical])) *
                         int(np.prod(grid)) // n))
    changed = [c for c in np.ndindex(*grid) if c == index or any(i >= n for i, n in zip(c, old_grid))]
    core, natural_factors = _natural_decomposition(
        _projected_extension(model, stored, old_grid, changed, n_technical), n_technical, ranks)
    folded = type(model)(extended, method=model.method,
                         _decomposition=(core, technical + natural_factors, None))
    report = {"cell": extended.cell_labels(index),
              "new_labels": {m: cell[m] for m, g in zip(natural, grows) if g}}
    if compare:
        report["e_total"] = folded.e_total()
        rebuilt = type(model)(extended, method=model.method)
        rebuilt = rebuilt.truncate(folded.ranks) if model.method == "hosvd" else \
            type(model)(extended, folded.ranks, method=model.method)
        report["e_total_rebuild"] = rebuilt.e_total()
        report["drift_percent"] = 100.0 * abs(report["e_total"] - report["e_total_rebuild"]) / \
            max(report["e_total_rebuild"], np.finfo(float).tiny)
    return folded, report
