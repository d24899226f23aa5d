"""Add Actions: clips from any armature's Actions (Blender's FBX and BVH importers', Mixamo's, keyed
by hand).  ``execute`` runs :mod:`.work.actions` (imported when it runs); it runs headless."""

import bpy
from bpy.props import StringProperty

from .scene_change import run_change


class MOTION_TENSOR_OT_add_actions(bpy.types.Operator):
    """Add an armature's Actions as clips (its active Action, the Actions named, or ALL made for it)"""

    bl_idname = "motion_tensor.add_actions"
    bl_label = "Add Actions as Clips"
    bl_options = {'REGISTER', 'UNDO'}

    armature: StringProperty(name="Armature", description="Armature whose Actions become clips "
                                                          "(default: the active object)")
    actions: StringProperty(name="Actions", description="Empty: the armature's active Action; Action names "
                                                        "separated by commas; or ALL: every Action made for "
                                                        "the armature, its NLA strips' included")

    def execute(self, context):
        from .work import actions
        return run_change(self, context, "Cannot add the Actions", actions.add_actions)


classes = (MOTION_TENSOR_OT_add_actions,)
