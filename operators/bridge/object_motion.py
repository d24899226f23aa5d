"""Root motion on the armature object: a :class:`~motion_tensor.root_motion.RootMotion`'s travel and
heading keyed as the object's own location and rotation, beside its bones' keys in one Action.

Per frame the object's transform is ``base @ [R(t) | t(t)]``: the transform it had before (``base``,
its ``matrix_basis``, kept on the Action as :data:`~..names.OBJECT_BASE_PROPERTY`) composed with the
split's object transform, turned from the skeleton's axes into Blender's (:func:`.axes.axis_matrix`)
and in the armature's units, so that the bones' pose in the world is the unsplit motion's.  Keying a
motion without object travel on an object an earlier Action moved puts the object back at its base:
Blender would leave it wherever that Action's last evaluated frame had it.
"""

from __future__ import annotations

import numpy as np
from mathutils import Matrix

from ...motion_tensor.root_motion import root_motion
from ...motion_tensor.rotations import make_continuous, matrix_to_quat, quat_conjugate, quat_multiply
from ..names import OBJECT_BASE_PROPERTY, OBJECT_TRANSFORMS_GROUP
from .axes import axis_matrix
from .clip_actions import write_action
from .keys import action_channels, frame_keys, make_fcurve, rewrite_keys
from .rig_actions import rotation_curves


def object_base(obj) -> np.ndarray:
    """``(4, 4)`` the object's transform without root motion: the base the Action it shows recorded
    when it keyed the object's travel, else its current ``matrix_basis``."""
    shown = obj.animation_data.action if obj.animation_data else None
    if shown is not None and OBJECT_BASE_PROPERTY in shown:
        return np.array(shown[OBJECT_BASE_PROPERTY], dtype=float).reshape(4, 4)
    return np.array(obj.matrix_basis, dtype=float)


def object_transform(split, base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(location (F, 3), rotation (F, 4) w-first)`` of the object per frame for ``split``'s object
    transform (skeleton axes, armature units) on ``base`` (see the module notes)."""
    axes = axis_matrix(split.motion.skeleton.up_axis)
    turn_axes = matrix_to_quat(axes)
    turns = quat_multiply(quat_multiply(turn_axes, split.object_rotation), quat_conjugate(turn_axes))
    linear = base[:3, :3]
    base_turn = matrix_to_quat(linear / np.linalg.norm(linear, axis=0))
    location = (split.object_translation @ axes.T) @ linear.T + base[:3, 3]
    return location, make_continuous(quat_multiply(base_turn, turns), axis=0)


def key_object_motion(obj, action, split, base: np.ndarray) -> None:
    """Key ``split``'s object travel and heading (``'OBJECT'`` root motion) on ``obj`` in ``action``,
    or, for a split without one, put ``obj`` back at ``base``."""
    if split.mode != "OBJECT":
        obj.matrix_basis = Matrix(base.tolist())
        action.pop(OBJECT_BASE_PROPERTY, None)
        return
    location, rotation = object_transform(split, base)
    prop, rotation_values = rotation_curves(obj.rotation_mode, rotation)
    channels, _ = action_channels(action, create=True)
    keys = frame_keys(len(location))
    for path, values in (("location", location), (prop, rotation_values)):
        for index, column in enumerate(values.T):
            keys[:, 1] = column
            fcurve = channels.fcurves.find(path, index=index)
            if fcurve is None:
                make_fcurve(channels, path, index, OBJECT_TRANSFORMS_GROUP, keys)
            else:
                rewrite_keys(fcurve, keys)
    action[OBJECT_BASE_PROPERTY] = base.ravel().tolist()
    action.update_tag(refresh={'TIME'})


def split_on_clip_armature(obj, action, motion, mode: str):
    """``motion``, keyed on ``obj`` (an armature MotionTensor made) in ``action`` by
    :func:`.clip_actions.write_action`, with its root motion split by ``mode``
    (:func:`~motion_tensor.root_motion.root_motion`): the bones' keys rewritten in place by it (the
    Action's other curves kept), the object's travel keyed or the object put back at its base.
    Returns the :class:`~motion_tensor.root_motion.RootMotion`."""
    base = object_base(obj)
    split = root_motion(motion, mode)
    if mode != "KEEP":
        write_action(obj, split.motion, action=action)
    key_object_motion(obj, action, split, base)
    return split


def root_motion_clause(mode: str) -> str:
    """A report's words for a root motion mode ('' for 'KEEP', today's behaviour)."""
    return {"KEEP": "", "IN_PLACE": ", in place (horizontal travel removed)",
            "OBJECT": ", travel and heading keyed on the object"}[mode]
