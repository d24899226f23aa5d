"""Twist handovers: a joint twisting fast about its bone while a joint below it twists back (issue 21 §2).

With an elbow near straight, the upper arm's twist and the forearm's are hard
to tell apart from the markers, and capture solvers (and gap-filling, which
slerps each joint on its own) sometimes move the twist from one to the other
within a few frames: HDM05's ``HDM_mm_grabHighR_018`` turns ``rhumerus`` 130°
about the upper arm in four identical 32.4° steps at 120 Hz while ``rwrist``
turns back by as much, the elbow at 7–14°, so the hand hardly turns.  No body
moves like that, and resampled to 30 Hz it is a joint spinning 92° per frame.

The rule, per pair of a joint and one up to :data:`HANDOVER_DEPTH` joints
below it that can both twist about their bones (:func:`twist_axes`): for
consecutive capture frames the upper one twists faster than
:data:`~.detect.MAX_TURN_RATE` / 2 (what counts as fast) while the lower one
twists the other way by at least half as much and the limb between them (the
lower joint's frame against the upper one's parent) turns by less than a
third of that; the run is a handover when at least two of its steps twist
faster than :data:`HANDOVER_RATE` (30° per 1/120 s: no joint of a clean clip
turns as fast, issue 21 §2) and it hands over at least :data:`HANDOVER_SIZE`
degrees, the limb turning by less than a third of that over the run.

Repair (:func:`spread_handover`): the upper joint's twist over the frames
within :data:`~.repair.TRANSITION_REACH` of the run is made to turn at an
even pace (the shorter way round) between the poses the capture holds there,
and the lower joint takes back what that adds, so that their twists sum as
captured and the hand keeps the orientation the capture gave it; of the
windows the reach allows, the slowest whose points all step within their
bounds (issue 21 §2's twice the clip's 99th percentile).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..joint_dofs import bending_hinges, dof_axes, subtree
from ..rotations import axis_angle_quat, quat_angle, quat_conjugate, quat_multiply, twist_angle
from ..skeleton import Skeleton
from .detect import MAX_SPREAD, Glitch, _ancestors, _runs, bone_axes

__all__ = ["HANDOVER_KIND", "HANDOVER_RATE", "HANDOVER_SIZE", "find_handovers", "spread_handover", "twist_axes"]

HANDOVER_KIND = "twist handover"
#: Degrees per second of twist at least two steps of a handover exceed: 30° per 1/120 s, the
#: step no joint of a clean clip reaches (issue 21 §2: clean clips' jumps are all below 30°).
HANDOVER_RATE = 30.0 * 120.0
#: The least twist (degrees) a handover moves from one joint to the other: a quarter turn.
HANDOVER_SIZE = 90.0
#: The limb may turn by less than this share of the twist handed over (per step and over the run).
HANDOVER_STILL = 1.0 / 3.0
#: How far below the upper joint the one taking the twist may be (upper arm -> elbow -> wrist: 2).
HANDOVER_DEPTH = 3


@dataclass(frozen=True)
class Handover:
    """``joint`` hands ``size`` degrees of twist to ``partner`` in the steps ``first .. first + count - 1``
    (frame ``k`` to ``k + 1``); the frames in between (``start .. stop - 1``) are in transit."""

    joint: int
    partner: int
    first: int
    count: int
    size: float

    @property
    def start(self) -> int:
        return self.first + 1

    @property
    def stop(self) -> int:
        return self.first + self.count

    def record(self, skeleton: Skeleton) -> Glitch:
        return Glitch(skeleton.names[self.joint], self.start, self.stop, round(float(self.size), 1), HANDOVER_KIND,
                      True, skeleton.names[self.partner])


def twist_axes(skeleton: Skeleton) -> np.ndarray:
    """Per joint, the unit axis ``(J, 3)`` in its own frame that it twists about; zeros for a joint that
    cannot twist about its bone.

    A joint with three rotation channels (or unknown channels) twists about its bone
    (:func:`~.detect.bone_axes`); a 1-DOF joint whose axis runs along its bone (HDM05's wrists) about
    that axis, so that a change of its twist keeps it on its channel; knees, elbows, fingers and
    2-DOF joints do not twist.
    """
    found = skeleton.__dict__.get("_twist_axes")
    if found is not None:
        return found
    bones = bone_axes(skeleton)
    known = any(skeleton.channels)
    hinges = set(bending_hinges(skeleton, range(skeleton.n_joints)))
    axes = np.zeros_like(bones)
    for joint in range(skeleton.n_joints):
        channels = len(skeleton.rotation_channels(joint)) if known else 3
        if not bones[joint].any():
            continue
        if channels == 3:
            axes[joint] = bones[joint]
        elif channels == 1 and joint not in hinges:
            axis = dof_axes(skeleton, joint)[0]
            axes[joint] = axis * np.sign(axis @ bones[joint])
    axes.setflags(write=False)
    skeleton.__dict__["_twist_axes"] = axes
    return axes


def _twist_steps(q: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Signed degrees ``(F - 1,)`` a joint's rotations ``q (F, 4)`` twist about ``axis`` from frame to frame."""
    return np.degrees(twist_angle(quat_multiply(quat_conjugate(q[:-1]), q[1:]), axis))


def _chain(skeleton: Skeleton, upper: int, lower: int) -> list[int]:
    """The joints from ``upper`` down to ``lower``, upper first."""
    chain = [lower]
    while chain[-1] != upper:
        chain.append(int(skeleton.parents[chain[-1]]))
    return chain[::-1]


def handover_rate(fps: float, limit: float) -> float:
    """Degrees per frame a handover's upper joint twists faster than (:data:`HANDOVER_RATE`), at most
    two thirds of the step ``limit``: a clip no joint of which steps faster has no glitch."""
    return min(HANDOVER_RATE / float(fps), 2.0 * limit / 3.0)


def find_handovers(q: np.ndarray, skeleton: Skeleton, fps: float, steps: np.ndarray, limit: float,
                   spans=()) -> list[Handover]:
    """The twist handovers of continuous rotations ``q (F, J, 4)`` with steps ``(F - 1, J)`` (degrees)
    and step limit ``limit`` (see the module docstring), in time order.

    A run within :data:`~.detect.MAX_SPREAD` frames of one of ``spans`` (glitches found as flips or
    jumps) of either joint or of a joint above them is that glitch's, not a handover of its own.
    """
    rate = handover_rate(fps, limit)
    if len(q) < 3 or steps.max(initial=0.0) <= rate:
        return []
    axes = twist_axes(skeleton)
    found = []
    for upper in np.flatnonzero(axes.any(axis=1) & (steps.max(axis=0) > rate)).tolist():
        d_upper = _twist_steps(q[:, upper], axes[upper])
        fast = np.abs(d_upper) > limit / 2
        if (np.abs(d_upper) > rate).sum() < 2:
            continue
        for lower in subtree(skeleton, upper)[1:]:
            chain = _chain(skeleton, upper, lower)
            if len(chain) - 1 > HANDOVER_DEPTH or not axes[lower].any():
                continue
            d_lower = _twist_steps(q[:, lower], axes[lower])
            limb = q[:, upper]
            for joint in chain[1:]:
                limb = quat_multiply(limb, q[:, joint])
            limb_steps = quat_angle(limb[1:], limb[:-1], degrees=True)
            handing = fast & (d_upper * d_lower < 0) & (np.abs(d_lower) >= np.abs(d_upper) / 2) \
                & (limb_steps < HANDOVER_STILL * np.abs(d_upper))
            for first, count in _runs(handing):
                run = slice(first, first + count)
                size = abs(float(d_upper[run].sum()))
                limb_turn = float(quat_angle(limb[first], limb[first + count], degrees=True))
                if (np.abs(d_upper[run]) > rate).sum() >= 2 and size >= HANDOVER_SIZE \
                        and limb_turn < HANDOVER_STILL * size:
                    found.append(Handover(upper, lower, first, count, size))
    glitched = [(s.joint, s.start - MAX_SPREAD, s.stop + MAX_SPREAD) for s in spans]
    kept: list[Handover] = []
    for h in sorted(found, key=lambda h: -h.size):   # one handover per run of the joints it involves
        joints = set(_chain(skeleton, h.joint, h.partner))
        above = joints | _ancestors(skeleton, h.joint)
        if any(j in above and lo <= h.stop and h.start <= hi for j, lo, hi in glitched):
            continue
        if any(joints & set(_chain(skeleton, k.joint, k.partner)) and k.first <= h.first + h.count
               and h.first <= k.first + k.count for k in kept):
            continue
        kept.append(h)
    return sorted(kept, key=lambda h: (h.start, h.joint))


def _spreads(q: np.ndarray, h: Handover, axes: np.ndarray, starts: np.ndarray, ends: np.ndarray):
    """Every spreading of ``h`` from a frame of ``starts`` to one of ``ends``: the upper joint twisting
    evenly between them (the shorter way round), the partner taking back what that adds to the upper
    joint's twist.

    Returns the frames ``(W,)`` spanned (a frame more on each side), each trial's first and last frame
    ``(n,)`` and the two joints' rotations over the frames ``(n, W, 2, 4)``.
    """
    upper, lower = h.joint, h.partner
    frames = np.arange(max(starts[0] - 1, 0), min(ends[-1] + 1, len(q) - 1) + 1)
    twist = np.concatenate([[0.0], np.cumsum(_twist_steps(q[frames, upper], axes[upper]))])
    lo, hi = (grid.ravel() for grid in np.meshgrid(starts, ends, indexing="ij"))
    at_lo, at_hi = twist[lo - frames[0]], twist[hi - frames[0]]
    total = (at_hi - at_lo + 180.0) % 360.0 - 180.0
    share = (frames - lo[:, None]) / (hi - lo)[:, None]
    inside = (frames >= lo[:, None]) & (frames <= hi[:, None])
    added = np.radians(np.where(inside, at_lo[:, None] + total[:, None] * share - twist, 0.0))
    tracks = np.stack([quat_multiply(q[frames, upper], axis_angle_quat(axes[upper], added)),
                       quat_multiply(q[frames, lower], axis_angle_quat(axes[lower], -added))], axis=2)
    return frames, lo, hi, tracks


def spread_handover(q: np.ndarray, h: Handover, axes: np.ndarray, reach: int, point_steps,
                    point_bounds: np.ndarray) -> np.ndarray:
    """``q (F, J, 4)`` with ``h`` spread over the frames around it (see the module docstring).

    ``axes``: the skeleton's :func:`twist_axes`.  Frames more than ``reach`` from the run's frames in
    transit keep their rotations.  ``point_steps(q, lo, hi)`` gives the steps ``(hi - lo, P)`` of the
    clip's points between frames ``lo`` and ``hi``, ``point_bounds (P,)`` what each may step.
    """
    starts = np.arange(max(h.start - reach - 1, 0), h.first + 1)
    ends = np.arange(h.first + h.count, min(h.stop + reach, len(q) - 1) + 1)
    frames, lo, hi, tracks = _spreads(q, h, axes, starts, ends)
    steps = quat_angle(tracks[:, 1:], tracks[:, :-1], degrees=True).max(axis=2)
    # each trial's steps from the frame before its first to the frame after its last
    near = (frames[:-1] >= lo[:, None] - 1) & (frames[:-1] <= hi[:, None])
    turns = np.where(near, steps, 0.0).max(axis=1)
    # The slowest first; the points are found only until a trial keeps them all within their bounds.
    best = None
    for k in np.argsort(turns, kind="stable"):
        trial = q.copy()
        trial[frames[:, None], [h.joint, h.partner]] = tracks[k]
        jumps = int((point_steps(trial, max(lo[k] - 1, 0), min(hi[k] + 1, len(q) - 1)) > point_bounds).sum())
        if best is None or jumps < best[0]:
            best = (jumps, trial)
        if not jumps:
            break
    return best[1]
