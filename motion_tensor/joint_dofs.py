"""What rotations a joint's channels allow, and how far a rotation is from them.

A skeleton read from an ASF declares each joint's degrees of freedom: HDM05's
knees, elbows and fingers turn about one axis (``rx``), its wrists only twist
about the forearm (``ry``), its feet and hands have two axes.  A joint's local
rotation is ``L = C M C⁻¹`` (``C`` the ASF ``axis`` frame, ``M`` the product of
the channel rotations), so a 1-DOF joint's rotations are the turns about one
local axis and a 2-DOF joint's the products of turns about two.  A repair or
an alignment that moves a joint off that set makes a pose the file could not
hold, and blends inherit it (issue 21 §2-§3).
"""

from __future__ import annotations

import numpy as np

from .rotations import euler_to_quat, quat_apply, quat_conjugate, quat_multiply, quat_slerp, quat_to_euler
from .skeleton import Skeleton

__all__ = ["dof_axes", "dof_error", "constrained_joints", "dof_violation", "subtree", "hinge_angle", "dof_interpolate",
           "bending_hinges", "BENT"]

#: Degrees about its axis from which a 1-DOF joint counts as bent one way: within it a joint may
#: read either sign (elbows and fingers hyperextend by up to ~10°; HDM05 elbows pass -1° when they
#: straighten and its uncaptured fingers sit at a constant 7°).
BENT = 10.0


def dof_axes(skeleton: Skeleton, joint: int) -> np.ndarray:
    """The local axes ``(n, 3)`` of ``joint``'s rotation channels, in channel order (read-only).

    Kept on the skeleton, as its kinematic plans are: the repairs and the twist alignment ask for
    them once per trial (issue 21's build time)."""
    found = skeleton.__dict__.setdefault("_dof_axes", {})
    if joint not in found:
        channels = skeleton.rotation_channels(joint)
        axes = np.array([quat_apply(skeleton.axis_rotations[joint], np.eye(3)["XYZ".index(c[0])])
                         for c in channels]).reshape(len(channels), 3)
        axes.setflags(write=False)
        found[joint] = axes
    return found[joint]


def constrained_joints(skeleton: Skeleton) -> list[int]:
    """Joints whose channels allow fewer than three rotation axes (but at least one)."""
    return [j for j in range(skeleton.n_joints) if 0 < len(skeleton.rotation_channels(j)) < 3]


def dof_error(skeleton: Skeleton, joint: int, q: np.ndarray) -> np.ndarray:
    """Degrees by which local rotations ``q (..., 4)`` of ``joint`` leave its channels' rotations.

    1 channel: the angle of the swing off the axis (what :func:`motion_tensor.motion_quality`'s
    ``hinge_off_axis`` measures).  2 channels: the turn about the third axis left after a
    decomposition into the two channels' turns (in the nearer of both orders, as ASF and BVH
    compose them in opposite orders).  Joints with 0 or 3 channels: 0.
    """
    q = np.asarray(q, dtype=float)
    channels = skeleton.rotation_channels(joint)
    if len(channels) == 1:
        axis = dof_axes(skeleton, joint)[0]
        along = q[..., 1:] @ axis
        return np.degrees(2.0 * np.arccos(np.sqrt(np.clip(q[..., 0] ** 2 + along ** 2, 0.0, 1.0))))
    if len(channels) != 2:
        return np.zeros(q.shape[:-1])
    frame = skeleton.axis_rotations[joint]
    dof = quat_multiply(quat_multiply(quat_conjugate(frame), q), frame)      # M of L = C M C^-1
    first, second = (c[0] for c in channels)
    third = next(a for a in "XYZ" if a not in (first, second))
    # Intrinsic "PQR": M = R_P R_Q R_R, so |angle R| is how far M is from R_P R_Q; the other
    # solution (P + 180°, 180° - Q, R + 180°) is the one when the middle turn is beyond ±90°.
    residues = [_third_turn(quat_to_euler(dof, order, degrees=True)[..., 2])
                for order in (first + second + third, second + first + third)]
    return np.minimum(*residues)


