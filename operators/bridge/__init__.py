"""Core Motions <-> Blender armatures and Actions: the one place that converts, one module per thing.

:mod:`.axes` (a skeleton's axes and Blender's), :mod:`.armature` (skeleton <-> armature),
:mod:`.keys` (F-curves, slotted or legacy, in bulk), :mod:`.clip_actions` (Motion <-> Action on
MotionTensor's armatures), :mod:`.rig_actions` (the user's rig), :mod:`.timing` (rates, key
times and retimed frames).  Operators' work modules import the module they need; this face hands the
public names on (scripts, tests).  Units stay metres.
"""

from .armature import (
    bone_matrices, built_for, create_armature, find_armature, from_rest_pose, is_motion_tensor_armature,
    skeleton_fingerprint, skeleton_from_json, skeleton_of, skeleton_to_json,
)
from .axes import axis_matrix, to_blender_space, y_up_skeleton
from .clip_actions import motion_from_action, write_action
from .keys import action_channels, key_curve, make_fcurve, rewrite_keys, write_object_curves
from .rig_actions import armature_skeleton, rig_motion_from_action, write_pose_action, write_rig_action
from .timing import at_scene_rate, clip_key_frames

__all__ = [
    "bone_matrices", "built_for", "create_armature", "find_armature", "from_rest_pose", "is_motion_tensor_armature",
    "skeleton_fingerprint", "skeleton_from_json", "skeleton_of", "skeleton_to_json",
    "axis_matrix", "to_blender_space", "y_up_skeleton",
    "motion_from_action", "write_action",
    "action_channels", "key_curve", "make_fcurve", "rewrite_keys", "write_object_curves",
    "armature_skeleton", "rig_motion_from_action", "write_pose_action", "write_rig_action",
    "at_scene_rate", "clip_key_frames",
]
