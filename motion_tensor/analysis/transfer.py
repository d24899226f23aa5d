"""Style transfer: a clip with some modes' weights replaced, on its own timing, place and heading."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..errors import MotionTensorError
from ..physics.facing import up_rotation
from ..rotations import quat_apply, quat_multiply
from ..skeleton import Motion
from ..tensor.timing import retime
from .preparation import prepared_clip
from .projection import projected_weights

__all__ = ["transfer"]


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
    data, times, placement = prepared_clip(tensor, motion)
    rows = projected_weights(model, data, method)
    combined = {m: weights[m] if m in weights else row for m, row in zip(tensor.natural_modes, rows)}
    result = model.synthesize(combined, name=f"{motion.name or 'clip'}_transfer",
                              skeleton=motion.skeleton)
    result.metadata["transfer"] = {"source": motion.name, "weights": model.weights_by_label(rows)}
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
