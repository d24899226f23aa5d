"""Operations on one joint's rotation track that the repair composes: a glitch's offset taken out,
fast steps bridged, a hinge's range and a window's largest step (see the package)."""

from __future__ import annotations

import numpy as np

from ..joint_dofs import hinge_angle
from ..rotations import quat_conjugate, quat_multiply, quat_slerp
from ..skeleton import Skeleton
from .detect import _Span, _angle, _entry_offset, _exit_offset

#: Degrees a repaired hinge may go beyond the range the rest of its clip shows.
RANGE_MARGIN = 10.0
#: The most steps one smoothing slerp spans (1/6 s at 120 Hz): longer runs of fast steps are motion.
MAX_BRIDGE = 20


def _corrected_track(track: np.ndarray, span: _Span) -> np.ndarray:
    """The glitch joint's rotations over ``span.start .. span.stop - 1`` with the offset taken out."""
    n_frames = len(track)
    frames = np.arange(span.start, span.stop)
    corrected = track.copy()
    if span.spike:
        before, after = span.start - 1, span.stop
        t = (frames - before) / (after - before)
        return quat_slerp(track[before][None], track[after][None], t)
    offset_in = None if span.entry is None else _entry_offset(track, *span.entry)
    offset_out = None if span.exit is None else _exit_offset(track, *span.exit)
    offset_in = offset_out if offset_in is None else offset_in
    offset_out = offset_in if offset_out is None else offset_out
    # Frames fully off: after the entry's transition, up to the exit's first step.
    full_from = span.entry[0] + span.entry[1] if span.entry is not None else 0
    full_to = span.exit[0] if span.exit is not None else n_frames - 1
    full = np.arange(full_from, full_to + 1)
    t = (full - full_from) / max(full_to - full_from, 1)
    offsets = quat_slerp(np.broadcast_to(offset_in, (len(full), 4)), np.broadcast_to(offset_out, (len(full), 4)), t)
    corrected[full] = quat_multiply(track[full], quat_conjugate(offsets))
    for run in (span.entry, span.exit):   # the frames in transition: slerp across
        if run is not None and run[1] > 1:
            first, count = run
            inner = np.arange(first + 1, first + count)
            corrected[inner] = quat_slerp(corrected[first][None], corrected[first + count][None],
                                          (inner - first) / count)
    return corrected[frames]


def _bridged(track: np.ndarray, eligible: np.ndarray, movable: np.ndarray, bound: float, interpolate
             ) -> np.ndarray:
    """``track (F, 4)`` with each step over ``bound`` degrees (a number, or one per step ``(F - 1,)``)
    at an ``eligible`` step ``(F - 1,)``
    replaced by an interpolation across it (``interpolate(a, b, t)``), over the ``movable``
    frames ``(F,)`` only.

    The interpolation starts across the fast step and widens a frame on each side (as far as the
    movable frames go, at most :data:`MAX_BRIDGE` steps) until its own steps and the ones just
    outside it are all within the bound; a fast step that no such bridge takes out is left.
    """
    track = track.copy()
    bound = np.broadcast_to(bound, (len(track) - 1,))
    failed: set[int] = set()
    while True:
        steps = _angle(track[1:], track[:-1])
        fast = [int(k) for k in np.flatnonzero(eligible & (steps > bound)) if int(k) not in failed]
        if not fast:
            return track
        lo, hi = fast[0], fast[0] + 1
        while hi - lo <= MAX_BRIDGE:
            edges_ok = (lo == 0 or steps[lo - 1] <= bound[lo - 1]) and (hi == len(steps) or steps[hi] <= bound[hi])
            # Each step takes its share of the way in proportion to its bound (uniform for one bound).
            reach = np.concatenate([[0.0], np.cumsum(bound[lo:hi])])
            if edges_ok and float(_angle(track[lo], track[hi])) <= reach[-1]:
                bridge = interpolate(track[lo], track[hi], reach / reach[-1])
                if np.all(_angle(bridge[1:], bridge[:-1]) <= bound[lo:hi]):
                    track[lo:hi + 1] = bridge
                    break
            wider = [lo - 1 if lo > 0 and movable[lo] else lo, hi + 1 if hi < len(track) - 1 and movable[hi] else hi]
            if wider == [lo, hi]:
                failed.add(fast[0])
                break
            lo, hi = wider
        else:
            failed.add(fast[0])


def _outside_range(skeleton: Skeleton, joint: int, inside: np.ndarray, outside: np.ndarray,
                   as_was: np.ndarray) -> bool:
    """Whether a 1-DOF joint's rotations ``inside`` a glitch leave the range of its angle that the
    rest of the clip (``outside``) shows by more than :data:`RANGE_MARGIN` beyond what they did
    before the repair (``as_was``): a knee or an elbow bent the wrong way."""
    if not len(inside) or not len(outside):
        return False
    angles = [hinge_angle(skeleton, joint, q) for q in (inside, outside, as_was)]
    low, high = angles[1].min(), angles[1].max()

    def excess(a):
        return float(np.maximum(low - a, a - high).max(initial=0.0))
    return excess(angles[0]) > excess(angles[2]) + RANGE_MARGIN


def _max_step(track: np.ndarray, lo: int, hi: int) -> float:
    """The largest step of ``track`` between frames ``lo`` and ``hi`` (inclusive, clipped)."""
    lo, hi = max(lo, 0), min(hi, len(track) - 1)
    if hi <= lo:
        return 0.0
    return float(_angle(track[lo + 1:hi + 1], track[lo:hi]).max())


def _continuous_between(q: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """``make_continuous(q, axis=0)`` of rotations ``q (F, J, 4)`` that are continuous in time but
    for frames ``lo`` to ``hi`` (inclusive), bit for bit: only the steps into and out of those frames
    can flip a sign, and every frame after them takes the sign of the last (issue 21's build time:
    a repair changes a few frames of a clip)."""
    first, last = max(lo, 1), min(hi + 1, len(q) - 1)   # the steps that may flip: frame f - 1 to f
    q = q.copy()
    if last < first:
        return q
    signs = np.cumprod(np.where(np.einsum("fjc,fjc->fj", q[first:last + 1], q[first - 1:last]) < 0, -1.0, 1.0),
                       axis=0)
    q[first:last + 1] *= signs[:, :, None]
    flipped = signs[-1] < 0
    if flipped.any():
        q[last + 1:, flipped] *= -1.0
    return q