def _third_turn(degrees: np.ndarray) -> np.ndarray:
    """|R| of the nearer of an Euler decomposition's two solutions, from one solution's R."""
    return np.minimum(np.abs(degrees), 180.0 - np.abs(degrees))


def dof_violation(skeleton: Skeleton, joints, new: np.ndarray, old: np.ndarray) -> float:
    """Degrees by which ``new`` local rotations ``(F, J, 4)`` leave the 1-DOF ``joints``' axes more than
    ``old`` did (the worst joint and frame; 0 when none is worse)."""
    worst = 0.0
    for joint in joints:
        if len(skeleton.rotation_channels(joint)) == 1:
            excess = dof_error(skeleton, joint, new[:, joint]) - dof_error(skeleton, joint, old[:, joint])
            worst = max(worst, float(excess.max(initial=0.0)))
    return worst


def bending_hinges(skeleton: Skeleton, joints) -> list[int]:
    """The 1-DOF ``joints`` whose axis is across their bone (knees, elbows, fingers: they bend the
    limb) rather than along it (HDM05's wrists, which twist the forearm: either sign is a pose)."""
    out = []
    for joint in joints:
        if len(skeleton.rotation_channels(joint)) != 1:
            continue
        children = skeleton.children(joint)
        bone = skeleton.offsets[children].mean(axis=0) if children else skeleton.end_sites.get(joint, np.zeros(3))
        length = np.linalg.norm(bone)
        if length > 0 and abs(dof_axes(skeleton, joint)[0] @ bone) < np.cos(np.radians(45.0)) * length:
            out.append(int(joint))
    return out


def subtree(skeleton: Skeleton, joint: int) -> list[int]:
    """``joint`` and all joints below it, parents first."""
    out = [joint]
    for j in range(joint + 1, skeleton.n_joints):
        if skeleton.parents[j] in out:
            out.append(j)
    return out


def hinge_angle(skeleton: Skeleton, joint: int, q: np.ndarray) -> np.ndarray:
    """Degrees (-180, 180] that local rotations ``q (..., 4)`` of a 1-DOF ``joint`` turn about its axis."""
    along = np.asarray(q, dtype=float)[..., 1:] @ dof_axes(skeleton, joint)[0]
    angle = np.degrees(2.0 * np.arctan2(along, q[..., 0]))
    return (angle + 180.0) % 360.0 - 180.0


def dof_interpolate(skeleton: Skeleton, joint: int, a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Local rotations ``(len(t), 4)`` of ``joint`` from ``a`` (t=0) to ``b`` (t=1) that its channels allow.

    A 2-DOF joint's channel angles are interpolated (each along the shorter way round), so that the
    rotations stay products of turns about its two axes: a slerp between two foot poses 150° apart
    leaves that set by up to 90°.  Other joints: slerp (between two turns about a hinge's axis it
    stays on the axis).
    """
    t = np.asarray(t, dtype=float)
    if len(skeleton.rotation_channels(joint)) != 2:
        return quat_slerp(np.asarray(a)[None], np.asarray(b)[None], t)
    frame = skeleton.axis_rotations[joint]
    ends = quat_multiply(quat_multiply(quat_conjugate(frame), np.stack([a, b])), frame)
    first, second = (c[0] for c in skeleton.rotation_channels(joint))
    third = next(axis for axis in "XYZ" if axis not in (first, second))
    # the order the joint's rotations are composed in: the one that leaves the ends least third axis
    order = min((first + second + third, second + first + third),
                key=lambda seq: float(_third_turn(quat_to_euler(ends, seq, degrees=True)[:, 2]).sum()))
    angles = quat_to_euler(ends, order)
    other = np.abs(angles[:, 2]) > np.pi / 2      # the solution whose middle turn is beyond ±90°
    angles[other] = np.stack([angles[other, 0] + np.pi, np.pi - angles[other, 1], angles[other, 2] + np.pi], axis=-1)
    delta = np.angle(np.exp(1j * (angles[1] - angles[0])))
    dof = euler_to_quat(angles[0] + t[:, None] * delta, order)
    return quat_multiply(quat_multiply(frame, dof), quat_conjugate(frame))
