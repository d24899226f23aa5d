"""Blender panels of MotionTensor (draw only): the "Motion Tensor" tab of the 3D View sidebar."""

import bpy

from . import sidebar

classes = sidebar.classes


def register():
    for cls in classes:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
