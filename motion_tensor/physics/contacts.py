"""Foot contacts, foot skate, and a contact-preserving fix by two-bone IK.

A foot touches the floor where its foot points (the points
:attr:`~.anthropometry.SegmentMap.foot_points` lists: ankle, toes, toe tip) are
near the floor and the one it pivots on is slow (the slowest of those near the
floor, so that a foot rolling from heel to toe counts as standing).
:func:`foot_contacts` finds those frames with hysteresis: a contact starts
where the lowest point is within :data:`CONTACT_HEIGHT` of the floor and the
pivot slower than :data:`CONTACT_SPEED`, and lasts while they stay within the
looser :data:`RELEASE_HEIGHT` and :data:`RELEASE_SPEED`.  The floor is the
clip's typical lowest foot point (the 5th percentile over frames), as for
:func:`~.features.flight_phases`.

:func:`foot_skate` is the mean horizontal speed, during given contacts, of the
point each foot stands on (the foot point lowest in most of the contact's
frames): a measure against contacts.  What an animator sees is measured
without them by :func:`motion_tensor.quality.motion_quality` (the toe speed
near the floor, the lowest toe, knees off their hinge).

:func:`fix_foot_skate` finds the contacts on the motion itself (the caller's,
e.g. a synthesis's source cells, add frames where the foot is low and slow
enough to stand), holds each planted foot at its place with its lowest point
on the floor, lifts feet that would end below the floor and stepping feet
clear of it, and solves the legs by two-bone IK whose knee turns about its
hinge when it has one rotation channel (never past straight).  The root keeps
its path across the floor: held feet never pull the body back; where a leg
cannot reach, the body sinks a little, then the foot is released smoothly.
Every correction fades in and out over :data:`BLEND_SECONDS`.  Only the hip,
knee and ankle rotations and the root translation change; the feet keep their
world orientation and the upper body its joint rotations.

:func:`find_floor` finds the floor a capture stands on (a plane through its
resting feet: a capture floor may sit above height 0 or tilt); ``retarget(...,
fix_feet=True)`` plants the target's feet on the source's floor carried over.
:func:`motion_tensor.quality.toe_contacts` are the contacts an onlooker sees.

A synthesized motion skates because averaging clips averages their foot
paths; its contacts come from the clips it mixes: :func:`cell_contacts` finds
the contacts of every cell of a tensor once, :func:`blended_contacts` weighs
them with the synthesis weights.

Examples
--------
>>> clip = motion_tensor.load("HDM_bd_grabHighR_001_120.amc")          # doctest: +SKIP
>>> contacts = foot_contacts(clip)                                   # doctest: +SKIP
>>> round(foot_skate(fix_foot_skate(clip), contacts), 3)             # doctest: +SKIP
0.0
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
from scipy.ndimage import maximum_filter1d, uniform_filter1d

from ..errors import MotionTensorError
from ..rotations import quat_apply, quat_conjugate, quat_multiply, swing_between
from ..skeleton import Motion, Skeleton
from .anthropometry import segment_map
from .landmarks import find_landmarks

__all__ = ["CONTACT_HEIGHT", "CONTACT_SPEED", "RELEASE_HEIGHT", "RELEASE_SPEED",
           "BLEND_SECONDS", "CATCH_UP_SPEED", "MAX_DROP", "MIN_SWING", "CLEARANCE", "SOFT_REACH",
           "MIN_SLOPE_SPAN", "KNEE_BEND", "Floor", "find_floor", "foot_contacts", "foot_skate",
           "fix_foot_skate", "cell_contacts", "blended_contacts"]

#: A contact starts below this height above the floor (m) ...
CONTACT_HEIGHT = 0.04
#: ... and this horizontal speed (m/s) of the lowest foot point.
CONTACT_SPEED = 0.3
#: It lasts while the point stays below this height (m) ...
RELEASE_HEIGHT = 0.06
#: ... and this speed (m/s).
RELEASE_SPEED = 0.6
#: Contacts shorter than this (s) are dropped.
MIN_CONTACT = 0.05
#: The correction fades in and out over this long (s) on either side of a contact ...
BLEND_SECONDS = 0.1
#: ... or longer where a foot would catch up with its own path faster than this (m/s).
CATCH_UP_SPEED = 0.5
#: Where a leg cannot reach its held foot, the body sinks by at most this share of the leg's
#: length; beyond it the foot is released.
MAX_DROP = 0.1
#: A foot low between two contacts for less than this (s) stays planted: too short for a step.
MIN_SWING = 0.2
#: A foot in the air clears the floor by at least this much (m), so a free foot never
#: drags along it.
CLEARANCE = CONTACT_HEIGHT
#: Beyond this share of its length (or its own extension, if more) a leg reaches a held
#: foot ever more softly (see ``_soft_reach``).
SOFT_REACH = 0.9

#: A knee bent less than this (radians) bends, when the fix bends it, towards its toes.
KNEE_BEND = np.radians(10.0)
#: A floor is tilted along a horizontal direction only where the feet rest at places this far
#: apart along it (m); a capture floor's tilt is a few cm per metre.
MIN_SLOPE_SPAN = 1.0

_SIDES = ("left", "right")


@dataclass(frozen=True)
class Floor:
    """A floor plane: the points ``p`` with ``normal @ p == offset`` (``normal`` unit, up).

    A capture's floor need not be the plane ``height == 0``: CMU subject 02's
    walks rise 1.8 cm per metre along the walk, and its planted toes sit 0-5 cm
    up.  :func:`find_floor` fits one to a motion's resting feet.
    """

    normal: np.ndarray
    offset: float

    @classmethod
    def level(cls, height: float, up: int) -> "Floor":
        return cls(np.eye(3)[up], float(height))

    def heights(self, points: np.ndarray, up: int) -> np.ndarray:
        """Height along axis ``up`` of ``points`` (``(..., 3)``) above the plane."""
        return (points @ self.normal - self.offset) / self.normal[up]

    def moved(self, scale: float = 1.0, rotation: np.ndarray | None = None) -> "Floor":
        """The plane after the world is scaled by ``scale`` and then turned by the
        quaternion ``rotation`` (w first), as :func:`~motion_tensor.retarget.retarget`
        carries a motion's positions onto another rig."""
        normal = self.normal if rotation is None else quat_apply(rotation, self.normal)
        return Floor(normal, float(self.offset * scale))


