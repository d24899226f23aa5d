"""Rates, key times and retimed frames.

A clip is keyed at its own rate: every captured frame at its time on the scene's timeline
(:func:`clip_key_frames`, fractional frames when the rates differ, as io_anim_bvh's Scale FPS), so
that its Action plays at its speed at any scene rate and holds every sample.  Everything the model
makes (a synthesis, a comparison's figures, a transfer, a retarget) is keyed on the scene's frames
(:func:`at_scene_rate`), so that it plays at its speed there and exports and bakes as it plays.
The Action records the rate of its keys (:data:`~..names.FPS_PROPERTY`) and, for a retimed
motion, which source frame each key plays (:data:`~..names.TIMING_PROPERTY`); reading an Action
goes by its keys' times (:func:`key_times`, :func:`sample_frames`).
"""

from __future__ import annotations

import bpy
import numpy as np

from ...motion_tensor.preprocess import Timing, at_rate
from ...motion_tensor.rates import same_rate
from ...motion_tensor.skeleton import Motion
from ..names import FPS_PROPERTY, TIMING_PROPERTY
from ..scene_change import FRAME_START, scene_rate

#: Key times closer than this (frames) are one time; spacings within it are even.
FRAME_TOLERANCE = 1e-3


def at_scene_rate(motion: Motion, scene) -> Motion:
    """``motion`` at the scene's frame rate (:func:`motion_tensor.preprocess.at_rate`: itself at the same
    rate, else resampled by the core), so that keyed on the scene's frames it plays at its speed.  A
    retimed motion's frame positions are composed by the resampling."""
    return at_rate(motion, scene_rate(scene))


def clip_key_frames(motion: Motion, scene) -> np.ndarray | None:
    """The scene frames ``motion``'s frames play at, at its speed: frame ``k`` at ``FRAME_START + k *
    scene rate / motion.fps`` (fractional when the rates differ); None when the rates are the same
    (:func:`~motion_tensor.rates.same_rate`), the keys then being the whole frames."""
    rate = scene_rate(scene)
    if same_rate(rate, motion.fps):
        return None
    return FRAME_START + np.arange(motion.n_frames) * (rate / motion.fps)


def action_rate(action) -> float:
    """The frames per second ``action``'s keys are at (the scene's when it does not say)."""
    return float(action.get(FPS_PROPERTY, 0.0)) or scene_rate(bpy.context.scene)


def key_times(fcurves) -> np.ndarray:
    """The sorted distinct frames the bone curves among ``fcurves`` have keys on (times within
    :data:`FRAME_TOLERANCE` are one)."""
    frames = [np.empty(0)]
    for fcurve in fcurves:
        if fcurve.data_path.startswith('pose.bones["') and len(fcurve.keyframe_points):
            co = np.empty(2 * len(fcurve.keyframe_points), dtype=np.float32)
            fcurve.keyframe_points.foreach_get("co", co)
            frames.append(co[0::2].astype(float))
    times = np.unique(np.concatenate(frames))
    if len(times) < 2:
        return times
    return times[np.concatenate([[True], np.diff(times) > FRAME_TOLERANCE])]


def even_step(times: np.ndarray) -> float | None:
    """The frames between the sorted key ``times`` when they are evenly spaced, else None (fewer than
    two).  Even: within :data:`FRAME_TOLERANCE` of a line through the first and the last key, or of
    the float32 resolution of the frames (Blender keeps key times in float32: a 120 Hz clip's keys on
    a 24 fps timeline are 0.2 frames apart, at frame 10,000 give or take 0.0005)."""
    if len(times) < 2:
        return None
    step = float((times[-1] - times[0]) / (len(times) - 1))
    line = times[0] + np.arange(len(times)) * step
    resolution = 2.0 * float(np.spacing(np.float32(np.abs(times).max())))
    return step if np.all(np.abs(times - line) <= max(FRAME_TOLERANCE, resolution)) else None


def sample_frames(times: np.ndarray) -> tuple[np.ndarray, float]:
    """``(frames to sample, frames per sample)``: the keys when evenly spaced (:func:`even_step`), else
    every whole frame from the first key to the last."""
    if len(times) < 2:
        return np.round(times), 1.0
    step = even_step(times)
    if step is not None:
        return times, step
    return np.arange(np.floor(times[0]), np.ceil(times[-1]) + 1.0), 1.0


def stored_timing(action, n_frames: int) -> Timing | None:
    """The timing :func:`.clip_actions.write_action` kept on ``action``, while its key count is still ``n_frames``
    (not when the keys were edited), else None."""
    timing = action.get(TIMING_PROPERTY)
    if timing is None or len(timing["frame_positions"]) != n_frames:
        return None
    return Timing(timing["duration"], np.array(timing["frame_positions"], dtype=float))
