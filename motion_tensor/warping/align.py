"""Warping motions onto a reference's time axis.

A warping path pairs frames of a motion (column 0) with frames of a reference
(column 1).  :func:`warp_to_reference` turns the motion into one frame per
reference frame; :func:`align_motions` computes the paths for a set of clips
on physics features with the multiscale DTW of :mod:`.dtw` and warps them all.

Examples
--------
>>> import numpy as np
>>> from motion_tensor.skeleton import Motion, Skeleton
>>> skel = Skeleton(names=["root"], parents=[-1], offsets=[[0, 0, 0]])
>>> clip = Motion(skel, fps=30, root_translation=np.arange(4.0)[:, None] * [1, 0, 0],
...               rotations=np.tile([1.0, 0, 0, 0], (4, 1, 1)))
>>> path = np.array([[0, 0], [1, 1], [1, 2], [2, 3], [3, 3]])   # frame 1 held, 2 and 3 merged
>>> warp_to_reference(clip, path, 4).root_translation[:, 0]
array([0. , 1. , 1.5, 2.5])
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from ..errors import MotionTensorError
from ..rotations import align_signs, make_continuous, quat_normalize, quat_slerp
from ..skeleton import Motion
from .dtw import multiscale_dtw_path

__all__ = ["warp_to_reference", "align_motions"]


def _check_path(path, n_motion: int, n_reference: int, name: str) -> np.ndarray:
    path = np.asarray(path)
    if path.ndim != 2 or path.shape[1] != 2 or path.dtype.kind not in "iu":
        raise MotionTensorError(f"warp_to_reference {name!r}: the path must be a (K, 2) integer "
                                f"array of (motion frame, reference frame), got {path.dtype} "
                                f"{path.shape}")
    steps = np.diff(path, axis=0)
    if (path[0].tolist() != [0, 0] or path[-1].tolist() != [n_motion - 1, n_reference - 1]
            or np.any(steps < 0) or np.any(steps > 1) or np.any(steps.sum(axis=1) == 0)):
        raise MotionTensorError(
            f"warp_to_reference {name!r}: the path must run from (0, 0) to ({n_motion - 1}, "
            f"{n_reference - 1}) in steps (1, 0), (0, 1), (1, 1) for a {n_motion}-frame motion "
            f"and {n_reference} reference frames")
    return path.astype(np.int64)


def warp_to_reference(motion: Motion, path, n_frames: int, fps: float | None = None) -> Motion:
    """The motion on a reference's time axis, one frame per reference frame.

    Where several motion frames map to one reference frame (the motion is
    faster there), their rotations are averaged per joint (sign-consistent
    quaternion mean) and their root translations and offsets are averaged.
    Where one motion frame maps to ``r`` consecutive reference frames (the
    motion is slower), those frames advance uniformly from it towards the
    next motion frame, at fractions ``0, 1/r, ..., (r-1)/r``, by slerp for
    rotations and linearly for translation; the last motion frame is held.

    Parameters
    ----------
    motion : Motion
    path : array_like of int, shape (K, 2)
        ``(motion frame, reference frame)`` pairs from ``(0, 0)`` to
        ``(motion.n_frames - 1, n_frames - 1)``, e.g. from
        ``dtw_path(motion_features, reference_features)``.
    n_frames : int
        Frames of the reference.
    fps : float, optional
        Rate of the result (the reference's); defaults to the motion's.

    Returns
    -------
    Motion
        ``n_frames`` frames; ``metadata["warping_path"]`` keeps the path.
    """
    path = _check_path(path, motion.n_frames, int(n_frames), motion.name)
    source, target = path[:, 0], path[:, 1]
    group_start = np.flatnonzero(np.r_[True, target[1:] != target[:-1]])   # one group per ref frame
    group_size = np.diff(np.r_[group_start, len(path)])
    first_frame = source[group_start]
    q = make_continuous(quat_normalize(motion.rotations), axis=0)
    last = motion.n_frames - 1

    # Reference frames shared with no other motion frame: fractional times within the frame's run.
    single = group_size == 1
    run_start = np.r_[True, first_frame[1:] != first_frame[:-1]] | ~single
    run_id = np.cumsum(run_start) - 1
    run_len = np.bincount(run_id, weights=single)[run_id]
    position = np.arange(len(first_frame)) - np.flatnonzero(run_start)[run_id]
    # a run whose frame also closed the previous (averaged) group starts one step later
    group_last = source[group_start + group_size - 1]
    shared = (np.r_[False, group_last[:-1] == first_frame[1:]] & run_start)[np.flatnonzero(run_start)]
    shared = shared[run_id].astype(float)
    frac = np.where(single & (first_frame < last),
                    (position + shared) / np.maximum(run_len + shared, 1), 0.0)
    nxt = np.minimum(first_frame + 1, last)

    # Groups of several motion frames: means aligned to the group's first frame.
    members = q[source]
    members = align_signs(members, q[first_frame][np.repeat(np.arange(len(group_start)),
                                                            group_size)])
    mean_q = quat_normalize(np.add.reduceat(members, group_start, axis=0))

    rotations = np.where(single[:, None, None],
                         quat_slerp(q[first_frame], q[nxt], frac[:, None]), mean_q)

    def combine(x):
        shape = (-1,) + (1,) * (x.ndim - 1)
        mean = np.add.reduceat(x[source], group_start, axis=0) / group_size.reshape(shape)
        interpolated = x[first_frame] + (x[nxt] - x[first_frame]) * frac.reshape(shape)
        return np.where(single.reshape(shape), interpolated, mean)

    return motion.copy(
        fps=motion.fps if fps is None else float(fps),
        rotations=rotations,
        root_translation=combine(motion.root_translation),
        offsets=None if motion.offsets is None else combine(motion.offsets),
        metadata={**motion.metadata, "warping_path": path},
    )


def _is_spec(features) -> bool:
    """Whether ``features`` names physics features (a preset or a list of names)."""
    return isinstance(features, str) or (
        isinstance(features, (list, tuple)) and len(features) > 0
        and all(isinstance(f, str) for f in features))


def _physics():
    """:mod:`motion_tensor.physics.features`, which feature specs need."""
    try:
        from ..physics import features
    except ImportError as err:      # the physics module is optional for callers with features
        raise MotionTensorError(
            f"align_motions: feature specs need motion_tensor.physics, which could not be "
            f"imported ({err}); pass a callable or precomputed arrays") from err
    return features


def _feature_arrays(motions: Sequence[Motion], features) -> list[np.ndarray]:
    if callable(features):
        arrays = [np.asarray(features(m), dtype=float) for m in motions]
    elif _is_spec(features):
        arrays = [_physics().motion_features(m, features) for m in motions]
    else:
        arrays = [np.asarray(f, dtype=float) for f in features]
        if len(arrays) != len(motions):
            raise MotionTensorError(f"align_motions: {len(arrays)} feature arrays for "
                                    f"{len(motions)} motions")
    for motion, array in zip(motions, arrays):
        if array.ndim != 2 or len(array) != motion.n_frames:
            raise MotionTensorError(
                f"align_motions: features of {motion.name!r} must have shape ({motion.n_frames}, d), "
                f"got {array.shape}")
    return arrays


#: A block shorter than this fraction of its longest frame in the clip is rounding, not a
#: direction: the features are derivatives of positions, whose rounding leaves about 1e-13 of a
#: block's peak where a segment stands still (HDM_tr_grabHighR_025 holds still for a few frames).
#: The cosine cost normalises what is left, so that noise would weigh as much as a real movement
#: and turn with the clip's heading.  The square root of eps is far above the rounding and far
#: below any movement.
STILL_FRACTION = float(np.sqrt(np.finfo(float).eps))


def _blocks(features: np.ndarray, size: int, name: str, unit: bool) -> np.ndarray:
    """Each frame's consecutive ``size``-column blocks, zero where shorter than
    :data:`STILL_FRACTION` of the block's longest frame in the clip, and else
    scaled to unit length when ``unit``."""
    if features.shape[1] % size:
        raise MotionTensorError(f"align_motions: features of {name!r} have {features.shape[1]} "
                                f"columns, not a multiple of the group size {size} (group_size=None "
                                "compares the raw vectors)")
    blocks = features.reshape(len(features), -1, size)
    norm = np.linalg.norm(blocks, axis=2, keepdims=True)
    moving = (norm > STILL_FRACTION * norm.max(axis=0, initial=0.0)) & (norm > 0)
    if unit:
        blocks = np.divide(blocks, norm, out=np.zeros_like(blocks), where=moving)
    else:
        blocks = np.where(moving, blocks, 0.0)
    return blocks.reshape(features.shape)


def align_motions(motions: Sequence[Motion], reference: "int | Motion" = 0,
                  features: "str | Sequence[str] | Callable | Sequence[np.ndarray]" = "auto",
                  group_size: "int | None | str" = 3, levels: int = 6,
                  coarsest_hz: float = 4.0) -> list[Motion]:
    """Time-warp a set of motions onto a reference (paper §3.2).

    Each motion's features are aligned to the reference's features by
    :func:`~motion_tensor.warping.multiscale_dtw_path` and the motion is
    warped with :func:`warp_to_reference`, so all results have the
    reference's frame count and rate.

    Parameters
    ----------
    motions : sequence of Motion
        At the reference's frame rate (resample first otherwise).
    reference : int or Motion
        Index into ``motions`` or a separate clip.
    features : str, list of str, callable or list of arrays
        ``"auto"`` (the preset the paper chooses for the clips' motion class,
        :func:`motion_tensor.physics.features.feature_preset_for`), a feature
        spec of :func:`motion_tensor.physics.motion_features` (``"full"``,
        ``"walking"``, ``["com_acc", "L:left_foot"]``, ...), a function
        ``motion -> (F, d)`` array, or one precomputed array per motion (the
        reference's appended last when ``reference`` is a Motion).
    group_size : int, None or "auto"
        Scale each frame's consecutive blocks of this many feature columns to
        unit length before the cosine cost, so that every feature weighs the
        same; None keeps the raw vectors, whose cosine is the paper's cost.
        Default 3: on the HDM05 pairs of the paper's preset classes it finds the exact DTW optimum
        more often (97.3 % against 93.2 %) with a smaller pose distance (``benchmarks/features.py``);
        arrays and callables whose columns are not 3-vectors need ``None``.
        ``"auto"`` is :func:`motion_tensor.physics.features.feature_group_size`
        of a feature spec: None for the paper's presets (``"walking"``,
        ``"grabbing"``, ``"grabbing_left"``, ``"cartwheel"``, as ``"auto"``
        features choose them), 3 (the 3-vectors of
        :func:`motion_tensor.physics.motion_features`) for ``"full"`` and
        feature lists; None for callables and arrays.  ``group_size=3``
        unit-scales a paper preset's vectors too (``benchmarks/features.py``
        compares both on every same-class pair of the HDM05 clips).
    levels, coarsest_hz
        Passed to :func:`~motion_tensor.warping.multiscale_dtw_path`.

    Returns
    -------
    list of Motion
        The warped motions, in input order; ``metadata["warping_path"]`` and
        ``metadata["warping_cost"]`` record each alignment (the reference
        itself maps onto itself), ``metadata["warping_features"]`` the
        feature spec (``"auto"`` resolved; None for callables and arrays) and
        ``metadata["warping_group_size"]`` the group size (``"auto"``
        resolved; None: raw vectors).
    """
    motions = list(motions)
    if isinstance(reference, Motion):
        clips = motions + [reference]
        ref_index = len(motions)
    else:
        if not (-len(motions) <= int(reference) < len(motions)):
            raise MotionTensorError(f"align_motions: reference index {reference} is out of range "
                                    f"for {len(motions)} motions")
        clips = motions
        ref_index = int(reference) % len(motions)
    ref = clips[ref_index]
    for clip in clips:
        if abs(clip.fps - ref.fps) > 1e-9 * ref.fps:
            raise MotionTensorError(f"align_motions: {clip.name!r} runs at {clip.fps} fps, the "
                                    f"reference {ref.name!r} at {ref.fps}; resample first")
    if isinstance(features, str) and features == "auto":
        features = _physics().feature_preset_for(clips)
    arrays = _feature_arrays(clips, features)
    if group_size == "auto":
        group_size = _physics().feature_group_size(features) if _is_spec(features) else None
    if group_size is not None:
        arrays = [_blocks(a, int(group_size), c.name, unit=True) for a, c in zip(arrays, clips)]
    elif _is_spec(features):   # the 3-vectors of physics features: still ones are rounding
        arrays = [_blocks(a, 3, c.name, unit=False) for a, c in zip(arrays, clips)]
    aligned = []
    for index, motion in enumerate(motions):
        path, cost = multiscale_dtw_path(arrays[index], arrays[ref_index], fps=ref.fps,
                                         levels=levels, coarsest_hz=coarsest_hz)
        warped = warp_to_reference(motion, path, ref.n_frames, fps=ref.fps)
        warped.metadata["warping_cost"] = cost
        warped.metadata["warping_features"] = features if _is_spec(features) else None
        warped.metadata["warping_group_size"] = group_size
        aligned.append(warped)
    return aligned