def find_floor(motion: Motion) -> Floor:
    """The floor ``motion`` stands on: a plane through its feet's lowest points where they
    rest (slower than :data:`CONTACT_SPEED`, the lowest half of those frames), tilted only
    along horizontal directions in which they rest :data:`MIN_SLOPE_SPAN` apart, else level;
    level at the typical lowest foot point (5th percentile) when the feet never rest."""
    feet = _feet(motion)
    up = feet.up
    lowest = np.take_along_axis(feet.points, np.argmin(feet.points[..., up], axis=-1)[..., None, None],
                                axis=2)[:, :, 0]                              # (2, F, 3)
    heights = lowest[..., up]
    if not heights.size:
        return Floor.level(0.0, up)
    speed = _touching_speed(feet, feet.points[..., up] - heights.min(), motion.fps)
    resting = speed < CONTACT_SPEED
    if resting.sum() < 3:
        return Floor.level(float(np.percentile(heights.min(axis=0), 5)), up)
    points = lowest[resting]
    # Both feet rest at a place at once: keep the lower half, the foot on the floor.
    points = points[points[:, up] <= np.median(points[:, up])]
    across = [k for k in range(3) if k != up]
    flat = points[:, across] - points[:, across].mean(axis=0)
    _, _, directions = np.linalg.svd(flat, full_matrices=False)
    along = flat @ directions.T                                               # principal axes
    spans = np.percentile(along, 95, axis=0) - np.percentile(along, 5, axis=0)
    tilted = spans >= MIN_SLOPE_SPAN
    design = np.column_stack([along[:, tilted], np.ones(len(points))])
    coefficients, *_ = np.linalg.lstsq(design, points[:, up], rcond=None)
    slope = np.zeros(2)
    slope[tilted] = coefficients[:-1]
    # height = slope @ (directions @ (p_across - mean)) + c  ->  normal @ p = offset
    gradient = np.zeros(3)
    gradient[across] = directions.T @ slope
    normal = np.eye(3)[up] - gradient
    height_at_zero = coefficients[-1] - gradient[across] @ points[:, across].mean(axis=0)
    size = np.linalg.norm(normal)
    return Floor(normal / size, float(height_at_zero / size))


