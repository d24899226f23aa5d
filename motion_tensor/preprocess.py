"""The paper's preprocessing of clips: orientation smoothing, root normalisation, resampling.

Krüger et al. (2008, §4.2) prepare the motions of a class in this order:

1. smooth every joint's orientation in the quaternion domain
   (:func:`orientation_filter`, Lee & Shin 2002);
2. time-warp each clip onto a reference clip on physics features
   (:func:`motion_tensor.warping.align_motions`);
3. normalise the root: start at the origin of the ground plane, facing +x
   (:func:`normalize_root`);
4. resample to 30 Hz (:func:`resample`).

:func:`preprocess` chains the steps for one clip in that order; given a
``reference`` clip it also performs step 2 between the filter and the root
normalisation, as the paper orders them, and before resampling because the
alignment is computed at the capture rate, where the features are most
detailed.  The physics features do not depend on where a clip happens, but,
being world-frame vectors, they do turn with its heading about the up axis.

Examples
--------
>>> import numpy as np
>>> from motion_tensor.skeleton import Motion, Skeleton
>>> skel = Skeleton(names=["root"], parents=[-1], offsets=[[0, 0, 0]])
>>> angles = np.linspace(0, 1, 11)                    # constant angular velocity
>>> q = np.stack([np.cos(angles / 2), 0 * angles, np.sin(angles / 2), 0 * angles], -1)
>>> clip = Motion(skel, fps=10, root_translation=np.zeros((11, 3)), rotations=q[:, None])
>>> bool(np.allclose(orientation_filter(clip).rotations, clip.rotations, atol=1e-12))
True
>>> resample(clip, fps=20).n_frames
21
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from .errors import MotionTensorError
from .physics.facing import facing_direction, heading_angle, up_rotation
from .rotations import (quat_apply, quat_conjugate, quat_exp, quat_log, quat_multiply,
                        quat_normalize, quat_slerp, make_continuous)
from .rates import same_rate
from .skeleton import Motion
# Capture glitches are repaired before everything else; their module holds the geometry.
from .glitches import Glitch, find_glitches, repair_glitches

__all__ = ["orientation_filter", "normalize_root", "resample", "at_rate", "preprocess", "Glitch",
           "find_glitches", "repair_glitches", "Timing"]

#: The binomial mask Lee & Shin (2002) use as their example.
DEFAULT_MASK = (1, 4, 6, 4, 1)
#: Root displacements shorter than this (metres) do not define a travel heading.
MIN_TRAVEL = 0.25


# ---------------------------------------------------------------------------
# Orientation filter

def _filter_coefficients(mask) -> np.ndarray:
    """Lee & Shin's coefficients ``b_m`` for ``m = -h .. h-1`` of a mask of length ``2h+1``."""
    a = np.asarray(mask, dtype=float).reshape(-1)
    if len(a) % 2 != 1 or len(a) < 3 or not np.all(np.isfinite(a)) or a.sum() <= 0:
        raise MotionTensorError(f"orientation_filter: the mask must have an odd length >= 3, finite "
                                f"values and a positive sum, got {list(a)}")
    a = a / a.sum()
    h = len(a) // 2
    cumulative = np.cumsum(a)                 # cumulative[k] = sum_{l <= k - h} a_l
    m = np.arange(-h, h)
    # b_m = -sum_{l <= m} a_l  (m < 0);   b_m = sum_{l > m} a_l = 1 - sum_{l <= m} a_l  (m >= 0)
    at_or_below = cumulative[m + h]
    return np.where(m < 0, -at_or_below, 1.0 - at_or_below)


def orientation_filter(motion: Motion, mask: Sequence[float] = DEFAULT_MASK) -> Motion:
    """Smooth every joint's orientation track with Lee & Shin's quaternion filter.

    For each joint the angular displacements ``w_j = log(q_j^-1 q_{j+1})``
    between neighbouring frames are filtered as vectors and applied back,

        q_i' = q_i exp( sum_{m=-h}^{h-1} b_m w_{i+m} ),

    with the mask ``a_k`` (``k = -h .. h``) normalised to sum 1 and
    ``b_m = -sum_{l <= m} a_l`` for ``m < 0``, ``b_m = sum_{l > m} a_l`` for
    ``m >= 0``.  For a symmetric mask the ``b_m`` sum to zero, so a constant
    angular velocity is left exactly as it is; results are unit quaternions
    by construction.  At the clip ends the displacement sequence is mirrored
    (``w_{-k} = w_{k-1}``), i.e. the motion is continued with the speeds it
    has next to the end, which again leaves constant angular velocity intact.
    Root translation and offsets are not changed.

    Parameters
    ----------
    motion : Motion
    mask : sequence of float
        Odd-length smoothing mask, e.g. the binomial ``(1, 4, 6, 4, 1)``.

    Returns
    -------
    Motion
        A copy with filtered rotations (``metadata["orientation_filter"]``
        records the mask).

    References
    ----------
    .. [1] J. Lee and S. Y. Shin, "General construction of time-domain filters
       for orientation data", IEEE TVCG 8(2), 119-128, 2002.
    """
    b = _filter_coefficients(mask)
    h = len(b) // 2
    q = make_continuous(quat_normalize(motion.rotations), axis=0)
    if motion.n_frames < 2:
        return motion.copy(metadata={**motion.metadata, "orientation_filter": list(mask)})
    displacement = quat_log(quat_multiply(quat_conjugate(q[:-1]), q[1:]))     # (F-1, J, 3)
    padded = np.pad(displacement, ((h, h), (0, 0), (0, 0)), mode="symmetric")
    F = motion.n_frames
    # sum over the 2h taps: padded index i + m + h holds w_{i+m}
    correction = sum(coefficient * padded[k: k + F] for k, coefficient in enumerate(b))
    filtered = quat_normalize(quat_multiply(q, quat_exp(correction)))
    return motion.copy(rotations=filtered,
                       metadata={**motion.metadata, "orientation_filter": list(mask)})


