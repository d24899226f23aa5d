"""What an animator sees in a motion, measured from the motion alone.

:func:`motion_quality` looks at nothing but the motion's own joints: no
contact labels, no model internals, so that a source clip, a warped cell, a
blend and a reconstruction are measured the same way and can be compared.

- *Pops*: how far a joint's local rotation turns between two frames.
- *Jerk*: the third time derivative of the joint positions (stutter shows here
  long before it shows in positions).
- *Toes*: the lowest toe point (toe joints and their end sites, found by
  :func:`~motion_tensor.physics.landmarks.find_landmarks` on any rig) against
  the floor along the skeleton's up axis: how low it goes, how often it is
  below the floor, how fast it slides while near the floor, and the share of
  frames in which a foot in contact skates (the definition motion-generation
  papers use: below 5 cm in two adjacent frames, faster than 0.5 m/s).
- *Hinges*: joints the skeleton declares 1-DOF (one rotation channel, e.g.
  HDM05 knees and elbows) should rotate about that axis only and knees and
  elbows should not bend backwards.
- *Bone lengths*: forward kinematics keeps them; anything else that produces
  positions may not.

Examples
--------
>>> import motion_tensor as mt
>>> quality = mt.motion_quality(mt.load("HDM_bd_walk.amc"))           # doctest: +SKIP
>>> quality.max_pop, quality.min_hinge_flexion                       # doctest: +SKIP
(3.1, 0.4)
>>> print(quality)                                                   # doctest: +SKIP
max pop 3.1 deg/frame, p99 pop 2.2, jerk 41 m/s^3, lowest toe 0.012 m, ...
"""

from __future__ import annotations

import weakref
from dataclasses import asdict, dataclass

import numpy as np

from .physics.contacts import Floor
from .physics.landmarks import BODY_SIDES, END_SITE_SUFFIX, BodyPoint, end_site_ref, find_landmarks
from .rotations import quat_angle, quat_apply
from .skeleton import Motion, Skeleton

__all__ = ["MotionQuality", "motion_quality", "toe_contacts", "QUALITY_COLUMNS", "NEAR_FLOOR", "CONTACT_HEIGHT",
           "SKATE_SPEED"]

#: The lowest toe point counts as near the floor below this height (m) for ``toe_speed_low``.
NEAR_FLOOR = 0.03
#: A foot is in contact while its lowest toe point is below this height (m) in two adjacent frames.
CONTACT_HEIGHT = 0.05
#: A foot in contact moving faster than this horizontally (m/s) skates.
SKATE_SPEED = 0.5


@dataclass(frozen=True)
class MotionQuality:
    """Quality measures of one motion; None where the rig or the clip cannot support one.

    Attributes
    ----------
    max_pop, p99_pop : float
        Per frame, the largest local rotation change between it and the next
        frame over the joints that rotate (degrees per frame at the motion's
        rate); the largest over all frames and the 99th percentile over frames.
    mean_jerk : float
        ``|d^3x/dt^3|`` of the joint origins (third finite difference at the
        motion's rate), m/s^3, mean over joints and frames.
    min_toe_height : float
        Lowest height of the lowest toe point above the floor, m (negative:
        below it).
    below_floor_share : float
        Share of frames whose lowest toe point is below the floor.
    toe_speed_low : float
        Mean horizontal speed (m/s) of each foot's lowest toe point over the
        frames in which it is less than :data:`NEAR_FLOOR` above the floor;
        None when it never is.
    skate_ratio : float
        Share of frame pairs in which a foot in contact (lowest toe point below
        :data:`CONTACT_HEIGHT` in both frames) moves faster than
        :data:`SKATE_SPEED` horizontally.
    hinge_off_axis : float
        For joints with a single rotation channel, the largest rotation away
        from that channel's axis, degrees.
    min_hinge_flexion : float
        For 1-DOF knees and elbows, the smallest flexion, degrees; below 0 is
        hyperextension.  Flexion is the rotation about the hinge axis whose
        sign moves the shin backwards (knees) or the forearm forwards (elbows)
        in the rest pose, forwards being the direction the body faces there
        (its left hip's side crossed with up).
    bone_length_error : float
        Largest change over frames of a joint's distance to its parent (max
        minus min), relative to its median, over joints (0 up to rounding for
        forward kinematics of rest offsets).
    """

    max_pop: float | None
    p99_pop: float | None
    mean_jerk: float | None
    min_toe_height: float | None
    below_floor_share: float | None
    toe_speed_low: float | None
    skate_ratio: float | None
    hinge_off_axis: float | None
    min_hinge_flexion: float | None
    bone_length_error: float | None

    def as_dict(self) -> dict[str, float | None]:
        return asdict(self)

    def formatted(self) -> dict[str, str]:
        """Each field as it prints: a few significant digits, ``"n/a"`` for None."""
        return {name: _format(value, name) for name, value in self.as_dict().items()}

    def __str__(self) -> str:
        text = self.formatted()
        return ", ".join(f"{_LABELS[name]} {text[name]}" for name in text)