@dataclass(frozen=True, eq=False)
class _FootRig:
    """Where the feet are on one skeleton: the foot points and the leg joints.

    Their positions need only the legs and their ancestors: ``lower_body`` is the
    skeleton cut to those joints, ``kept`` their indices in the whole skeleton.
    """

    lower_body: Skeleton
    kept: np.ndarray         # (K,) joints of the skeleton in lower_body
    weights: np.ndarray      # (P, K + E) foot points from lower_body's joints and end sites
    end_sites: list[int]     # the E joints of lower_body whose end sites the points use
    counts: tuple[int, int]  # foot points per side
    legs: np.ndarray         # (2, 3) hip, knee, ankle joints per side, in the whole skeleton
    lower_legs: np.ndarray   # the same joints in lower_body
    up: int


@dataclass(frozen=True, eq=False)
class _Feet:
    """Where the feet are in a motion: per side, the foot points' tracks and the leg joints."""

    points: np.ndarray       # (2, F, P, 3) foot points per side (ankle, toes, toe tip)
    legs: np.ndarray         # (2, 3) hip, knee, ankle joints per side
    up: int
    leg_points: np.ndarray   # (F, 2, 3, 3) hip, knee and ankle positions per side


# Found once per skeleton (live synthesis fixes the same rig's feet on every slider change),
# unless the reference pose decided which leg is the left one; entries go with their skeletons.
_FOOT_RIGS: "weakref.WeakKeyDictionary[Skeleton, _FootRig]" = weakref.WeakKeyDictionary()


def _foot_rig(motion: Motion) -> _FootRig:
    skel = motion.skeleton
    cached = _FOOT_RIGS.get(skel)
    if cached is not None:
        return cached
    reference = motion[:1] if motion.n_frames else skel
    smap = segment_map(reference)
    found = find_landmarks(reference)
    joints = found.joints()
    missing = [f"{s}_{l}" for s in _SIDES for l in ("hip", "knee", "ankle")
               if f"{s}_{l}" not in joints]
    if missing:
        raise MotionTensorError(f"motion {motion.name!r}: cannot find the legs (missing "
                                f"{', '.join(missing)})")
    points = [p for side in smap.foot_points for p in side]
    weights, end_sites = smap.point_weights(points), smap.end_site_joints()
    legs = np.array([[joints[f"{s}_{l}"] for l in ("hip", "knee", "ankle")] for s in _SIDES])
    used = np.flatnonzero(np.any(weights != 0.0, axis=0))
    used_sites = [end_sites[c - skel.n_joints] for c in used if c >= skel.n_joints]
    kept = _with_ancestors(skel, [*legs.ravel(), *used[used < skel.n_joints], *used_sites])
    lower_body, row = _cut(skel, kept)
    lower_weights = np.zeros((len(points), len(kept) + len(used_sites)))
    for c in used:
        column = row[c] if c < skel.n_joints else len(kept) + used_sites.index(end_sites[c - skel.n_joints])
        lower_weights[:, column] = weights[:, c]
    rig = _FootRig(lower_body, kept, lower_weights, [int(row[j]) for j in used_sites],
                   tuple(len(side) for side in smap.foot_points), legs, row[legs],
                   "xyz".index(skel.up_axis))
    if not found.pose_dependent:
        _FOOT_RIGS[skel] = rig
    return rig


def _with_ancestors(skel: Skeleton, joints) -> np.ndarray:
    """``joints`` and all their ancestors, in skeleton order (parents first)."""
    needed = set()
    for joint in joints:
        joint = int(joint)
        while joint >= 0 and joint not in needed:
            needed.add(joint)
            joint = int(skel.parents[joint])
    return np.array(sorted(needed), dtype=np.int64)


def _cut(skel: Skeleton, kept: np.ndarray) -> tuple[Skeleton, np.ndarray]:
    """The skeleton of the joints ``kept`` (a root-containing, ancestor-closed set), and per
    joint of ``skel`` its index there (-1: cut)."""
    row = np.full(skel.n_joints, -1, dtype=np.int64)
    row[kept] = np.arange(len(kept))
    parents = np.where(skel.parents[kept] < 0, -1, row[skel.parents[kept]])
    return Skeleton([skel.names[j] for j in kept], parents, skel.offsets[kept],
                    end_sites={int(row[j]): v for j, v in skel.end_sites.items() if row[j] >= 0},
                    up_axis=skel.up_axis), row


