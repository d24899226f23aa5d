"""Clip files: Import Mocap Clips (BVH, or AMC with their ASF skeleton) and Export BVH.

The work (reading through the core's format table, keying every captured frame at its time, the clip list) is
:mod:`.work.clips`'s, imported by ``execute`` when it runs, so that registering stays cheap.
Every operator runs headless (``bpy.ops.motion_tensor.import_clips(filepath=...)`` from a
``blender --background`` script or the ``bpy`` module): none needs an area.
"""

import bpy
from bpy.props import BoolProperty, CollectionProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from .scene_change import file_kind, run_change
from .state import NeedsClipArmature


class MOTION_TENSOR_OT_import_clips(bpy.types.Operator, ImportHelper):
    """Import motion-capture clips (BVH, or AMC with their ASF skeleton): one Action per clip, every
    captured frame keyed at its time on the scene's timeline, so that it plays at its speed"""

    bl_idname = "motion_tensor.import_clips"
    bl_label = "Import Mocap Clips"
    bl_options = {'REGISTER', 'UNDO'}

    filter_glob: StringProperty(options={'HIDDEN'})
    files: CollectionProperty(type=bpy.types.OperatorFileListElement, options={'HIDDEN', 'SKIP_SAVE'})
    directory: StringProperty(subtype='DIR_PATH', options={'HIDDEN', 'SKIP_SAVE'})
    asf_path: StringProperty(
        name="ASF Skeleton", subtype='FILE_PATH',
        description="Skeleton of the AMC clips; when empty it is found by name "
                    "(HDM_<actor>.asf beside the clips or in ../asf, <subject>.asf for CMU)")
    skip_bad_files: BoolProperty(
        name="Skip Bad Files", default=False,
        description="Import the readable files and warn about the others, instead of cancelling")
    use_clip_frame_rate: BoolProperty(
        name="Use Clip Frame Rate", default=False,
        description="Key each captured frame on a whole frame and set the scene's frame rate to the clip's, "
                    "instead of keying it at its time on the scene's timeline (between frames when the "
                    "rates differ)")
    update_scene_duration: BoolProperty(
        name="Update Scene Duration", default=False,
        description="Set the scene's frame range to the longest imported clip")

    def execute(self, context):
        from .work import clips
        return run_change(self, context, "Cannot import", clips.import_clips)

    def invoke(self, context, event):
        from ..motion_tensor.formats import clip_file_filter
        self.filter_glob = clip_file_filter()  # the core's format table, read when the browser opens
        return super().invoke(context, event)


class MOTION_TENSOR_OT_export_bvh(NeedsClipArmature, file_kind(".bvh"), bpy.types.Operator, ExportHelper):
    """Export the active MotionTensor armature's Action as a BVH file"""

    bl_idname = "motion_tensor.export_bvh"
    bl_label = "Export BVH"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        from .work import clips
        return run_change(self, context, f"Cannot export {context.view_layer.objects.active.name}", clips.export_bvh)


def menu_import(self, context):
    self.layout.operator(MOTION_TENSOR_OT_import_clips.bl_idname,
                         text="Mocap Clips for MotionTensor")


def menu_export(self, context):
    self.layout.operator(MOTION_TENSOR_OT_export_bvh.bl_idname, text="MotionTensor Clip (.bvh)")


classes = (
    MOTION_TENSOR_OT_import_clips,
    MOTION_TENSOR_OT_export_bvh,
)


def register():
    bpy.types.TOPBAR_MT_file_import.append(menu_import)
    bpy.types.TOPBAR_MT_file_export.append(menu_export)


def unregister():
    bpy.types.TOPBAR_MT_file_export.remove(menu_export)
    bpy.types.TOPBAR_MT_file_import.remove(menu_import)
