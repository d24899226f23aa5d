"""Preparing a new clip exactly as a tensor's clips were prepared.

Orientation filter, time warp onto the model's reference on the recorded
features, root normalisation, the tensor's rate and frame count, and the
tensor's representation with signs and calibration twists made consistent
with its cells (:func:`prepare_clip`).
"""

from __future__ import annotations

import numpy as np

from ..errors import MotionTensorError
from ..preprocess import at_rate, normalize_root, orientation_filter, resample
from ..signs import consistent_quaternions, mean_tracks
from ..skeleton import Motion
from ..tensor.timing import source_times

__all__ = ["prepare_clip", "prepared_clip", "reference_index"]


def reference_index(tensor) -> tuple[int, ...]:
    """The reference clip's cell, or the first cell of a hand-made tensor without reference facts."""
    index = tensor.reference_cell
    return (0,) * len(tensor.natural_modes) if index is None else index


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
    return prepared_clip(tensor, motion)[:2]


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


def prepared_clip(tensor, motion: Motion) -> tuple[np.ndarray, np.ndarray, dict | None]:
    """:func:`prepare_clip`'s data and times, and the root normalisation applied (None: none)."""
    name = motion.name or "<clip>"
    tensor.checked_skeleton(motion.skeleton)
    preparation = tensor.preparation
    if preparation is not None and preparation.repair_glitches:
        from ..glitches import repair_glitches
        motion = repair_glitches(motion)
    if preparation is None:
        raise MotionTensorError(f"clip {name!r}: the model's tensor does not record how its clips "
                                "were prepared (built before analysis existed); rebuild the model")
    if preparation.align == "dtw":
        reference, n_frames = _reference_for(tensor, motion)
        if reference is None or preparation.features is None:
            raise MotionTensorError(f"clip {name!r}: the model's tensor keeps no reference clip or "
                                    "named warping features to align new clips to; rebuild it "
                                    "with a feature spec (a preset name or a list of names)")
        from ..warping.align import align_motions
        clip = orientation_filter(motion)
        clip = at_rate(clip, reference.fps)
        warped = normalize_root(align_motions([clip], reference=reference, features=preparation.features,
                                              group_size=preparation.group_size, n_frames=n_frames,
                                              fps=tensor.fps)[0])
    elif preparation.align is None:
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
        data = codec.align_to(codec.encode(aligned)[None], tensor.cell_data(reference_index(tensor)))[0]
    return data, source_times(clip, warped, tensor.n_frames), warped.metadata.get("root_normalization")