# ---------------------------------------------------------------------------
# Root normalisation

_UP = {"y": 1, "z": 2}
_HEADINGS = ("facing", "travel")


def normalize_root(motion: Motion, min_travel: float = MIN_TRAVEL,
                   heading: str = "facing") -> Motion:
    """Move and turn a clip so that it starts at the ground-plane origin facing along +x.

    The first frame's root is translated to the origin of the ground plane
    (its height is kept).  The clip is then rotated about the up axis so that
    the body faces +x in its first frame, the facing taken from the hips'
    left-right axis (:func:`~motion_tensor.physics.facing.facing_direction`):
    the paper turns the roots "to the same direction", and the facing is what
    the clips of a class share, whether they walk forwards, step backwards or
    stand.

    Parameters
    ----------
    motion : Motion
    min_travel : float
        Metres of travel from which ``heading="travel"`` takes the displacement.
    heading : {"facing", "travel"}
        ``"travel"`` turns the ground-plane displacement of the root from the
        first to the last frame onto +x instead, when it exceeds
        ``min_travel`` metres (else the facing).

    Returns
    -------
    Motion
        A copy; ``metadata["root_normalization"]`` holds the applied
        translation and heading angle (radians, about the up axis).
    """
    if heading not in _HEADINGS:
        raise MotionTensorError(f"normalize_root {motion.name!r}: heading must be 'facing' or "
                                f"'travel', got {heading!r}")
    skel = motion.skeleton
    up = _UP[skel.up_axis]
    plane = [k for k in range(3) if k != up]
    translation = motion.root_translation.copy()
    shift = np.zeros(3)
    shift[plane] = -translation[0, plane]
    translation += shift
    travel = translation[-1] - translation[0]
    travel[up] = 0.0
    if heading == "travel" and np.linalg.norm(travel) > min_travel:
        direction = travel
    else:
        direction = facing_direction(motion)
    angle = -heading_angle(direction, skel.up_axis)
    turn = up_rotation(angle, skel.up_axis)
    rotations = motion.rotations.copy()
    rotations[:, 0] = quat_multiply(turn, rotations[:, 0])
    return motion.copy(
        root_translation=quat_apply(turn, translation),
        rotations=rotations,
        metadata={**motion.metadata,
                  "root_normalization": {"translation": shift.tolist(), "heading": float(angle)}},
    )


# ---------------------------------------------------------------------------
# Resampling

@dataclass(frozen=True, eq=False)
class Timing:
    """A retimed motion's ``metadata["timing"]``: how long it lasts and which frame of its source each
    of its frames plays (:func:`motion_tensor.tensor.timing.retime`).

    Attributes
    ----------
    duration : float
        Seconds, the end of the time curve it was played on.
    frame_positions : ndarray, shape ``(F,)``
        Per frame, the (fractional) frame of the source it plays.
    """

    duration: float
    frame_positions: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "duration", float(self.duration))
        object.__setattr__(self, "frame_positions", np.asarray(self.frame_positions, dtype=float))

    def sampled_at(self, positions: np.ndarray) -> "Timing":
        """The timing of the motion sampled at its fractional frames ``positions``: their source frames."""
        return Timing(self.duration, np.interp(positions, np.arange(len(self.frame_positions)),
                                               self.frame_positions))


