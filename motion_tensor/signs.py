"""Quaternion signs and calibration twists made consistent across clips, so that they blend.

q and -q are one rotation, and a joint whose clip sits half a turn about its bone from the
other clips' (an actor's calibration, not motion) is the same limb pose on another branch:
a linear blend of such clips passes through near-zero quaternions and spins the joint.
:func:`consistent_quaternions` makes a set of clips' tracks continuous in time, turns such
joints back with their limbs kept in place and gives each clip one sign per joint against a
robust mean of all clips (:func:`mean_tracks`), never per frame against one reference clip.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .glitches import bone_axes
from .rotations import (axis_angle_quat, make_continuous, quat_angle, quat_conjugate, quat_multiply,
                        quat_normalize, twist_angle)
from .skeleton import Skeleton

__all__ = ["CALIBRATION_TWIST", "mean_tracks", "consistent_quaternions"]


#: Degrees about its bone from which a clip's joint is taken to sit on another calibration than the
#: other clips' (an actor's, not a motion's): issue 21 found 160-180° on HDM05, motions within 90°.
CALIBRATION_TWIST = 120.0


def mean_tracks(rotations: np.ndarray) -> np.ndarray:
    """A robust per-frame mean of each joint over clips ``(n, F, J, 4)`` (each continuous in time).

    Per joint, the clip closest to all others (the medoid, by mean ``|<q_a, q_b>|``) sets the
    signs, one per clip, and the mean is taken over the clips within 120° of it, so that clips on
    another calibration do not pull it.
    """
    by_frame = rotations.transpose(1, 2, 0, 3)                                               # (F, J, n, 4)
    closeness = np.abs(by_frame @ by_frame.transpose(0, 1, 3, 2)).mean(axis=0).transpose(1, 2, 0)  # (n, n, J)
    medoid = np.argmax(closeness.sum(axis=1), axis=0)                                        # (J,)
    joints = np.arange(rotations.shape[2])
    reference = rotations[medoid, :, joints].transpose(1, 0, 2)                              # (F, J, 4)
    signs = np.sign(np.einsum("nfjc,fjc->nj", rotations, reference))
    signs[signs == 0] = 1.0
    near = closeness[medoid, :, joints].T >= np.cos(np.radians(CALIBRATION_TWIST / 2))      # (n, J)
    return quat_normalize(np.einsum("nj,nfjc->fjc", signs * near, rotations))


def _turn_back(q: np.ndarray, skeleton: Skeleton, axes: np.ndarray, joint: int, angle: float,
               mean: np.ndarray, rotating: np.ndarray) -> None:
    """Turn ``joint`` of one clip ``q (F, J, 4)`` by ``-angle`` about its bone, its limb kept in place.

    Each rotating child either keeps its world orientation or hands the turn on about its own bone
    (its limb's points stay either way): whichever is nearer the other clips' ``mean``.
    """
    correction = axis_angle_quat(axes[joint], angle)
    q[:, joint] = quat_multiply(q[:, joint], quat_conjugate(correction))
    for child in skeleton.children(joint):
        if not rotating[child]:
            continue
        kept = quat_multiply(correction, q[:, child])
        candidates = [(kept, False)]
        if axes[child].any():
            candidates.append((quat_multiply(kept, quat_conjugate(axis_angle_quat(axes[child], angle))), True))
        distances = [float(quat_angle(c, mean[:, child]).mean()) for c, _ in candidates]
        rotations, handed_on = candidates[int(np.argmin(distances))]
        q[:, child] = rotations
        if handed_on:
            _turn_back(q, skeleton, axes, child, angle, mean, rotating)


def consistent_quaternions(rotations: np.ndarray, skeletons: Sequence[Skeleton], mean: np.ndarray | None = None
                           ) -> tuple[np.ndarray, list[list[tuple[str, float]]], np.ndarray]:
    """Clips' local rotations ``(n, F, J, 4)`` made blendable: continuous, on one calibration, one sign.

    1. each clip's track continuous in time (no sign change between neighbouring frames);
    2. a joint that sits more than :data:`CALIBRATION_TWIST` degrees about its bone from the
       robust mean of all clips (:func:`mean_tracks`; or ``mean`` given, e.g. a tensor's) is
       turned back by its mean offset, its limb kept where it is (:func:`_turn_back`);
    3. each clip gets one sign per joint, the one nearer the mean over all its frames.

    Never per frame against one reference clip: a blend of two clips then passes through no
    near-zero quaternion.  Returns the rotations, per clip the ``(joint, degrees)`` turned back,
    and the mean.
    """
    q = make_continuous(quat_normalize(rotations), axis=1)
    if mean is None:
        mean = mean_tracks(q)
    rotating = np.zeros(q.shape[2], bool)
    rotating[skeletons[0].rotating_joints()] = True
    axes_of = {}
    for skeleton in skeletons:
        if id(skeleton) not in axes_of:
            axes = bone_axes(skeleton)
            # Only joints whose children all rotate: a turn handed on must have somewhere to go.
            axes[[j for j in range(skeleton.n_joints) if not rotating[j]
                  or not all(rotating[c] for c in skeleton.children(j))]] = 0.0
            axes_of[id(skeleton)] = axes
    clip_axes = np.stack([axes_of[id(s)] for s in skeletons])                       # (n, J, 3)

    def calibration_offsets(clips) -> np.ndarray:
        """Per clip and joint, the circular mean over frames of its turn about the bone from the mean."""
        offsets = quat_multiply(quat_conjugate(mean), q[clips])
        return np.angle(np.exp(1j * twist_angle(offsets, clip_axes[clips, None])).mean(axis=1))

    limit = np.radians(CALIBRATION_TWIST)
    turned = [[] for _ in skeletons]
    for k in np.flatnonzero((np.abs(calibration_offsets(slice(None))) > limit).any(axis=1)):
        skeleton, axes = skeletons[k], clip_axes[k]
        angles = calibration_offsets([k])[0]
        for j in range(q.shape[2]):   # parents first: a turn handed on changes the children's offsets
            if abs(angles[j]) > limit and axes[j].any():
                _turn_back(q[k], skeleton, axes, j, float(angles[j]), mean, rotating)
                if not any(name == skeleton.names[skeleton.parents[j]] for name, _ in turned[k]):
                    # a child turned after its parent is the same calibration, reported once
                    turned[k].append((skeleton.names[j], round(float(np.degrees(angles[j])), 1)))
                angles = calibration_offsets([k])[0]
    signs = np.sign(np.einsum("nfjc,fjc->nj", q, mean))
    signs[signs == 0] = 1.0
    return q * signs[:, None, :, None], turned, mean
