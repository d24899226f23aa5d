"""Which way a body faces: its forward direction in the ground plane.

The facing comes from the hips' left-right axis: forward is ``left x up``
(a person facing +z with y up has +x on the left), with ``left`` the vector
from the right to the left hip joint centre, both found by
:func:`~.landmarks.find_landmarks` on any rig.  The hips are anatomical:
unlike the root joint's axes they do not depend on how a rig orients its
root bone, on a rest pose that faces another axis, or on a root placed at
the floor above which the hips turn.  Where the hips are not found, or their
axis stands almost vertical (a body lying on its side), the root's
orientation turns the skeleton's rest-pose forward (from its left- and
right-named joints) instead.

Examples
--------
>>> import numpy as np
>>> from motion_tensor.skeleton import Motion, Skeleton
>>> skel = Skeleton(["Hips", "LeftUpLeg", "RightUpLeg"], [-1, 0, 0],
...                 [[0, 1, 0], [0.1, 0, 0], [-0.1, 0, 0]])
>>> rest = Motion(skel, 30, np.zeros((1, 3)), np.tile([1.0, 0, 0, 0], (1, 3, 1)))
>>> facing_direction(rest)                          # left hip at +x, y up: facing +z
array([0., 0., 1.])
>>> float(np.degrees(heading_angle(facing_direction(rest), "y")))
-90.0
>>> turn = [np.cos(np.pi / 4), 0, np.sin(np.pi / 4), 0]         # 90 degrees about +y
>>> clip = Motion(skel, 30, np.zeros((1, 3)), np.array([[turn, [1, 0, 0, 0], [1, 0, 0, 0]]]))
>>> np.round(facing_direction(clip), 12) + 0.0
array([1., 0., 0.])
"""

from __future__ import annotations

import numpy as np

from ..rotations import quat_apply, quat_normalize
from ..skeleton import Motion
from .contacts.detect import _cut, _with_ancestors
from .landmarks import END_SITE_SUFFIX, BodyPoint, find_landmarks, side_and_part

__all__ = ["facing_direction", "facing_directions", "heading_angle", "rest_forward", "up_rotation"]

_UP = {"y": 1, "z": 2}
_SIDE_SIGNS = {"left": 1.0, "right": -1.0, None: 0.0}
# The hip axis decides the facing while its ground-plane part is at least this fraction of
# its length (tilted less than about 73 degrees from the horizontal).
_MIN_GROUND_SHARE = 0.3


def _up_vector(up_axis: str) -> np.ndarray:
    up = np.zeros(3)
    up[_UP[up_axis]] = 1.0
    return up


def rest_forward(motion: Motion) -> np.ndarray:
    """The body's forward direction in the root's rest frame, a unit vector.

    ``left x up``, with the left direction from the rest positions of left-
    and right-named joints (:func:`~.landmarks.side_and_part`); without such
    names, +z for y-up and -y for z-up skeletons (Blender's front view).
    """
    skel = motion.skeleton
    # Kept on the skeleton, as its kinematic plans are: every clip's facing asks (issue 21's build time).
    found = skel.__dict__.get("_rest_forward")
    if found is None:
        found = _rest_forward(skel)
        found.setflags(write=False)
        skel.__dict__["_rest_forward"] = found
    return found


def _rest_forward(skel) -> np.ndarray:
    up = _up_vector(skel.up_axis)
    sides = np.array([_SIDE_SIGNS[side_and_part(n)[0]] for n in skel.names])
    rest = skel.rest_positions()
    if np.any(sides > 0) and np.any(sides < 0):
        left = rest[sides > 0].mean(axis=0) - rest[sides < 0].mean(axis=0)
        forward = np.cross(left, up)
        if np.linalg.norm(forward) > 1e-9:
            return forward / np.linalg.norm(forward)
    return np.array([0.0, 0.0, 1.0]) if skel.up_axis == "y" else np.array([0.0, -1.0, 0.0])


def _point(positions: np.ndarray, columns: dict[str, int], point: BodyPoint) -> np.ndarray:
    return sum(weight * positions[columns[ref]] for ref, weight in point.terms)


