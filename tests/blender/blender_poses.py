"""Poses as Blender evaluates them, for comparing with the core's kinematics."""

import bpy
import numpy as np


def evaluated_heads(obj, frames, subframe: float = 0.0):
    """World positions (len(frames), J, 3) of the pose-bone heads, evaluated by Blender at ``frames``
    (whole) plus ``subframe`` (0 <= subframe < 1)."""
    scene = bpy.context.scene
    out = []
    for frame in frames:
        scene.frame_set(int(frame), subframe=subframe)
        evaluated = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
        matrix = np.array(evaluated.matrix_world)
        heads = np.array([b.head for b in evaluated.pose.bones])
        out.append(heads @ matrix[:3, :3].T + matrix[:3, 3])
    return np.array(out)