_LABELS = {
    "max_pop": "max pop (deg/frame)", "p99_pop": "p99 pop", "mean_jerk": "jerk (m/s^3)",
    "min_toe_height": "lowest toe (m)", "below_floor_share": "below floor",
    "toe_speed_low": "toe speed near floor (m/s)", "skate_ratio": "skate ratio",
    "hinge_off_axis": "hinge off axis (deg)", "min_hinge_flexion": "min hinge flexion (deg)",
    "bone_length_error": "bone length error",
}

#: Column headings of a quality table, one per :class:`MotionQuality` field, in field order.
QUALITY_COLUMNS = ("max pop", "p99 pop", "jerk", "min toe", "below", "toe v<3cm", "skate",
                   "hinge off", "min flex", "bone err")


def _format(value: float | None, name: str) -> str:
    if value is None:
        return "n/a"
    if name == "bone_length_error":
        return f"{value:.1e}"
    if name in ("below_floor_share", "skate_ratio"):
        return f"{value:.3f}"
    if name == "min_toe_height":
        return f"{value:.3f}"
    if name == "mean_jerk":
        return f"{value:.0f}" if abs(value) >= 100 else f"{value:.1f}"
    return f"{value:.2f}" if name == "toe_speed_low" else f"{value:.1f}"


def motion_quality(motion: Motion, floor: "float | Floor" = 0.0) -> MotionQuality:
    """Measure what an animator sees in ``motion``, from the motion alone.

    Parameters
    ----------
    motion : Motion
    floor : float or Floor
        Height of the floor along the skeleton's up axis, metres, or a plane
        (:func:`~motion_tensor.physics.contacts.find_floor`: a capture floor may
        tilt); heights are measured along the up axis.

    Returns
    -------
    MotionQuality
        Toe measures are None on rigs without toes (no toe landmark), hinge
        measures on rigs without 1-DOF joints (flexion also where no knee or
        elbow is one), pops for a single frame and jerk for fewer than four.
    """
    skel = motion.skeleton
    fps = motion.fps
    rig = _rig(motion)
    toes, sites = rig.toes, rig.sites
    points = motion.positions(end_sites=sites)
    joints = points[:, :skel.n_joints]

    max_pop = p99_pop = None
    if motion.n_frames > 1 and len(rig.rotating):
        q = motion.rotations[:, rig.rotating]
        per_frame = quat_angle(q[1:], q[:-1], degrees=True).max(axis=1)
        max_pop, p99_pop = float(per_frame.max()), float(np.percentile(per_frame, 99))
    mean_jerk = None
    if motion.n_frames > 3:
        mean_jerk = float(np.linalg.norm(np.diff(joints, n=3, axis=0), axis=-1).mean() * fps ** 3)
    toe_fields = _toe_measures(motion, points, toes, sites, floor) if toes else (None,) * 4
    return MotionQuality(max_pop, p99_pop, mean_jerk, *toe_fields, *_hinge_measures(motion, rig),
                         _bone_length_error(motion, joints))


