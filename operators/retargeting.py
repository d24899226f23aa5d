"""Retargeting: the Retarget panel's operators, a clip or the synthesized motion on the user's own
armature, and its bone map presets.  Each ``execute`` runs :mod:`.work.retarget` (imported when it
runs), which uses :mod:`.retarget`."""

import bpy
from bpy.props import BoolProperty, EnumProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from .scene_change import EXTEND_SCENE_RANGE, ROOT_MOTION, file_kind, run_change


class _BetweenArmatures:
    """Operator mixin: the source armature (MotionTensor's) and the target (the user's) that Retarget
    and a bone map go between (``work.retarget`` resolves both the same way for all three)."""

    source: StringProperty(name="Source", description="MotionTensor's armature whose motion is retargeted "
                                                      "(default: the synthesis target, else the active "
                                                      "clip's armature)")
    target: StringProperty(name="Target", description="Your armature (default: the Retarget panel's)")


class MOTION_TENSOR_OT_retarget(_BetweenArmatures, bpy.types.Operator):
    """Retarget the source armature's motion onto your own armature as a new Action"""

    bl_idname = "motion_tensor.retarget"
    bl_label = "Retarget"
    bl_options = {'REGISTER', 'UNDO'}

    fix_feet: BoolProperty(name="Fix Feet", default=True,
                           description="Hold each foot where it lands while in contact (the source's contacts)")
    rigify_ik: BoolProperty(name="Rigify IK", default=False,
                            description="On a generated Rigify rig, key the legs and arms in IK (foot and hand "
                                        "IK controls, pole targets, IK/FK switch to IK); off: FK")
    use_nla: BoolProperty(name="Push to NLA", default=False,
                          description="Add the result as an NLA strip instead of replacing the active action")
    root_motion: EnumProperty(**ROOT_MOTION)
    match_scene_timing: BoolProperty(**EXTEND_SCENE_RANGE)

    def execute(self, context):
        from .work import retarget
        return run_change(self, context, "Cannot retarget", retarget.retarget_onto)


class MOTION_TENSOR_OT_find_bone_map(_BetweenArmatures, bpy.types.Operator):
    """Pair the source armature's joints with the target's bones (names, then the rig's shape)"""

    bl_idname = "motion_tensor.find_bone_map"
    bl_label = "Find Bone Map"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        from .work import retarget
        return run_change(self, context, "Cannot map the bones", retarget.find_map)


class MOTION_TENSOR_OT_load_bone_map(_BetweenArmatures, file_kind(".json"), bpy.types.Operator, ImportHelper):
    """Load a bone map preset (JSON) for the source armature and the retarget target"""

    bl_idname = "motion_tensor.load_bone_map"
    bl_label = "Load Bone Map"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        from .work import retarget
        return run_change(self, context, "Cannot load the bone map", retarget.load_map)


class MOTION_TENSOR_OT_save_bone_map(file_kind(".json"), bpy.types.Operator, ExportHelper):
    """Save the Retarget panel's bone map as a JSON preset"""

    bl_idname = "motion_tensor.save_bone_map"
    bl_label = "Save Bone Map"
    bl_options = {'REGISTER'}

    def execute(self, context):
        from .work import retarget
        return run_change(self, context, "Cannot save the bone map", retarget.save_map)


class MOTION_TENSOR_OT_export_retarget_bvh(file_kind(".bvh"), bpy.types.Operator, ExportHelper):
    """Export the retarget target's Action as a BVH file (the rig's body bones, as Retarget keys them)"""

    bl_idname = "motion_tensor.export_retarget_bvh"
    bl_label = "Export Retargeted BVH"
    bl_options = {'REGISTER'}

    target: StringProperty(name="Target", description="Armature to export (default: the Retarget panel's)")

    def execute(self, context):
        from .work import retarget
        return run_change(self, context, "Cannot export the retargeted BVH", retarget.export_bvh)


classes = (MOTION_TENSOR_OT_retarget, MOTION_TENSOR_OT_export_retarget_bvh, MOTION_TENSOR_OT_find_bone_map,
           MOTION_TENSOR_OT_load_bone_map, MOTION_TENSOR_OT_save_bone_map)