def _sample_at(motion: Motion, times: np.ndarray, fps: float) -> Motion:
    """The motion at fractional frame positions ``times`` (slerp / linear), as a clip at ``fps``.

    A retimed motion's :class:`Timing` (which frame of its source each frame plays,
    :func:`motion_tensor.tensor.timing.retime`) is composed: the new frames play theirs at ``times``.
    """
    last = motion.n_frames - 1
    times = np.clip(times, 0.0, last)
    metadata = dict(motion.metadata)
    if "timing" in metadata:
        metadata["timing"] = metadata["timing"].sampled_at(times)
    k = np.minimum(np.floor(times).astype(np.int64), max(last - 1, 0))
    nxt = np.minimum(k + 1, last)
    frac = times - k
    q = make_continuous(quat_normalize(motion.rotations), axis=0)
    # A frame that falls on a source frame is that frame (slerp by 0 multiplies by the identity): at a
    # whole-number ratio of rates, as 120 Hz to 30 Hz, every frame does (issue 21's build time).
    rotations = q[k]
    between = np.flatnonzero(frac != 0.0)
    if len(between):
        rotations[between] = quat_slerp(q[k[between]], q[nxt[between]], frac[between, None])
    lerp = lambda x: x[k] + (x[nxt] - x[k]) * frac.reshape((-1,) + (1,) * (x.ndim - 1))  # noqa: E731
    return motion.copy(
        fps=fps, rotations=rotations, root_translation=lerp(motion.root_translation),
        offsets=None if motion.offsets is None else lerp(motion.offsets), metadata=metadata,
    )


def resample(motion: Motion, fps: float | None = None, n_frames: int | None = None) -> Motion:
    """The clip at another frame rate or frame count, over the same time span.

    Rotations are interpolated by slerp between neighbouring frames (along the
    shorter arc), root translation and animated offsets linearly; a retimed
    motion's frame positions (``metadata["timing"]``) are interpolated too, so
    each new frame still says which source frame it plays.

    Parameters
    ----------
    motion : Motion
    fps : float, optional
        Target rate; the clip keeps its first frame and gets every frame
        that falls within its time span ``(F - 1) / motion.fps``.
    n_frames : int, optional
        Target frame count instead: the span is sampled evenly, first and
        last frame kept, and the rate adjusted to match.

    Returns
    -------
    Motion
    """
    if (fps is None) == (n_frames is None):
        raise MotionTensorError(f"resample {motion.name!r}: give exactly one of fps and n_frames")
    span = (motion.n_frames - 1) / motion.fps
    if fps is not None:
        if not (np.isfinite(fps) and fps > 0):
            raise MotionTensorError(f"resample {motion.name!r}: fps must be positive, got {fps}")
        count = int(np.floor(span * fps + 1e-9)) + 1
        times = np.arange(count) * (motion.fps / fps)
        return _sample_at(motion, times, float(fps))
    if int(n_frames) != n_frames or n_frames < 1:
        raise MotionTensorError(f"resample {motion.name!r}: n_frames must be a positive integer, "
                                f"got {n_frames}")
    n_frames = int(n_frames)
    if n_frames == 1 or motion.n_frames == 1:
        return _sample_at(motion, np.zeros(n_frames), motion.fps)
    times = np.linspace(0.0, motion.n_frames - 1, n_frames)
    return _sample_at(motion, times, (n_frames - 1) / span)


def at_rate(motion: Motion, fps: float) -> Motion:
    """``motion`` at ``fps``: itself when its rate is the same (:func:`~motion_tensor.rates.same_rate`),
    else resampled to it (:func:`resample`)."""
    return motion if same_rate(motion.fps, fps) else resample(motion, fps=fps)


# ---------------------------------------------------------------------------
# The chain

def preprocess(motion: Motion, reference: Motion | None = None,
               mask: Sequence[float] | None = DEFAULT_MASK,
               features: "str | Sequence[str] | Callable | np.ndarray" = "full",
               fps: float | None = 30.0) -> Motion:
    """The paper's preprocessing of one clip, in its order (§4.2).

    1. :func:`orientation_filter` with ``mask`` (skipped when ``mask`` is None);
    2. when a ``reference`` clip is given, time-warp onto it
       (:func:`motion_tensor.warping.align_motions`, multiscale DTW on
       ``features``; the reference is filtered the same way first);
    3. :func:`normalize_root`;
    4. :func:`resample` to ``fps`` (skipped when ``fps`` is None).

    Parameters
    ----------
    motion : Motion
    reference : Motion, optional
        The clip whose time axis the result should have.
    mask : sequence of float or None
    features : str, list, callable or array
        Warping features, as for :func:`~motion_tensor.warping.align_motions`.
    fps : float or None
        Output rate; the paper uses 30 Hz.

    Returns
    -------
    Motion
    """
    clip = orientation_filter(motion, mask) if mask is not None else motion
    if reference is not None:
        from .warping.align import align_motions
        target = orientation_filter(reference, mask) if mask is not None else reference
        clip = align_motions([target, clip], reference=0, features=features)[1]
    clip = normalize_root(clip)
    return resample(clip, fps=fps) if fps is not None else clip
