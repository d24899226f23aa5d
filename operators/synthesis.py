"""Synthesize: a motion from the sliders' weights on the target armature.

``execute`` runs :mod:`.work.synthesis` (imported when it runs); the live path behind the sliders
starts at the update callbacks of :mod:`.state`.
"""

import bpy
from bpy.props import BoolProperty, EnumProperty, StringProperty

from .scene_change import EXTEND_SCENE_RANGE, ROOT_MOTION, run_change
from .state import NeedsModel


class MOTION_TENSOR_OT_synthesize(NeedsModel, bpy.types.Operator):
    """Synthesize a motion from the sliders' weights as a new Action on the target armature"""

    bl_idname = "motion_tensor.synthesize"
    bl_label = "Synthesize"
    bl_options = {'REGISTER', 'UNDO'}

    weights: StringProperty(
        name="Weights", options={'SKIP_SAVE'},
        description='Optional JSON such as {"style": {"grabHighR": 0.5, "depositFloorR": 0.5}} or '
                    '{"style": [0.5, 0.5]} (one weight per entry, in slider order): sets these sliders '
                    'first (entries of a named mode not given get 0)')
    action_name: StringProperty(name="Action Name", options={'SKIP_SAVE'},
                                description="Name of the new Action (default: after the weights)")
    root_motion: EnumProperty(**ROOT_MOTION)
    match_scene_timing: BoolProperty(**EXTEND_SCENE_RANGE)

    def execute(self, context):
        from .work import synthesis
        return run_change(self, context, "Cannot synthesize", synthesis.synthesize)


classes = (MOTION_TENSOR_OT_synthesize,)
