"""Axes: a skeleton's (Y-up files, Z-up skeletons) and Blender's Z-up, in metres both.

Y-up files become Blender Z-up with io_anim_bvh's default mapping (forward -Z, up Y):
``(x, y, z) -> (x, -z, y)``, i.e. the rotation ``A`` of +90 degrees about X.  Z-up skeletons are
taken as they are.
"""

from __future__ import annotations

import numpy as np

from ...motion_tensor.skeleton import Skeleton

_Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def axis_matrix(up_axis: str) -> np.ndarray:
    """The rotation ``A`` (3, 3) from a skeleton's axes to Blender's Z-up axes."""
    return _Y_UP_TO_Z_UP if up_axis == "y" else np.eye(3)


def to_blender_space(points: np.ndarray, up_axis: str) -> np.ndarray:
    """Points ``(..., 3)`` in a skeleton's axes, in Blender's axes (metres both)."""
    return np.asarray(points, dtype=float) @ axis_matrix(up_axis).T


def y_up_skeleton(skeleton: Skeleton) -> Skeleton:
    """A Z-up skeleton (e.g. :func:`.rig_actions.armature_skeleton`'s) expressed in Y-up axes, as BVH
    files have them: the inverse of :func:`axis_matrix`'s mapping, ``(x, y, z) -> (x, z, -y)``."""
    back = _Y_UP_TO_Z_UP  # row vectors: v @ A is A^T v
    return Skeleton(skeleton.names, skeleton.parents, skeleton.offsets @ back, skeleton.channels,
                    {j: v @ back for j, v in skeleton.end_sites.items()}, up_axis="y",
                    metadata=dict(skeleton.metadata))
