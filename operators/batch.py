"""Batch Retarget: a folder of clip files onto your rig in one go (one Action per file, optionally one
FBX per file).  ``execute`` runs :mod:`.work.batch` (imported when it runs); it runs headless."""

import bpy
from bpy.props import BoolProperty, CollectionProperty, EnumProperty, StringProperty

from .scene_change import BLEND_RELATIVE, ROOT_MOTION, OpensFileBrowser, run_change


class MOTION_TENSOR_OT_batch_retarget(OpensFileBrowser, bpy.types.Operator):
    """Retarget every clip file of a folder (or the files chosen) onto your armature: one Action per file
    named '<file> -> <target>', and with an output folder one FBX per file"""

    bl_idname = "motion_tensor.batch_retarget"
    bl_label = "Batch Retarget"
    bl_options = {'REGISTER', 'UNDO'}

    directory: StringProperty(name="Folder", subtype='DIR_PATH', options=BLEND_RELATIVE,
                              description="Folder of clip files (BVH, ASF/AMC), searched with its subfolders")
    files: CollectionProperty(type=bpy.types.OperatorFileListElement, options={'HIDDEN', 'SKIP_SAVE'},
                              description="Only these files of the folder (default: all its clip files)")
    target: StringProperty(name="Target", description="Your armature (default: the Retarget panel's)")
    output: StringProperty(name="FBX Folder", subtype='DIR_PATH', options=BLEND_RELATIVE,
                           description="Write one FBX per file here (only the target, baked at the scene's "
                                       "frame rate); empty: Actions only")
    fix_feet: BoolProperty(name="Fix Feet", default=True,
                           description="Hold each foot where it lands while in contact")
    root_motion: EnumProperty(**ROOT_MOTION)

    def execute(self, context):
        from .work import batch
        return run_change(self, context, "Cannot batch retarget", batch.batch_retarget)


classes = (MOTION_TENSOR_OT_batch_retarget,)
