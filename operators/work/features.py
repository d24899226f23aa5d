"""Show Physics Features: a clip's centre of mass as an animated Empty, with its acceleration."""

from __future__ import annotations

import bpy

from ...motion_tensor.physics import center_of_mass, com_acceleration
from ..bridge.armature import active_clip_armature
from ..bridge.axes import to_blender_space
from ..bridge.clip_actions import motion_from_action
from ..bridge.keys import write_object_curves
from ..names import COM_ACCELERATION_PROPERTIES


def show_features(operator, context) -> None:
    """The active clip's centre of mass as an Empty parented to its armature (so the COM follows
    wherever the armature is placed), its acceleration per Blender axis as custom-property curves."""
    obj = active_clip_armature(context)
    action = obj.animation_data.action
    motion = motion_from_action(obj)
    up_axis = motion.skeleton.up_axis
    com = to_blender_space(center_of_mass(motion).body, up_axis)
    acceleration = to_blender_space(com_acceleration(motion), up_axis)
    name = f"{action.name} COM"
    empty = bpy.data.objects.get(name)
    if empty is None or empty.type != 'EMPTY':
        empty = bpy.data.objects.new(name, None)
        empty.empty_display_type = 'SPHERE'
        empty.empty_display_size = 0.05
        (context.collection or context.scene.collection).objects.link(empty)
    empty.parent = obj
    empty.matrix_parent_inverse.identity()
    for prop, values in zip(COM_ACCELERATION_PROPERTIES, acceleration.T):
        empty[prop] = 0.0
        empty.id_properties_ui(prop).update(description="Centre-of-mass acceleration (m/s^2)",
                                            subtype='ACCELERATION')
    curves = [("location", i, "Center of Mass", com[:, i]) for i in range(3)]
    curves += [(f'["{prop}"]', 0, "COM Acceleration", values)
               for prop, values in zip(COM_ACCELERATION_PROPERTIES, acceleration.T)]
    previous = empty.animation_data.action if empty.animation_data else None
    write_object_curves(empty, curves, motion.fps, action=previous, name=f"{action.name} features")
    operator.report({'INFO'}, f"{name}: {motion.n_frames} frames of centre of mass and acceleration; "
                              f"lowest vertical acceleration {acceleration[:, 2].min():.2f} m/s^2")
