"""Blender operators of MotionTensor, one module per user task, and the scene state they share.

The operator modules (:mod:`.clips`, :mod:`.actions`, :mod:`.clip_list`, :mod:`.features`, :mod:`.model`,
:mod:`.synthesis`, :mod:`.compare`, :mod:`.rating`, :mod:`.analysis`, :mod:`.retargeting`, :mod:`.batch`)
import only ``bpy``, :mod:`.names`, :mod:`.state` and :mod:`.scene_change`; each ``execute``
imports the module of :mod:`.work` that does its work when it runs, as
io_anim_bvh does, so registering imports no core.  Below the work: :mod:`.bridge` (the one
converter between core Motions and armatures/Actions), :mod:`.render`, :mod:`.packed_model` (the
model in the .blend) and :mod:`.scene_change` (all or nothing); :mod:`.names` at the bottom.
"""

import bpy

from . import (
    actions, analysis, batch, clip_list, clips, compare, features, model, packed_model, rating, retargeting, state,
    synthesis,
)

classes = (state.classes + clips.classes + actions.classes + clip_list.classes + features.classes + model.classes
           + synthesis.classes + compare.classes + rating.classes + retargeting.classes + batch.classes
           + analysis.classes)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    state.register()
    packed_model.register()
    clips.register()


def unregister():
    clips.unregister()
    packed_model.unregister()
    state.unregister()
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
