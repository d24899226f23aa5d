"""The model: Build Model from the scene's clips, Save Model to a model file, Load Model.

Each ``execute`` runs :mod:`.work.model` (imported when it runs).
"""

import bpy
from bpy.props import BoolProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from .scene_change import MATCH_SCENE_TIMING, file_kind, run_change
from .state import NeedsModel


class MOTION_TENSOR_OT_build_model(bpy.types.Operator):
    """Build the motion model from the scene's included clips: preprocess,
    time-warp to the reference, stack the tensor and decompose it by N-mode SVD"""

    bl_idname = "motion_tensor.build_model"
    bl_label = "Build Model"
    bl_options = {'REGISTER', 'UNDO'}

    match_scene_timing: BoolProperty(**MATCH_SCENE_TIMING)

    def execute(self, context):
        from .work import model
        return run_change(self, context, "Cannot build the model", model.build_model)


class MOTION_TENSOR_OT_save_model(NeedsModel, file_kind(".npz"), bpy.types.Operator, ExportHelper):
    """Save the scene's motion model as a .npz model file"""

    bl_idname = "motion_tensor.save_model"
    bl_label = "Save Model"
    bl_options = {'REGISTER'}

    def execute(self, context):
        from .work import model
        return run_change(self, context, "Cannot save the model", model.save_model)


class MOTION_TENSOR_OT_load_model(file_kind(".npz"), bpy.types.Operator, ImportHelper):
    """Load a .npz model file into the scene (packed into the .blend), with its sliders"""

    bl_idname = "motion_tensor.load_model"
    bl_label = "Load Model"
    bl_options = {'REGISTER', 'UNDO'}

    match_scene_timing: BoolProperty(**MATCH_SCENE_TIMING)

    def execute(self, context):
        from .work import model
        return run_change(self, context, f"Cannot load the model {bpy.path.abspath(self.filepath)}",
                          model.load_model_file)


classes = (
    MOTION_TENSOR_OT_build_model,
    MOTION_TENSOR_OT_save_model,
    MOTION_TENSOR_OT_load_model,
)
