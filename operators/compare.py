"""Compare: a clip beside its reconstruction at reduced ranks, Clear Comparison, Render Comparison.

Each ``execute`` runs :mod:`.work.compare` (imported when it runs).
"""

import bpy
from bpy.props import BoolProperty, IntProperty, StringProperty

from .scene_change import BLEND_RELATIVE, MATCH_SCENE_TIMING, OpensFileBrowser, run_change
from .state import NeedsModel


class MOTION_TENSOR_OT_compare(NeedsModel, bpy.types.Operator):
    """Show a clip and its reconstruction at reduced ranks side by side (or overlaid), with E_mot"""

    bl_idname = "motion_tensor.compare"
    bl_label = "Compare"
    bl_options = {'REGISTER', 'UNDO'}

    clip_index: IntProperty(name="Clip", default=-1, min=-1,
                            description="Index of the clip in the clip list; -1: the active clip")
    ranks: StringProperty(name="Ranks", options={'SKIP_SAVE'},
                          description="Ranks such as 'frame=30 dof=26'; empty: the Compare panel's "
                                      "ranks (modes not named keep full rank)")
    match_scene_timing: BoolProperty(**MATCH_SCENE_TIMING)

    def execute(self, context):
        from .work import compare
        return run_change(self, context, "Cannot compare", compare.compare)


class MOTION_TENSOR_OT_clear_comparison(bpy.types.Operator):
    """Remove the comparison: its armatures, boxes, Actions and captions"""

    bl_idname = "motion_tensor.clear_comparison"
    bl_label = "Clear Comparison"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        from .work import compare
        return run_change(self, context, "Cannot clear the comparison", compare.clear)


class MOTION_TENSOR_OT_render_comparison(NeedsModel, OpensFileBrowser, bpy.types.Operator):
    """Render the comparison: H.264 video of the whole clip (.mp4), a PNG sequence (a folder), or
    original | reconstruction | synthesis as still panels (.png, one row per frame)"""

    bl_idname = "motion_tensor.render_comparison"
    bl_label = "Render Comparison"
    # Undoable: stills with no synthesis shown yet make the target armature and its Action.
    bl_options = {'REGISTER', 'UNDO'}

    filepath: StringProperty(name="File", subtype='FILE_PATH', default="//comparison.png",
                             options=BLEND_RELATIVE,
                             description="Video (.mp4), still panels (.png) or a folder for a PNG sequence "
                                         "(// is the saved .blend's folder)")
    frames: StringProperty(name="Frames", default="",
                           description="Still panels: frames to render, e.g. '1 40 80'; empty: the current "
                                       "frame (videos and sequences show the whole clip)")
    resolution: IntProperty(name="Panel Size", default=360, min=64, max=4096,
                            description="Height of the picture (and width of each still panel), pixels")

    def execute(self, context):
        from .work import compare
        return run_change(self, context, "Cannot render the comparison", compare.render_comparison)


classes = (
    MOTION_TENSOR_OT_compare,
    MOTION_TENSOR_OT_clear_comparison,
    MOTION_TENSOR_OT_render_comparison,
)