def _feet(motion: Motion) -> _Feet:
    rig = _foot_rig(motion)
    counts = rig.counts
    offsets = None if motion.offsets is None else motion.offsets[:, rig.kept]
    lower_body = Motion(rig.lower_body, motion.fps, motion.root_translation,
                        motion.rotations[:, rig.kept], offsets=offsets)
    positions = lower_body.positions(end_sites=rig.end_sites)
    tracks = np.einsum("pk,fkc->fpc", rig.weights, positions)
    width = max(counts)
    per_side = np.empty((2, motion.n_frames, width, 3))
    for side, (start, count) in enumerate(zip((0, counts[0]), counts)):
        per_side[side, :, :count] = tracks[:, start:start + count]
        per_side[side, :, count:] = tracks[:, start + count - 1:start + count]  # repeat the last
    return _Feet(per_side, rig.legs, rig.up, positions[:, rig.lower_legs])


def _heights(feet: _Feet) -> np.ndarray:
    """``(2, F, P)`` height of each foot point above the floor: the clip's typical lowest
    foot point (5th percentile over frames of the lower foot's lowest point)."""
    heights = feet.points[..., feet.up]
    floor = np.percentile(heights.min(axis=(0, 2)), 5) if heights.size else 0.0
    return heights - floor


def _horizontal(feet: _Feet, vectors: np.ndarray) -> np.ndarray:
    vectors = vectors.copy()
    vectors[..., feet.up] = 0.0
    return vectors


def _touching_speed(feet: _Feet, heights: np.ndarray, fps: float) -> np.ndarray:
    """``(2, F)`` horizontal speed of each foot's slowest point near the floor (its pivot:
    a rolling foot turns about the point it stands on); the lowest point's if none is near."""
    if feet.points.shape[1] < 2:
        return np.zeros(feet.points.shape[:2])
    velocity = _horizontal(feet, np.gradient(feet.points, axis=1)) * fps
    speed = np.linalg.norm(velocity, axis=-1)
    near = heights < RELEASE_HEIGHT
    near |= heights == heights.min(axis=-1, keepdims=True)
    return np.where(near, speed, np.inf).min(axis=-1)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2])]


def _hysteresis(strict: np.ndarray, loose: np.ndarray, min_frames: int) -> np.ndarray:
    """Contacts starting at a ``strict`` frame and lasting while ``loose`` holds; contacts
    shorter than ``min_frames`` dropped."""
    out = np.zeros_like(loose)
    for start, stop in _runs(loose):
        entered = np.flatnonzero(strict[start:stop])
        if len(entered) and stop - start - entered[0] >= min_frames:
            out[start + entered[0]:stop] = True
    return out


def foot_contacts(motion: Motion, floor: "Floor | None" = None) -> np.ndarray:
    """``(F, 2)`` bool: whether the left and the right foot touch the floor, per frame.

    Heights count from ``floor`` (e.g. :func:`find_floor`'s, for a capture whose floor is
    tilted), by default from the clip's typical lowest foot point."""
    feet = _feet(motion)
    heights = _heights(feet) if floor is None else floor.heights(feet.points, feet.up)
    height = heights.min(axis=-1)
    speed = _touching_speed(feet, heights, motion.fps)
    min_frames = max(1, int(round(MIN_CONTACT * motion.fps)))
    return np.stack([
        _hysteresis((height[s] < CONTACT_HEIGHT) & (speed[s] < CONTACT_SPEED),
                    (height[s] < RELEASE_HEIGHT) & (speed[s] < RELEASE_SPEED), min_frames)
        for s in range(2)], axis=1)


def _checked_contacts(motion: Motion, contacts) -> np.ndarray:
    if contacts is None:
        return foot_contacts(motion)
    contacts = np.asarray(contacts)
    if contacts.shape != (motion.n_frames, 2):
        raise MotionTensorError(f"motion {motion.name!r}: contacts must have shape "
                                f"({motion.n_frames}, 2) (left, right per frame), got "
                                f"{contacts.shape}")
    return contacts.astype(bool)


def _contact_points(feet: _Feet, contacts: np.ndarray) -> list[list[tuple[int, int, int]]]:
    """Per side, the contacts as ``(start, stop, foot point)``: the point a foot stands on
    in a contact is the foot point lowest in most of its frames."""
    lowest = np.argmin(feet.points[..., feet.up], axis=-1)
    n_points = feet.points.shape[2]
    return [[(start, stop, int(np.argmax(np.bincount(lowest[side, start:stop],
                                                     minlength=n_points))))
             for start, stop in _runs(contacts[:, side])] for side in range(2)]


