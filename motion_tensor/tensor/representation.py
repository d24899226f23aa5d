"""How a pose becomes a DOF vector of a motion tensor and back (:class:`Representation`).

Two representations of a pose are supported:

``"quaternion"``
    4 numbers per rotating joint (the root included, DOF-less joints such as
    HDM05's hip joints left out) followed by the 3 root-translation
    coordinates in metres: 4 * 29 + 3 = 119 for HDM05.  Each clip's
    quaternions are continuous in time, a joint on another calibration
    (turned more than 120° about its bone from the other clips') is turned
    back with its limb kept in place, and each clip gets one sign per joint
    against a robust mean of all clips (:func:`consistent_quaternions`), so
    that a blend never passes through a near-zero quaternion.
``"euler"``
    The file's DOFs: root translation, then per rotating joint its rotation
    channels in file order, in radians (HDM05: 62).  ASF joints are decoded
    as M = C^-1 L C with C the joint's ``axis`` frame, angles about fixed
    axes in the dof order; BVH joints as intrinsic rotations in channel
    order.  Angles are unwrapped in time and shifted by whole turns to stay
    closest to the reference.

Both describe a pose by its rotations and root translation: each cell keeps
its own skeleton (bone lengths), and per-frame animated offsets of non-root
joints (rare BVH channels) are not modelled.
"""

from __future__ import annotations

import numpy as np

from ..errors import MotionTensorError
from ..rotations import euler_to_quat, quat_conjugate, quat_multiply, quat_normalize, quat_to_euler
from ..skeleton import Motion, Skeleton

__all__ = ["REPRESENTATIONS", "Representation"]

REPRESENTATIONS = ("quaternion", "euler")
_ASF_FORMATS = ("asf", "amc", "asf/amc", "asf_amc")


def _is_asf(skeleton: Skeleton) -> bool:
    """Whether the skeleton's rotation channels follow the ASF convention (fixed axes, C frames)."""
    fmt = str(skeleton.metadata.get("format", "")).lower()
    return fmt in _ASF_FORMATS or not np.allclose(skeleton.axis_rotations, [1.0, 0.0, 0.0, 0.0])


