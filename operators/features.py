"""Show the physics features of a clip: its centre of mass as an animated Empty, with its acceleration."""

import bpy

from .scene_change import run_change
from .state import NeedsClipArmature


class MOTION_TENSOR_OT_show_features(NeedsClipArmature, bpy.types.Operator):
    """Show the whole-body centre of mass as an animated Empty, with its acceleration as F-curves.

    In the Graph Editor the Empty's com_acceleration_z curve is the paper's
    Figure 1: flight phases sit at -9.81 m/s^2.
    """

    bl_idname = "motion_tensor.show_features"
    bl_label = "Show Physics Features"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        from .work import features
        action = context.view_layer.objects.active.animation_data.action  # the poll's clip armature
        return run_change(self, context, f"Cannot compute features of {action.name}", features.show_features)


classes = (MOTION_TENSOR_OT_show_features,)
