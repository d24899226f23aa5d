"""Analysis: Analyse Clip (projected into the model and classified), Transfer Style, Show Confidence,
Add to Model.  Each ``execute`` runs :mod:`.work.analysis` (imported when it runs)."""

import bpy
from bpy.props import StringProperty

from .scene_change import run_change
from .state import NeedsModel


class MOTION_TENSOR_OT_analyse_clip(NeedsModel, bpy.types.Operator):
    """Project the active clip into the model: how much of each actor, style, ... it is, and the nearest"""

    bl_idname = "motion_tensor.analyse_clip"
    bl_label = "Analyse Clip"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        from .work import analysis
        return run_change(self, context, "Cannot analyse the clip", analysis.analyse_clip)


class MOTION_TENSOR_OT_transfer_style(NeedsModel, bpy.types.Operator):
    """The active clip in the sliders' style (or other modes): a new Action with its own timing, at the scene's rate"""

    bl_idname = "motion_tensor.transfer_style"
    bl_label = "Transfer Style"
    bl_options = {'REGISTER', 'UNDO'}

    modes: StringProperty(name="Modes", default="style",
                          description="Natural modes (space-separated) that take the sliders' weights; "
                                      "the others keep the clip's own")
    action_name: StringProperty(name="Action Name", options={'SKIP_SAVE'},
                                description="Name of the new Action (default: clip and weights)")

    def execute(self, context):
        from .work import analysis
        return run_change(self, context, "Cannot transfer the style", analysis.transfer_style)


class MOTION_TENSOR_OT_show_confidence(NeedsModel, bpy.types.Operator):
    """Key the estimated error of the sliders' synthesis per frame (degrees) on the target's custom property"""

    bl_idname = "motion_tensor.show_confidence"
    bl_label = "Show Confidence"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        from .work import analysis
        return run_change(self, context, "Cannot estimate the confidence", analysis.show_confidence)


class MOTION_TENSOR_OT_add_to_model(NeedsModel, bpy.types.Operator):
    """Fold the active clip into the model in its labels' cell, without rebuilding it"""

    bl_idname = "motion_tensor.add_to_model"
    bl_label = "Add to Model"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        from .work import analysis
        return run_change(self, context, "Cannot add the clip to the model", analysis.add_to_model)


classes = (MOTION_TENSOR_OT_analyse_clip, MOTION_TENSOR_OT_transfer_style, MOTION_TENSOR_OT_add_to_model,
           MOTION_TENSOR_OT_show_confidence)