class Representation:
    """How one pose becomes a DOF vector and back, for one skeleton layout.

    Parameters
    ----------
    skeleton : Skeleton
        Any skeleton with the joint names, parents and channels of the clips
        (bone lengths may differ between actors).
    kind : {"quaternion", "euler"}

    Attributes
    ----------
    joints : ndarray of int
        The rotating joints, in skeleton order.
    dof_names : list of str
        ``"<joint>.<component>"`` per DOF, e.g. ``"lfemur.qw"``,
        ``"lfemur.Xrotation"``, ``"root.Xposition"``.
    """

    def __init__(self, skeleton: Skeleton, kind: str = "quaternion"):
        if kind not in REPRESENTATIONS:
            raise MotionTensorError(f"representation must be one of {REPRESENTATIONS}, got {kind!r}")
        self.kind = kind
        self.n_joints = skeleton.n_joints
        self.joints = skeleton.rotating_joints()
        self.static_joints = np.setdiff1d(np.arange(self.n_joints), self.joints)
        root = skeleton.names[0]
        translation = [f"{root}.{c}position" for c in "XYZ"]
        if kind == "quaternion":
            self.dof_names = [f"{skeleton.names[j]}.q{c}" for j in self.joints for c in "wxyz"] \
                + translation
            return
        self.axis_rotations = skeleton.axis_rotations[self.joints]
        extrinsic = _is_asf(skeleton)
        self.sequences, self.n_angles = [], []
        for j in self.joints:
            axes = "".join(c[0].lower() for c in skeleton.rotation_channels(j)) or "xyz"
            # Pad to three distinct axes; the padding angles stay zero for motions
            # the joint's channels can express.
            padded = axes + "".join(a for a in "xyz" if a not in axes)
            self.sequences.append(padded if extrinsic else padded.upper())
            self.n_angles.append(len(axes))
        self.dof_names = translation + [
            f"{skeleton.names[j]}.{c}" for j in self.joints
            for c in (skeleton.rotation_channels(j) or ("Xrotation", "Yrotation", "Zrotation"))]

    @property
    def n_dofs(self) -> int:
        return len(self.dof_names)

    def encode(self, motion: Motion) -> np.ndarray:
        """DOF vectors ``(F, D)`` of a motion, before alignment to a reference."""
        rotations = quat_normalize(motion.rotations[:, self.joints])
        if self.kind == "quaternion":
            return np.concatenate([rotations.reshape(motion.n_frames, -1),
                                   motion.root_translation], axis=1)
        dof_values = quat_multiply(quat_multiply(quat_conjugate(self.axis_rotations), rotations),
                                   self.axis_rotations)
        angles = [quat_to_euler(dof_values[:, k], seq)[:, :n]
                  for k, (seq, n) in enumerate(zip(self.sequences, self.n_angles))]
        angles = np.unwrap(np.concatenate(angles, axis=1), axis=0)
        return np.concatenate([motion.root_translation, angles], axis=1)

    def align_to(self, encoded: np.ndarray, reference: np.ndarray) -> np.ndarray:
        """Euler encodings ``(..., F, D)`` shifted by whole turns to an encoded reference's ``(F, D)`` branch.

        Each DOF by its mean difference over frames.  Quaternion encodings are made consistent
        on the rotations instead (:func:`consistent_quaternions`).
        """
        if self.kind == "quaternion":
            raise MotionTensorError("align_to shifts Euler angles; quaternion clips are made consistent "
                                    "with consistent_quaternions")
        turns = np.round(np.mean(reference[..., 3:] - encoded[..., 3:], axis=-2, keepdims=True)
                         / (2 * np.pi))
        return np.concatenate([encoded[..., :3], encoded[..., 3:] + 2 * np.pi * turns], axis=-1)

    def _quaternion_block(self, encoded: np.ndarray) -> np.ndarray:
        return encoded[..., :4 * len(self.joints)].reshape(encoded.shape[:-1] + (len(self.joints), 4))

    def decode(self, encoded: np.ndarray, unit: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Local rotations ``(..., F, J, 4)`` (all joints) and root translation ``(..., F, 3)``.

        Quaternions are renormalised unless ``unit`` is False (for callers
        that hand them to :class:`Motion`, which normalises on construction);
        DOF-less joints get the identity.
        """
        encoded = np.asarray(encoded, dtype=float)
        lead = encoded.shape[:-1]
        rotations = np.empty(lead + (self.n_joints, 4))
        rotations[..., self.static_joints, :] = (1.0, 0.0, 0.0, 0.0)
        if self.kind == "quaternion":
            block = self._quaternion_block(encoded)
            rotations[..., self.joints, :] = _unit_quaternions(block) if unit else block
            return rotations, encoded[..., -3:]
        start = 3
        decoded = []
        for seq, n in zip(self.sequences, self.n_angles):
            angles = np.zeros(lead + (3,))
            angles[..., :n] = encoded[..., start:start + n]
            decoded.append(euler_to_quat(angles, seq))
            start += n
        dof_values = np.stack(decoded, axis=-2)
        rotations[..., self.joints, :] = quat_multiply(
            quat_multiply(self.axis_rotations, dof_values), quat_conjugate(self.axis_rotations))
        return rotations, encoded[..., :3]


def _unit_quaternions(q: np.ndarray) -> np.ndarray:
    """``q`` normalised, zero quaternions becoming the identity.

    Same result as :func:`motion_tensor.rotations.quat_normalize`, cheaper
    on one motion (one einsum, and no masking when no quaternion is zero),
    which matters for synthesis: it runs on every call.
    """
    norm = np.sqrt(np.einsum("...i,...i->...", q, q))  # einsum: numpy's sum over a length-4 axis is slow
    if norm.all():
        return q / norm[..., None]
    unit = q / np.where(norm > 0, norm, 1.0)[..., None]
    unit[norm == 0] = (1.0, 0.0, 0.0, 0.0)
    return unit