@dataclass(frozen=True)
class _Rig:
    """What :func:`motion_quality` measures with on a skeleton, whatever the motion."""

    toes: list[list[BodyPoint]]
    sites: list[int]
    rotating: np.ndarray
    hinge_axes: dict[int, np.ndarray]
    flexion_signs: dict[int, float]


#: Per skeleton, its :class:`_Rig`: a synthesis measured on every slider move finds the toes and
#: hinges of its skeleton once (Skeletons compare by identity and are not changed once made).
_RIGS: "weakref.WeakKeyDictionary[Skeleton, _Rig]" = weakref.WeakKeyDictionary()


def _rig(motion: Motion) -> _Rig:
    skel = motion.skeleton
    if skel in _RIGS:
        return _RIGS[skel]
    landmarks = find_landmarks(motion)
    toes = _toe_points(skel, landmarks)
    axes = _hinge_axes(skel)
    rig = _Rig(toes, _end_site_joints(skel, [point for side in toes for point in side]),
               skel.rotating_joints(), axes, _flexion_signs(skel, axes))
    if not landmarks.pose_dependent:   # else left and right were told apart on this motion's pose
        _RIGS[skel] = rig
    return rig


# ------------------------------------------------------------------------------ toes

def _toe_points(skel: Skeleton, landmarks) -> list[list[BodyPoint]]:
    """Per foot found, its toe points: the toe landmark and, when that is a joint, the
    joints below it (the toes of rigs that have them) and their end sites."""
    found = landmarks.points
    feet = []
    for side in BODY_SIDES:
        point = found.get(f"{side}_toe")
        if point is None:
            continue
        points = [point]
        ref = point.terms[0][0]
        if len(point.terms) == 1 and not ref.endswith(END_SITE_SUFFIX):
            below = _subtree(skel, skel.index(ref))
            points += [BodyPoint.parse(skel.names[j]) for j in below[1:]]
            points += [BodyPoint.parse(end_site_ref(skel.names[j])) for j in below
                       if j in skel.end_sites]
        feet.append(points)
    return feet


def _subtree(skel: Skeleton, joint: int) -> list[int]:
    """``joint`` and its descendants, in skeleton order (descendants follow their parents)."""
    inside = np.zeros(skel.n_joints, dtype=bool)
    inside[joint] = True
    for j in range(joint + 1, skel.n_joints):
        inside[j] = inside[skel.parents[j]]
    return np.flatnonzero(inside).tolist()


def _end_site_joints(skel: Skeleton, points: list[BodyPoint]) -> list[int]:
    """The joints whose end sites ``points`` refer to, sorted."""
    return sorted({skel.index(ref[:-len(END_SITE_SUFFIX)]) for point in points
                   for ref, _ in point.terms if ref.endswith(END_SITE_SUFFIX)})


def _weights(skel: Skeleton, points: list[BodyPoint], sites: list[int]) -> np.ndarray:
    """``(P, J + len(sites))`` weights giving ``points`` from joint origins and those end sites."""
    weights = np.zeros((len(points), skel.n_joints + len(sites)))
    for row, point in enumerate(points):
        for ref, weight in point.terms:
            column = (skel.n_joints + sites.index(skel.index(ref[:-len(END_SITE_SUFFIX)]))
                      if ref.endswith(END_SITE_SUFFIX) else skel.index(ref))
            weights[row, column] += weight
    return weights