def foot_skate(motion: Motion, contacts: np.ndarray | None = None) -> float:
    """Mean horizontal speed (m/s) of the feet while in contact.

    A foot in contact (``contacts``, default :func:`foot_contacts`) stands on
    one foot point, the one lowest in most of the contact's frames; the mean
    of that point's horizontal speed between consecutive contact frames, over
    both feet.  0 when no foot stays in contact two frames.
    """
    contacts = _checked_contacts(motion, contacts)
    feet = _feet(motion)
    slides = []
    for side, runs in enumerate(_contact_points(feet, contacts)):
        for start, stop, point in runs:
            steps = _horizontal(feet, np.diff(feet.points[side, start:stop, point], axis=0))
            slides.append(np.linalg.norm(steps, axis=-1))
    slides = np.concatenate(slides) if slides else np.zeros(0)
    return float(slides.mean() * motion.fps) if slides.size else 0.0


def _planted(feet: _Feet, heights: np.ndarray, given: np.ndarray | None, fps: float) -> np.ndarray:
    """``(2, F)`` bool: the contacts the fix holds, found on the motion itself.

    Heights count from the floor, or from the motion's own typical lowest foot point
    where that is higher (a rig whose feet hover, e.g. a retarget onto longer feet, still
    stands).  A contact starts where the foot is low and slow (:func:`foot_contacts`'s
    thresholds) or where ``given`` (the source's contacts) says so and the foot is within
    the looser release thresholds; it lasts while those hold.  A foot that travels is
    free whatever ``given`` says.
    """
    typical = np.percentile(heights.min(axis=(0, 2)), 5) if heights.size else 0.0
    relative = heights - max(0.0, typical)
    height = relative.min(axis=-1)
    speed = _touching_speed(feet, relative, fps)
    strict = (height < CONTACT_HEIGHT) & (speed < CONTACT_SPEED)
    loose = (height < RELEASE_HEIGHT) & (speed < RELEASE_SPEED)
    if given is not None:
        strict |= given.T & loose
    min_frames = max(1, int(round(MIN_CONTACT * fps)))
    planted = np.stack([_hysteresis(strict[s], loose[s], min_frames) for s in range(2)])
    # A foot that stays low between two contacts for a moment has not stepped: held on.
    gap = int(round(MIN_SWING * fps))
    for side in range(2):
        runs = _runs(planted[side])
        for (_, stop), (start, _) in zip(runs[:-1], runs[1:]):
            if start - stop < gap and np.all(height[side, stop:start] < RELEASE_HEIGHT):
                planted[side, stop:start] = True
    return planted


def _smoothstep(u: np.ndarray) -> np.ndarray:
    return u * u * (3.0 - 2.0 * u)


def _foot_offsets(feet: _Feet, heights: np.ndarray, planted: np.ndarray, fps: float
                  ) -> np.ndarray:
    """``(2, F, 3)`` world shifts of each foot: held where it landed while planted.

    Within a contact the shift holds the point the foot stands on
    (:func:`_contact_points`) at its mean place over the contact (a blend's foot drifts
    between its clips' places: the mean halves the stretch of the leg) and puts the
    foot's lowest point on the floor, so that a rolling foot keeps its roll.  Between two contacts of a foot the shift goes over
    smoothly from the one's last value to the other's first, while the foot is in the
    air; before the first and after the last it fades out over :data:`BLEND_SECONDS`,
    or slower where the foot would catch up faster than :data:`CATCH_UP_SPEED`.
    """
    n_frames = feet.points.shape[1]
    blend = max(1, int(round(BLEND_SECONDS * fps)))
    offsets = np.zeros((2, n_frames, 3))
    contacts = planted.T
    for side, runs in enumerate(_contact_points(feet, contacts)):
        for start, stop, point in runs:
            track = _horizontal(feet, feet.points[side, start:stop, point])
            offsets[side, start:stop] = track.mean(axis=0) - track
            offsets[side, start:stop, feet.up] = -heights[side, start:stop].min(axis=-1)
        for (_, stop, _), (start, _, _) in zip(runs[:-1], runs[1:]):
            if start > stop:
                u = _smoothstep((np.arange(stop, start) - (stop - 1)) / (start - stop + 1.0))
                offsets[side, stop:start] = ((1.0 - u)[:, None] * offsets[side, stop - 1]
                                             + u[:, None] * offsets[side, start])
        if not runs:
            continue
        for edge, room, step in ((runs[0][0], runs[0][0], -1),
                                 (runs[-1][1] - 1, n_frames - runs[-1][1], 1)):
            value = offsets[side, edge].copy()
            wanted = int(np.ceil(np.linalg.norm(value) * fps / CATCH_UP_SPEED))
            length = min(max(blend, wanted), room)
            if length <= 0:
                continue
            fade = 1.0 - _smoothstep(np.arange(1, length + 1) / (length + 1.0))
            offsets[side, edge + step * np.arange(1, length + 1)] = fade[:, None] * value
    return offsets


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