def _hip_axes(motion: Motion, hips) -> np.ndarray | None:
    """Right hip to left hip in every frame ``(F, 3)``, or None when the hips are not found."""
    if hips is None:
        if "_facing_hips" not in motion.skeleton.__dict__:   # the skeleton's, found once (as rest_forward)
            points = find_landmarks(motion.skeleton).points
            motion.skeleton.__dict__["_facing_hips"] = (points["left_hip"], points["right_hip"]) \
                if "left_hip" in points and "right_hip" in points else None
        hips = motion.skeleton.__dict__["_facing_hips"]
        if hips is None:
            return None
    skel, joints, columns, ends = _hip_chain(motion.skeleton, hips)
    # Only the hips' chains go through the kinematics: a pass costs per tree level, and the
    # chains end two levels down where the whole body has ten (HDM05).  Each point is computed
    # by the same operations on the same values as in the whole body's pass, so bit for bit.
    rotations = motion.rotations[:, joints]
    chain = Motion(skel, motion.fps, motion.root_translation, rotations,
                   offsets=None if motion.offsets is None else motion.offsets[:, joints])
    chain.rotations = rotations   # unit already: the constructor's normalising again moves last bits
    positions = np.moveaxis(chain.positions(end_sites=ends), 1, 0)     # (J + E, F, 3)
    return _point(positions, columns, hips[0]) - _point(positions, columns, hips[1])


def _hip_chain(skeleton, hips) -> tuple:
    """The joints the hips refer to and their ancestors as a skeleton of their own, the
    chain's joints in ``skeleton``, the hips' references' rows in its positions, and its
    joints whose end sites they use; kept on the skeleton per set of references."""
    references = tuple(sorted({ref for point in hips for ref, _ in point.terms}))
    chains = skeleton.__dict__.setdefault("_facing_chains", {})
    if references not in chains:
        names = set(skeleton.names)
        tips = {skeleton.index(ref.removesuffix(END_SITE_SUFFIX)) for ref in references
                if ref not in names}
        joints = _with_ancestors(skeleton, tips | {skeleton.index(ref) for ref in references if ref in names})
        chain, row = _cut(skeleton, joints)
        ends = sorted(int(row[j]) for j in tips)
        columns = {skeleton.names[j]: k for k, j in enumerate(joints)}
        for k, j in enumerate(ends):
            columns[chain.names[j] + END_SITE_SUFFIX] = len(joints) + k
        chains[references] = (chain, joints, columns, ends)
    return chains[references]


def facing_direction(motion: Motion, frame: int = 0,
                     hips: "tuple[BodyPoint, BodyPoint] | None" = None) -> np.ndarray:
    """The body's forward direction in ``frame``: a unit vector in the ground plane.

    Parameters
    ----------
    motion : Motion
    frame : int
        The frame whose pose decides.
    hips : (BodyPoint, BodyPoint), optional
        The left and right hip joint centres, when the caller knows them
        (e.g. from a segment map); found by name and topology otherwise.

    Returns
    -------
    ndarray, shape (3,)
        ``left x up`` of the hips' axis, or the root's turn of the rest-pose
        forward (see the module docstring); +x when that too points straight
        up or down.
    """
    return facing_directions(motion[frame], hips)[0]


def facing_directions(motion: Motion,
                      hips: "tuple[BodyPoint, BodyPoint] | None" = None) -> np.ndarray:
    """:func:`facing_direction` of every frame at once: unit ground-plane vectors ``(F, 3)``."""
    skel = motion.skeleton
    up = _up_vector(skel.up_axis)
    forward = quat_apply(quat_normalize(motion.rotations[:, 0]), rest_forward(motion))
    forward -= (forward @ up)[:, None] * up
    length = np.linalg.norm(forward, axis=1, keepdims=True)
    forward = np.where(length < 1e-9, np.eye(3)[0], forward / np.maximum(length, 1e-300))
    axis = _hip_axes(motion, hips)
    if axis is not None:
        ground = axis - (axis @ up)[:, None] * up
        share = np.linalg.norm(ground, axis=1)
        by_hips = (share >= _MIN_GROUND_SHARE * np.linalg.norm(axis, axis=1)) & (share > 0)
        hips_forward = np.cross(ground, up)
        hips_forward /= np.maximum(np.linalg.norm(hips_forward, axis=1, keepdims=True), 1e-300)
        forward = np.where(by_hips[:, None], hips_forward, forward)
    return forward


def heading_angle(direction: np.ndarray, up_axis: str) -> float:
    """Angle (radians) about the up axis from +x to a ground-plane direction.

    Right-handed about the up axis: for y up, +x turns towards -z.
    """
    up = _UP[up_axis]
    x_axis, other = np.eye(3)[0], np.cross(np.eye(3)[up], np.eye(3)[0])
    return float(np.arctan2(direction @ other, direction @ x_axis))


def up_rotation(angle, up_axis: str) -> np.ndarray:
    """Quaternions ``(..., 4)`` of rotations by ``angle`` (radians) about the up axis."""
    angle = np.asarray(angle, dtype=float)
    q = np.zeros(angle.shape + (4,))
    q[..., 0] = np.cos(angle / 2)
    q[..., 1 + _UP[up_axis]] = np.sin(angle / 2)
    return q