def _toe_measures(motion: Motion, points: np.ndarray, toes: list[list[BodyPoint]],
                  sites: list[int], floor: float):
    skel = motion.skeleton
    up = "xyz".index(skel.up_axis)
    width = max(len(side) for side in toes)
    # A foot with fewer points than the other repeats its last, which changes no minimum.
    padded = [point for side in toes for point in side + side[-1:] * (width - len(side))]
    tracks = np.einsum("pk,fkc->pfc", _weights(skel, padded, sites), points)
    tracks = tracks.reshape((len(toes), width) + tracks.shape[1:])    # (feet, P, F, 3)
    # A plane (a capture's tilted floor) or a height.
    heights = (floor.heights(tracks, up) if isinstance(floor, Floor)
               else tracks[..., up] - floor)                         # (feet, P, F)
    lowest = np.argmin(heights, axis=1)                              # (feet, F)
    foot_height = np.take_along_axis(heights, lowest[:, None], axis=1)[:, 0]
    horizontal = tracks.copy()
    horizontal[..., up] = 0.0
    lowest_overall = foot_height.min(axis=0)
    min_toe_height = float(lowest_overall.min())
    # A toe resting on the floor is not below it: allow the rounding of the kinematics chain.
    rounding = skel.n_joints * np.finfo(float).eps * (np.abs(points).max()
                                                      + abs(floor.offset if isinstance(floor, Floor) else floor))
    below_floor_share = float(np.mean(lowest_overall < -rounding))
    if motion.n_frames < 2:
        return min_toe_height, below_floor_share, None, None
    # Speeds of each point, then the one that is lowest: a foot rolling onto its toe tip
    # switches points without the switch counting as motion.
    velocity = np.linalg.norm(np.gradient(horizontal, axis=2), axis=-1) * motion.fps
    speed = np.take_along_axis(velocity, lowest[:, None], axis=1)[:, 0]
    near = foot_height < NEAR_FLOOR
    toe_speed_low = float(speed[near].mean()) if near.any() else None
    step = np.linalg.norm(np.diff(horizontal, axis=2), axis=-1) * motion.fps    # (feet, P, F-1)
    step_speed = np.take_along_axis(step, lowest[:, None, :-1], axis=1)[:, 0]
    contact = (foot_height[:, :-1] < CONTACT_HEIGHT) & (foot_height[:, 1:] < CONTACT_HEIGHT)
    skate_ratio = float(np.mean(np.any(contact & (step_speed > SKATE_SPEED), axis=0)))
    return min_toe_height, below_floor_share, toe_speed_low, skate_ratio


def toe_contacts(motion: Motion, floor: "float | Floor" = 0.0, *, scale: float = 1.0
                 ) -> np.ndarray:
    """``(F, 2)`` bool, the contacts an onlooker sees: the lowest toe point (the toe points
    :func:`motion_tensor.quality.motion_quality` measures) within 3 cm of ``floor`` and
    slower than 0.5 m/s horizontally, both times ``scale`` (e.g. a retarget's hip-height
    ratio), as :data:`NEAR_FLOOR` and :data:`SKATE_SPEED` are for :func:`motion_quality`.
    Nothing of the fix's own contacts; False for a foot without toes."""
    skel = motion.skeleton
    up = "xyz".index(skel.up_axis)
    floor = floor if isinstance(floor, Floor) else Floor.level(floor, up)
    found = find_landmarks(motion).points
    contacts = np.zeros((motion.n_frames, 2), dtype=bool)
    rig = _rig(motion)
    toes, sites = rig.toes, rig.sites
    if not toes or motion.n_frames < 2:
        return contacts
    positions = motion.positions(end_sites=sites)
    sides = [s for s, side in enumerate(BODY_SIDES) if f"{side}_toe" in found]
    for side, points in zip(sides, toes):
        tracks = np.einsum("pk,fkc->pfc", _weights(skel, points, sites), positions)
        heights = floor.heights(tracks, up)
        lowest = np.argmin(heights, axis=0)
        height = np.take_along_axis(heights, lowest[None], axis=0)[0]
        flat = tracks.copy()
        flat[..., up] = 0.0
        speeds = np.linalg.norm(np.gradient(flat, axis=1), axis=-1) * motion.fps
        speed = np.take_along_axis(speeds, lowest[None], axis=0)[0]
        contacts[:, side] = (height < NEAR_FLOOR * scale) & (speed < SKATE_SPEED * scale)
    return contacts


# ---------------------------------------------------------------------------- hinges