def _about(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotations by ``angle`` (radians) about unit ``axis``."""
    return np.concatenate([np.cos(angle / 2)[..., None], np.sin(angle / 2)[..., None] * axis],
                          axis=-1)


def _hinge_knees(skel: Skeleton, legs: np.ndarray) -> dict[int, tuple]:
    """Per knee with exactly one rotation channel: its axis in its parent's frame and the
    sign turning a rotation about it into flexion (the shin moves backwards in the rest
    pose, forwards being ``left x up``, as :func:`motion_tensor.quality.motion_quality`
    measures it)."""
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


def fix_foot_skate(motion: Motion, contacts: np.ndarray | None = None, *,
                   floor: "float | Floor" = 0.0) -> Motion:
    """The motion with each foot held where it lands and never below the floor.

    Contacts are found on the motion itself (low and slow feet, with hysteresis); the
    caller's ``contacts`` (e.g. :func:`blended_contacts` of a synthesis's source
    clips) add frames where the foot is low and slow enough to stand, never where it
    travels.  A planted foot is held where it landed with its lowest point on the
    floor and keeps its world orientation (heel and toe roll); between its contacts
    the shift goes over smoothly while the foot is in the air.  No foot point ends
    below ``floor``: feet are lifted, smoothly.  The root keeps its path across the
    floor; it moves up or down only by what both feet share and where a leg cannot
    reach its foot.  Where even then a leg cannot reach, its foot is released
    smoothly towards its own path.  The legs are solved by analytic two-bone IK: the
    knee turns about its hinge axis when it has one rotation channel (never past
    straight), else in the leg's own plane; the hip takes the rest.

    Parameters
    ----------
    motion : Motion
    contacts : array_like of bool, shape (F, 2), optional
        Left and right contacts of the motion's source.
    floor : float or Floor
        Height of the floor along the skeleton's up axis (m), or a plane
        (:func:`find_floor`); heights are measured along the up axis.

    Returns
    -------
    Motion
        Hip, knee and ankle rotations and the root translation changed; everything
        else as in ``motion`` (``metadata["foot_skate_fixed"]`` is True).
    """
    given = None if contacts is None else _checked_contacts(motion, contacts)
    skel = motion.skeleton
    fps = motion.fps
    feet = _feet(motion)
    up = np.zeros(3)
    up[feet.up] = 1.0
    floor = floor if isinstance(floor, Floor) else Floor.level(floor, feet.up)
    heights = floor.heights(feet.points, feet.up)                     # (2, F, P)
    blend = max(1, int(round(BLEND_SECONDS * fps)))
    planted = _planted(feet, heights, given, fps)
    offsets = _foot_offsets(feet, heights, planted, fps)
    # No foot point below the floor, wherever the shift left one.
    lowest = heights.min(axis=-1) + offsets[..., feet.up]
    offsets[..., feet.up] += _envelope_above(np.maximum(0.0, -lowest), blend)
    # A foot stepping (travelling while the body stands on a foot somewhere in the motion)
    # clears the floor; it is lifted ahead of its take-off and lowered smoothly before it
    # lands.  That holds for a foot that never stands too: a blend of clips stepping at
    # different times drags it fast along the floor between places it never rests at.  In a
    # motion where no foot ever stands nothing is lifted: it glides, and the measures say so.
    lowest = heights.min(axis=-1) + offsets[..., feet.up]
    stepping = (~planted & (_touching_speed(feet, heights, fps) > RELEASE_SPEED)
                & planted.any())
    offsets[..., feet.up] += _envelope_above(
        np.where(stepping, np.maximum(0.0, CLEARANCE - lowest), 0.0), blend)

    hips, knees, ankles = (feet.leg_points[:, :, k].transpose(1, 0, 2) for k in range(3))
    thigh = knees - hips                                              # (2, F, 3)
    shank = ankles - knees
    reach = (np.linalg.norm(thigh, axis=-1) + np.linalg.norm(shank, axis=-1)) * (1.0 - 1e-6)
    # The body rises or sinks by what both feet share ...
    body = _common_part(offsets[..., feet.up])
    # ... and sinks further where a leg could not reach its foot otherwise:
    # (r_up + s)^2 + |r_h|^2 <= reach^2.
    goals = ankles + offsets
    r = goals - hips - body[:, None] * up
    r_up = r @ up
    r_h2 = np.maximum(np.sum(r * r, -1) - r_up ** 2, 0.0)
    drop = np.maximum(0.0, -r_up - np.sqrt(np.maximum(reach ** 2 - r_h2, 0.0)))
    drop = np.where(r_h2 < reach ** 2, np.minimum(drop, MAX_DROP * reach), 0.0).max(axis=0)
    body -= _envelope_above(drop, blend)
    hips = hips + body[:, None] * up
    # Where a leg still cannot reach, its foot goes part of the way back to its own path
    # (moved with the body): |fallback + k (goal - fallback) - hip| = reach.
    fallback = ankles + body[:, None] * up
    towards = goals - fallback
    start = fallback - hips
    a = np.maximum(np.sum(towards * towards, -1), 1e-18)
    b = np.sum(towards * start, -1)
    c = np.sum(start * start, -1) - reach ** 2
    share = np.clip((-b + np.sqrt(np.maximum(b * b - a * c, 0.0))) / a, 0.0, 1.0)
    share = np.clip(_envelope_below(share, blend), 0.0, 1.0)
    goals = fallback + share[..., None] * towards
    goals = hips + _soft_reach(goals - hips, thigh + shank, reach)
    # Released feet follow their own path: still never below the floor.
    lowest = heights.min(axis=-1) + (goals - ankles)[..., feet.up]
    goals[..., feet.up] += _envelope_above(np.maximum(0.0, -lowest), blend)

    world, row = _world_rotations(motion, list(feet.legs.ravel()))
    knee_joints, ankle_joints = feet.legs[:, 1], feet.legs[:, 2]
    hinges = _hinge_knees(skel, feet.legs)
    left = hips[0] - hips[1]                                          # (F, 3)
    turns = []
    for side in range(2):
        knee = int(knee_joints[side])
        parent_world = world[:, row[skel.parents[knee]]]
        if knee in hinges:
            axis_local, sign = hinges[knee]
            axis = quat_apply(parent_world, axis_local)
            local = motion.rotations[:, knee]
            flexion_now = 2.0 * np.arctan2(local[:, 1:] @ axis_local, local[:, 0])
            flexion_now = (flexion_now + np.pi) % (2 * np.pi) - np.pi
        else:
            # The knee bends about thigh x shank, turned to the side a knee flexes to: the
            # body's left (a shank swung back from the thigh turns about it, whichever way
            # the thigh points).  A leg near straight has a bend axis of no sign, which
            # would flip from frame to frame and bend the knee backwards in every other
            # one; below KNEE_BEND the body's axis takes over smoothly.
            lengths = np.linalg.norm(thigh[side], axis=-1) * np.linalg.norm(shank[side], axis=-1)
            bent = np.cross(thigh[side], shank[side]) / np.maximum(lengths, 1e-12)[:, None]
            along_thigh = thigh[side] / np.maximum(np.linalg.norm(thigh[side], axis=-1,
                                                                  keepdims=True), 1e-12)
            straight = left - np.sum(left * along_thigh, -1, keepdims=True) * along_thigh
            straight /= np.maximum(np.linalg.norm(straight, axis=-1, keepdims=True), 1e-12)
            bent *= np.where(np.sum(bent * straight, -1) < 0.0, -1.0, 1.0)[:, None]
            room = np.maximum(0.0, np.sin(KNEE_BEND) - np.linalg.norm(bent, axis=-1))
            axis = bent + room[:, None] * straight
            axis /= np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-12)
            # Then it turns as a hinge about that axis does, never past straight: of the two
            # solutions the one bending forwards (a turn about thigh x shank bends further).
            flexion_now = np.arctan2(np.sum(np.cross(thigh[side], shank[side]) * axis, -1),
                                     np.sum(thigh[side] * shank[side], -1))
            sign = 1.0
        angle = _knee_turn(thigh[side], shank[side], goals[side] - hips[side], axis,
                           flexion_now, sign)
        bend = _about(axis, angle)
        leg = quat_apply(bend, shank[side]) + thigh[side]
        turns.append((swing_between(leg, goals[side] - hips[side]), bend))

    chains = [(_chain(skel, hip, knee), _chain(skel, knee, ankle)) for hip, knee, ankle in feet.legs]
    world, row = _world_rotations(motion, [j for pair in chains for chain in pair for j in chain]
                                  + list(skel.parents[feet.legs[:, 0]]) + list(ankle_joints))
    new_world = world.copy()
    for (thigh_chain, shank_chain), (turn, bend) in zip(chains, turns):
        thigh_rows, shank_rows = row[thigh_chain], row[shank_chain]
        new_world[:, thigh_rows] = quat_multiply(turn[:, None], world[:, thigh_rows])
        new_world[:, shank_rows] = quat_multiply(quat_multiply(turn, bend)[:, None],
                                                 world[:, shank_rows])
    rotations = motion.rotations.copy()
    for joint in feet.legs.reshape(-1):
        parent = skel.parents[joint]
        rotations[:, joint] = quat_multiply(quat_conjugate(new_world[:, row[parent]]),
                                            new_world[:, row[joint]])
    root = motion.root_translation + body[:, None] * up
    return motion.copy(rotations=rotations, root_translation=root,
                       metadata={**motion.metadata, "foot_skate_fixed": True})


def _world_rotations(motion: Motion, joints) -> tuple[np.ndarray, np.ndarray]:
    """World orientations ``(F, K, 4)`` of ``joints`` and their ancestors (K of them, in
    skeleton order), and per joint of the skeleton its row there (-1: not computed)."""
    parents = motion.skeleton.parents
    order = _with_ancestors(motion.skeleton, joints)
    row = np.full(motion.skeleton.n_joints, -1)
    row[order] = np.arange(len(order))
    world = np.empty((motion.n_frames, len(order), 4))
    for k, joint in enumerate(order):
        parent = parents[joint]
        world[:, k] = motion.rotations[:, joint] if parent < 0 else \
            quat_multiply(world[:, row[parent]], motion.rotations[:, joint])
    return world, row


def _chain(skel: Skeleton, first: int, stop: int) -> list[int]:
    """Joints from ``first`` down to ``stop``'s parent: those turning with the segment."""
    chain = []
    joint = int(skel.parents[stop])
    while joint != first:
        if joint < 0:
            raise MotionTensorError(f"{skel.names[first]!r} is not an ancestor of "
                                    f"{skel.names[stop]!r}: not a leg")
        chain.append(joint)
        joint = int(skel.parents[joint])
    return [first] + chain[::-1]


