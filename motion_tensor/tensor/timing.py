"""Forward timing of a model: where in its clip each tensor frame plays, and timing blends.

Each cell of a tensor keeps its warping curve (:func:`source_times`: the
seconds into its clip at every tensor frame).  A synthesis blends those
curves with its weights (:func:`blended_timing`) and plays the blended
motion on the result (:func:`retime`); :func:`source_frames` tells which
model frame each frame of a retimed or resampled motion plays.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import MotionTensorError
from ..preprocess import Timing, _sample_at
from ..skeleton import Motion

__all__ = ["TIMING_STRETCH", "source_times", "blended_timing", "retime", "source_frames"]


def source_times(source: Motion, warped: Motion, n_frames: int) -> np.ndarray:
    """Seconds into ``source`` at each of ``n_frames`` frames evenly spanning ``warped``.

    ``warped`` is ``source`` after alignment: its ``metadata["warping_times"]``
    (the smooth time map :func:`~motion_tensor.warping.align.warp_to_reference`
    sampled it along) gives the source frame at each of the reference's frames
    (more than ``warped``'s when it was aligned at a lower rate, ``align_motions(fps=)``).  A
    custom alignment may give only a ``"warping_path"`` pairing source frames
    with its frames: source frames averaged into one frame then count at
    their mean, except at the ends, which are the clip's first and last
    frames, and a source frame held over several frames advances evenly to
    the next one, so the curve rises until the source ends.  Without either,
    frame for frame.
    """
    times = warped.metadata.get("warping_times")
    path = warped.metadata.get("warping_path")
    if times is not None:
        frame_of = np.asarray(times, dtype=float)
    elif path is None:
        frame_of = np.arange(warped.n_frames, dtype=float)
    else:
        path = np.asarray(path)
        frame_of = np.bincount(path[:, 1], weights=path[:, 0], minlength=warped.n_frames) / \
            np.bincount(path[:, 1], minlength=warped.n_frames)
        frame_of[[0, -1]] = path[[0, -1], 0]   # the path's ends: the curve spans the whole clip
        rises = np.flatnonzero(np.r_[True, np.diff(frame_of) > 0])
        frame_of = np.interp(np.arange(warped.n_frames), rises, frame_of[rises])
    positions = np.linspace(0.0, len(frame_of) - 1, n_frames)
    return np.interp(positions, np.arange(len(frame_of)), frame_of) / source.fps


#: How far a timing blend may stretch beyond the recorded cells' durations (both ways).
TIMING_STRETCH = 2.0


def blended_timing(tensor, rows: Sequence[np.ndarray]) -> np.ndarray:
    """The cells' time-warp curves blended with the weights ``rows`` (one per natural mode): ``(F,)`` seconds.

    A cell's weight is the product of its labels' weights, as in the
    synthesis; the curve is the weighted sum over the weights' total (so
    weights that do not sum to 1 blend timing as their normalised
    version), made non-decreasing (weights that cancel, or nearly cancel
    so that their blend never runs forwards, take their absolute values instead),
    its duration held within :data:`TIMING_STRETCH` of the cells' shortest
    and longest durations.

    Raises
    ------
    MotionTensorError
        The tensor keeps no warping paths (a model file written before they
        were kept: rebuild it, or synthesize with ``timing=False``), or every
        cell weight is zero.
    """
    if tensor.warp_times is None:
        raise MotionTensorError("this model's tensor keeps no warping paths (a model file written "
                                "before timing blends); rebuild the model, or synthesize with "
                                "timing=False for the reference's timing")
    cell_weights = rows[0]
    for row in rows[1:]:
        cell_weights = np.multiply.outer(cell_weights, row)
    total, size = float(cell_weights.sum()), float(np.abs(cell_weights).sum())
    if size == 0.0:
        raise MotionTensorError("timing blend: every cell weight is 0, which blends no timing")
    grid_axes = tuple(range(1, tensor.warp_times.ndim))

    def blend(weights: np.ndarray, weights_total: float) -> np.ndarray:
        curve = np.tensordot(tensor.warp_times, weights, axes=(grid_axes, tuple(range(len(rows))))) \
            / weights_total
        return np.maximum.accumulate(curve - curve[0])

    # Weights that cancel (a total of rounding, e.g. a slider dragged through it live) or nearly cancel
    # so that their blend only runs backwards take their sizes' blend.
    curve = blend(cell_weights, total) if abs(total) > 1e-12 * size else None
    if curve is None or curve[-1] <= 0.0:
        curve = blend(np.abs(cell_weights), size)
    # Weights that nearly cancel divide by a tiny total: the curve then grows without bound (thousands
    # of frames for a slider a hair from zero).  The duration is held within TIMING_STRETCH of the
    # recorded cells' range; within it, the blend's own shape is kept.
    durations = (tensor.warp_times[-1] - tensor.warp_times[0]).ravel()
    low, high = durations.min() / TIMING_STRETCH, durations.max() * TIMING_STRETCH
    duration = float(curve[-1])
    if duration > high or 0.0 < duration < low:
        curve = curve * (np.clip(duration, low, high) / duration)
    return curve


def retime(motion: Motion, times: np.ndarray, fps: float | None = None) -> Motion:
    """The motion played on a time curve: frame ``k`` happens at ``times[k]`` seconds.

    Sampled at ``fps`` (default the motion's rate) over ``[0, times[-1]]``
    (slerp between frames, as :func:`~motion_tensor.preprocess.resample`),
    so the result lasts ``times[-1]`` seconds; ``metadata["timing"]`` (a
    :class:`~motion_tensor.preprocess.Timing`) holds the duration and each
    new frame's (fractional) frame of ``motion``.
    """
    times = np.asarray(times, dtype=float)
    if times.shape != (motion.n_frames,) or not np.all(np.isfinite(times)) or np.any(np.diff(times) < 0):
        raise MotionTensorError(f"retime {motion.name!r}: times must be {motion.n_frames} finite, "
                                f"non-decreasing seconds, got shape {times.shape}")
    fps = motion.fps if fps is None else float(fps)
    if not (np.isfinite(fps) and fps > 0):
        raise MotionTensorError(f"retime {motion.name!r}: fps must be positive, got {fps}")
    times = times - times[0]
    count = int(np.floor(times[-1] * fps + 1e-9)) + 1
    clock = np.arange(count) / fps
    rising = np.r_[True, np.diff(times) > 0]   # a held stretch maps to its first frame
    positions = np.interp(clock, times[rising], np.flatnonzero(rising).astype(float))
    result = _sample_at(motion, positions, fps)
    result.metadata["timing"] = Timing(float(times[-1]), positions)
    return result


def source_frames(motion: Motion, fps: float) -> np.ndarray:
    """Which (fractional) frame of its source, a clip at ``fps`` (e.g. the model's synthesis), each frame
    of ``motion`` plays: ``(F,)``.

    A retimed motion's ``metadata["timing"].frame_positions`` (:func:`retime`; resampling composes
    them), else each frame's time in frames at ``fps`` (a motion resampled from the source, or the
    source itself).
    """
    timing = motion.metadata.get("timing")
    if timing is not None:
        return timing.frame_positions
    return np.arange(motion.n_frames) * (float(fps) / motion.fps)