def _hinge_axes(skel: Skeleton) -> dict[int, np.ndarray]:
    """Per joint with exactly one rotation channel, its axis in the joint's local frame
    (the ASF ``axis`` frame applied to the channel's axis)."""
    axes = {}
    for joint in range(skel.n_joints):
        channels = skel.rotation_channels(joint)
        if len(channels) == 1:
            axes[joint] = quat_apply(skel.axis_rotations[joint], np.eye(3)["XYZ".index(channels[0][0])])
    return axes


def _flexion_signs(skel: Skeleton, axes: dict[int, np.ndarray]) -> dict[int, float]:
    """Per 1-DOF knee and elbow, the sign turning a rotation about its axis into flexion.

    In the rest pose (all local frames are the world's there), a rotation by a
    small positive angle about axis ``a`` moves the distal segment ``s`` along
    ``a x s``.  Knees flex when that moves the shin backwards, elbows when it
    moves the forearm forwards; forwards is ``left x up`` with ``left`` from the
    right hip to the left hip.  Joints whose motion is mostly sideways in that
    frame cannot be told and are left out.
    """
    landmarks = find_landmarks(skel).joints()
    if "left_hip" not in landmarks or "right_hip" not in landmarks:
        return {}
    rest = skel.rest_positions()
    up = np.eye(3)["xyz".index(skel.up_axis)]
    left = rest[landmarks["left_hip"]] - rest[landmarks["right_hip"]]
    forward = np.cross(left, up)
    if np.linalg.norm(forward) == 0:
        return {}
    forward /= np.linalg.norm(forward)
    signs = {}
    for side in BODY_SIDES:
        for hinge, distal, direction in (("knee", "ankle", -1.0), ("elbow", "wrist", 1.0)):
            joint, end = landmarks.get(f"{side}_{hinge}"), landmarks.get(f"{side}_{distal}")
            if joint is None or end is None or joint not in axes:
                continue
            moved = np.cross(axes[joint], rest[end] - rest[joint])
            along = moved @ forward
            if abs(along) > 0.5 * np.linalg.norm(moved):
                signs[joint] = direction * np.sign(along)
    return signs


def _hinge_measures(motion: Motion, rig: _Rig) -> tuple[float | None, float | None]:
    axes = rig.hinge_axes
    if not axes or motion.n_frames == 0:
        return None, None
    joints = np.array(sorted(axes))
    axis = np.stack([axes[j] for j in joints])                        # (H, 3)
    q = motion.rotations[:, joints]                                   # (F, H, 4)
    along = np.einsum("fhc,hc->fh", q[..., 1:], axis)
    # q = swing * twist about the axis: |swing_w| = sqrt(w^2 + along^2).
    swing_cos = np.sqrt(np.clip(q[..., 0] ** 2 + along ** 2, 0.0, 1.0))
    off_axis = float(np.degrees(2.0 * np.arccos(swing_cos)).max())
    signs = rig.flexion_signs
    if not signs:
        return off_axis, None
    columns = [int(np.flatnonzero(joints == j)[0]) for j in signs]
    twist = np.degrees(2.0 * np.arctan2(along[:, columns], q[:, columns, 0]))
    twist = (twist + 180.0) % 360.0 - 180.0
    flexion = twist * np.array([signs[j] for j in signs])
    return off_axis, float(flexion.min())


# ------------------------------------------------------------------------ bone lengths

def _bone_length_error(motion: Motion, joints: np.ndarray) -> float | None:
    skel = motion.skeleton
    if skel.n_joints < 2 or motion.n_frames == 0:
        return None
    lengths = np.linalg.norm(joints[:, 1:] - joints[:, skel.parents[1:]], axis=-1)    # (F, J-1)
    typical = np.median(lengths, axis=0)
    bones = typical > np.sqrt(np.finfo(float).eps) * typical.max(initial=0.0)
    if not bones.any():
        return None
    spread = lengths[:, bones].max(axis=0) - lengths[:, bones].min(axis=0)
    return float(np.max(spread / typical[bones]))