# ------------------------------------------------------------------- synthesized motions

def cell_contacts(tensor) -> np.ndarray:
    """Contacts of every cell of a :class:`~motion_tensor.tensor.MotionTensor`,
    ``(n_1, ..., n_N, F, 2)`` bool, from its aligned clips."""
    grid = np.zeros(tuple(tensor.grid_shape) + (tensor.n_frames, 2), dtype=bool)
    for cell in tensor.cells():
        grid[cell] = foot_contacts(tensor.motion(cell))
    return grid


def blended_contacts(contacts: np.ndarray,
                     weights: "Mapping[str, Sequence[float]] | Sequence[Sequence[float]]"
                     ) -> np.ndarray:
    """``(F, 2)`` contacts of a synthesis: the cells' contacts weighted by the synthesis weights.

    Parameters
    ----------
    contacts : ndarray of bool, shape (n_1, ..., n_N, F, 2)
        :func:`cell_contacts` of the tensor.
    weights : mapping or sequence
        One weight row per natural mode, in the tensor's mode order: a synthesized
        motion's ``model.weight_rows(motion.metadata["weights"])``, or one-hot rows for a reconstructed cell.

    Returns
    -------
    ndarray of bool
        A foot is in contact where the weighted share of cells with it in contact,
        weights normalised per mode, is at least one half.
    """
    rows = list(weights.values()) if isinstance(weights, Mapping) else list(weights)
    contacts = np.asarray(contacts, dtype=float)
    grid = contacts.shape[:-2]
    if len(rows) != len(grid) or any(len(r) != n for r, n in zip(rows, grid)):
        raise MotionTensorError(f"blended_contacts: weights of lengths "
                                f"{[len(r) for r in rows]} do not fit the tensor grid {grid}")
    share = contacts
    for row in rows:
        row = np.asarray(row, dtype=float)
        total = row.sum()
        if not np.isfinite(total) or abs(total) < 1e-12:
            raise MotionTensorError(f"blended_contacts: a mode's weights must have a non-zero "
                                    f"finite sum, got {row}")
        share = np.tensordot(row / total, share, axes=(0, 0))
    return share >= 0.5
