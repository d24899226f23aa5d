"""Rates and retimed frames: every motion is keyed at the scene's frame rate (:func:`at_scene_rate`),
so that it plays at its speed there; the Action records the rate (:data:`~..names.FPS_PROPERTY`)
and, for a retimed motion, which source frame each key plays (:data:`~..names.TIMING_PROPERTY`),
which reading the Action gives back."""

from __future__ import annotations

import bpy
import numpy as np

from ...motion_tensor.preprocess import Timing, resample
from ...motion_tensor.skeleton import Motion
from ..names import FPS_PROPERTY, TIMING_PROPERTY
from ..scene_change import scene_rate


def at_scene_rate(motion: Motion, scene) -> Motion:
    """``motion`` resampled to the scene's frame rate by the core, so that its keys play at its speed, or
    ``motion`` itself when keying its frames at the scene's rate would move none of them by half a frame:
    a BVH's Frame Time has 6-7 digits (0.033333 reads as 30.0003 fps), and resampling such a clip would
    only blur its keys.  A retimed motion's frame positions are composed by the resampling."""
    fps = scene_rate(scene)
    if (motion.n_frames - 1) * abs(fps / motion.fps - 1.0) < 0.5:
        return motion
    return resample(motion, fps=fps)


def action_rate(action) -> float:
    """The frames per second ``action``'s keys are at (the scene's when it does not say)."""
    return float(action.get(FPS_PROPERTY, 0.0)) or scene_rate(bpy.context.scene)


def store_timing(action, motion: Motion) -> None:
    """Keep a retimed motion's timing on its Action (:data:`TIMING_PROPERTY`), or drop a stale one, so that
    reading the Action knows which source frame each key plays (e.g. a timing blend's contacts)."""
    timing = motion.metadata.get("timing")
    if timing is not None:
        action[TIMING_PROPERTY] = {"duration": timing.duration, "frame_positions": timing.frame_positions.tolist()}
    elif TIMING_PROPERTY in action:
        del action[TIMING_PROPERTY]


def stored_timing(action, n_frames: int) -> Timing | None:
    """The timing :func:`store_timing` kept on ``action``, while its key count is still ``n_frames``
    (not when the keys were edited), else None."""
    timing = action.get(TIMING_PROPERTY)
    if timing is None or len(timing["frame_positions"]) != n_frames:
        return None
    return Timing(timing["duration"], np.array(timing["frame_positions"], dtype=float))
