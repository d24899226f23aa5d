"""The legs' part of the foot fix: knee hinges found on the rig, the two-bone knee turn within its
hinge and never past straight, that turn low-passed and rate-limited to the motion's own pops, and
the smooth envelopes and soft reach the fix shapes its corrections with."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d, maximum_filter1d, uniform_filter1d

from ...rotations import quat_angle, quat_apply
from ...skeleton import Motion, Skeleton
from .detect import _SkeletonCache

#: Beyond this share of its length (or its own extension, if more) a leg reaches a held
#: foot ever more softly (see ``_soft_reach``).
SOFT_REACH = 0.9

#: Off its contacts a knee's correction is low-passed over this long (s, the Gaussian's sigma):
#: there a foot's goal turns fast (the body settling, a foot released while it takes off) and
#: the two-bone solution follows it frame by frame, popping the knee on top of its own motion.
KNEE_SMOOTHING = 1.0 / 30.0


def _smoothstep(u: np.ndarray) -> np.ndarray:
    return u * u * (3.0 - 2.0 * u)


def _envelope_above(values: np.ndarray, radius: int) -> np.ndarray:
    """A smooth curve never below ``values`` (along the last axis): the running maximum
    over ``radius`` frames either side, then its running mean over as many."""
    if radius < 1:
        return values
    size = 2 * radius + 1
    return uniform_filter1d(maximum_filter1d(values, size, axis=-1, mode="nearest"), size,
                            axis=-1, mode="nearest")


def _envelope_below(values: np.ndarray, radius: int) -> np.ndarray:
    return -_envelope_above(-values, radius)


def _common_part(values: np.ndarray) -> np.ndarray:
    """Per frame, the shift both feet share (``(2, F)`` -> ``(F,)``): the smaller one where
    both go the same way, else 0."""
    same = np.sign(values[0]) == np.sign(values[1])
    smaller = np.where(np.abs(values[0]) < np.abs(values[1]), values[0], values[1])
    return np.where(same, smaller, 0.0)


# Per skeleton, its legs' hinges per choice of legs (the reference pose may pick the left one).
_HINGES = _SkeletonCache()


def _hinge_knees(skel: Skeleton, legs: np.ndarray) -> dict[int, tuple]:
    """Per knee with exactly one rotation channel: its axis in its parent's frame and the
    sign turning a rotation about it into flexion (the shin moves backwards in the rest
    pose, forwards being ``left x up``, as :func:`motion_tensor.quality.motion_quality`
    measures it)."""
    known = _HINGES.get(skel)
    if known is None:
        known = {}
        _HINGES.put(skel, known)
    key = np.asarray(legs).tobytes()
    if key not in known:
        known[key] = _found_hinges(skel, legs)
    return known[key]


def _found_hinges(skel: Skeleton, legs: np.ndarray) -> dict[int, tuple]:
    rest = skel.rest_positions()
    up = np.eye(3)["xyz".index(skel.up_axis)]
    forward = np.cross(rest[legs[0, 0]] - rest[legs[1, 0]], up)
    hinges = {}
    for knee, ankle in legs[:, 1:]:
        channels = skel.rotation_channels(int(knee))
        if len(channels) != 1:
            continue
        axis = quat_apply(skel.axis_rotations[knee], np.eye(3)["XYZ".index(channels[0][0])])
        along = np.cross(axis, rest[ankle] - rest[knee]) @ forward
        hinges[int(knee)] = (axis, -1.0 if along > 0 else 1.0)
    return hinges


def _knee_turn(u, v, goal, axis, flexion_now, flexion_sign):
    """``(F,)`` angles (radians) to turn the shank ``v`` about ``axis`` (unit, world) at
    the knee so that the ankle ends ``|goal|`` from the hip (``u``: hip to knee), the
    smaller turn that leaves the flexion (``flexion_now`` radians about ``axis`` times
    ``flexion_sign``) at 0 or more; the straightest leg allowed where neither does."""
    along = np.sum(v * axis, -1, keepdims=True) * axis
    across = v - along
    p = np.sum(u * across, -1)
    q = np.sum(u * np.cross(axis, v), -1)
    c0 = np.sum(u * along, -1)
    wanted = 0.5 * (np.sum(goal * goal, -1) - np.sum(u * u, -1) - np.sum(v * v, -1))
    radius = np.maximum(np.hypot(p, q), 1e-12)
    straight = np.arctan2(q, p)             # the turn giving the straightest leg
    beta = np.arccos(np.clip((wanted - c0) / radius, -1.0, 1.0))
    candidates = np.stack([straight + beta, straight - beta])
    candidates = (candidates + np.pi) % (2 * np.pi) - np.pi
    flexion = flexion_sign * ((flexion_now + candidates + np.pi) % (2 * np.pi) - np.pi)
    valid = flexion >= 0.0
    pick = np.where(valid[0] & (~valid[1] | (np.abs(candidates[0]) <= np.abs(candidates[1]))),
                    0, 1)
    turn = np.take_along_axis(candidates, pick[None], axis=0)[0]
    # Where neither bends the right way, the straightest leg the hinge allows.
    return np.where(valid.any(axis=0), turn, -flexion_now)


def _low_passed_turn(turn, planted, flexion_now, flexion_sign, fps):
    """The knee turns of :func:`_knee_turn` low-passed over :data:`KNEE_SMOOTHING` where the
    foot is free, going over to the exact turns within a frame of its contacts (smoothed
    there, a held foot would slide: the swing that follows points the leg at its goal, but
    the hip-to-ankle distance is off by what the turn changed in a frame or two); never past
    straight."""
    smooth = gaussian_filter1d(turn, KNEE_SMOOTHING * fps, mode="nearest")
    smooth = np.where(flexion_sign * (flexion_now + smooth) >= 0.0, smooth, -flexion_now)
    free = 1.0 - uniform_filter1d(planted.astype(float), 3, mode="nearest")
    return free * smooth + (1.0 - free) * turn


def _own_pop(motion: Motion) -> float:
    """The motion's own p99 pop (radians per frame): per frame the largest local rotation
    change over the joints, as :func:`motion_tensor.quality.motion_quality` measures it."""
    if motion.n_frames < 2:
        return 0.0
    q = motion.rotations
    return float(np.percentile(quat_angle(q[1:], q[:-1]).max(axis=1), 99))


def _rate_limited_turn(turn: np.ndarray, flexion_now: np.ndarray, flexion_sign: float,
                       budget: float) -> np.ndarray:
    """The knee turns nearest ``turn`` (radians, ``(F,)``) with which the knee, turning by
    them on top of its own flexion ``flexion_now``, goes no faster than ``budget`` radians
    per frame where its own motion does not (else no faster than that): a foot held from a
    landing that still travels, or a world shift a folding leg turns into a swinging knee
    correction, popped the knee 2-4 deg/frame above the unfixed motion's (issue 22 §1).

    Per frame the knee's flexion may change by its own step ``own`` plus at most ``cap =
    max(budget, |own|)`` either way.  Of the curves keeping to that, the least one never
    below ``turn`` and the greatest one never above it meet wherever ``turn`` keeps to it
    already; their mean keeps to it too, within half their gap of ``turn``.
    """
    if len(turn) < 2:
        return turn
    own = flexion_sign * np.diff(flexion_now)
    own = (own + np.pi) % (2 * np.pi) - np.pi
    cap = np.maximum(budget, np.abs(own))
    # How far the flexion's correction may rise and fall from the first frame on; the turn
    # is the correction times the sign, so a negative sign swaps the two.
    rise = np.concatenate([[0.0], np.cumsum(cap - own)])
    fall = np.concatenate([[0.0], np.cumsum(cap + own)])
    if flexion_sign < 0:
        rise, fall = fall, rise
    return _nearest_within(turn[:, None], rise[:, None], fall[:, None])[:, 0]


def _nearest_within(values: np.ndarray, rise: np.ndarray, fall: np.ndarray) -> np.ndarray:
    """Per column of ``values`` ``(F, K)``, a curve near it that rises from frame to frame by
    at most the steps of ``rise`` and falls by at most those of ``fall`` (``(F, K)``, running
    sums from 0): of the curves keeping to that, the least one never below ``values`` and the
    greatest one never above it meet wherever ``values`` keeps to it already; their mean keeps
    to it too, within half their gap of ``values``."""
    # The value at t may exceed the value at s by rise[t] - rise[s] when t comes after s, and by
    # fall[s] - fall[t] when it does not; the bounds over all s are running extrema (O(F), where
    # the pairwise table was F x F: 3 GB for a 20 000-frame take).
    before = values - rise                      # s < t: values[s] - rise[s] + rise[t]
    from_here = values + fall                   # s >= t: values[s] + fall[s] - fall[t]
    inf = np.full((1,) + values.shape[1:], np.inf)
    upper = np.minimum(rise + np.concatenate([inf, np.minimum.accumulate(before, axis=0)[:-1]]),
                       np.minimum.accumulate(from_here[::-1], axis=0)[::-1] - fall)
    lower = np.maximum(rise + np.concatenate([np.maximum.accumulate(before[::-1], axis=0)[::-1][1:], -inf]),
                       np.maximum.accumulate(from_here, axis=0) - fall)
    return 0.5 * (upper + lower)


def _soft_reach(goal: np.ndarray, own: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """Hip-to-ankle vectors ``goal`` shortened where they would stretch the leg past its own
    extension ``|own|`` and near its length ``reach``: the extension beyond ``max(|own|,
    SOFT_REACH * reach)`` approaches ``reach`` exponentially, so that the knee never snaps
    straight (a two-bone knee turns ever faster as the leg straightens)."""
    distance = np.linalg.norm(goal, axis=-1)
    base = np.maximum(np.linalg.norm(own, axis=-1), SOFT_REACH * reach)
    room = np.maximum(reach - base, 1e-12)
    excess = np.maximum(distance - base, 0.0)
    soft = np.where(distance > base, base + room * -np.expm1(-excess / room), distance)
    soft = np.minimum(soft, reach)
    return goal * (soft / np.maximum(distance, 1e-12))[..., None]
