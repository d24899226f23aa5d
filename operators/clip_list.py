"""The clip list: labels, and removing clips (with the Actions and armatures only they use)."""

import bpy
from bpy.props import IntProperty, StringProperty

from .scene_change import SceneChange, remove_armature


def _target_clips(scene, clip_index: int):
    clips = scene.motion_tensor.clips
    if clip_index >= 0:
        return [clips[clip_index]] if clip_index < len(clips) else []
    selected = [c for c in clips if c.select]
    if selected:
        return selected
    active = scene.motion_tensor.active_clip_index
    return [clips[active]] if 0 <= active < len(clips) else []


class MOTION_TENSOR_OT_set_labels(bpy.types.Operator):
    """Set actor, style and repetition labels of the selected clips (empty fields stay unchanged)"""

    bl_idname = "motion_tensor.set_labels"
    bl_label = "Set Clip Labels"
    bl_options = {'REGISTER', 'UNDO'}

    clip_index: IntProperty(
        name="Clip", default=-1, min=-1,
        description="Index of the clip to label; -1 labels the selected clips (or the active one)")
    actor: StringProperty(name="Actor")
    style: StringProperty(name="Style")
    repetition: StringProperty(name="Repetition")

    def invoke(self, context, event):
        clips = _target_clips(context.scene, self.clip_index)
        if clips:
            self.actor, self.style, self.repetition = clips[0].actor, clips[0].style, clips[0].repetition
        return context.window_manager.invoke_props_dialog(self)

    def execute(self, context):
        with SceneChange(self, context, "Cannot label") as change:
            clips = _target_clips(context.scene, self.clip_index)
            if not clips:
                raise LookupError("no clip to label: select clips or give clip_index")
            for clip in clips:
                for label in ("actor", "style", "repetition"):
                    value = getattr(self, label).strip()
                    if value:
                        setattr(clip, label, value)
            self.report({'INFO'}, f"Labelled {len(clips)} clip(s)")
        return change.result


def _alive(block, collection) -> bool:
    """Whether ``block`` is still in ``collection`` (False for None, or a data-block already removed)."""
    try:
        return block is not None and collection.get(block.name) == block
    except ReferenceError:  # removed through another clip or by a build replacing it
        return False


def remove_clips(scene, indices) -> int:
    """Remove the clips at ``indices`` from the list, with their Actions and the armatures no
    remaining clip uses; returns how many were removed.

    Clips share armatures (one per skeleton), and an armature may be gone already (a build or a
    comparison replaced it): each data-block is removed once, and only while it exists.
    """
    clips = scene.motion_tensor.clips
    doomed = sorted(set(indices), reverse=True)
    actions = [clips[i].action for i in doomed]
    armatures = {a.as_pointer(): a for a in (clips[i].armature for i in doomed) if _alive(a, bpy.data.objects)}
    for i in doomed:
        clips.remove(i)
    kept = {c.armature.as_pointer() for c in clips if _alive(c.armature, bpy.data.objects)}
    for action in actions:
        if _alive(action, bpy.data.actions):
            bpy.data.actions.remove(action)
    for pointer, armature in armatures.items():
        if pointer not in kept and _alive(armature, bpy.data.objects):
            remove_armature(armature)
    scene.motion_tensor.active_clip_index = min(scene.motion_tensor.active_clip_index, max(len(clips) - 1, 0))
    return len(doomed)


class MOTION_TENSOR_OT_remove_clip(bpy.types.Operator):
    """Remove a clip from the list, with its Action (and its armature when no other clip uses it)"""

    bl_idname = "motion_tensor.remove_clip"
    bl_label = "Remove Clip"
    bl_options = {'REGISTER', 'UNDO'}

    clip_index: IntProperty(name="Clip", default=-1, min=-1,
                            description="Index of the clip to remove; -1: the active clip")

    def execute(self, context):
        with SceneChange(self, context, "Cannot remove the clip") as change:
            clips = context.scene.motion_tensor.clips
            index = context.scene.motion_tensor.active_clip_index if self.clip_index < 0 else self.clip_index
            if not 0 <= index < len(clips):
                raise LookupError(f"clip index {index} is out of range for {len(clips)} clips")
            name = clips[index].name
            remove_clips(context.scene, [index])
            self.report({'INFO'}, f"Removed {name}")
        return change.result


class MOTION_TENSOR_OT_clear_clips(bpy.types.Operator):
    """Remove every clip from the list, with their Actions and armatures"""

    bl_idname = "motion_tensor.clear_clips"
    bl_label = "Clear Clips"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        with SceneChange(self, context, "Cannot clear the clips") as change:
            removed = remove_clips(context.scene, range(len(context.scene.motion_tensor.clips)))
            self.report({'INFO'}, f"Removed {removed} clip(s)")
        return change.result


classes = (MOTION_TENSOR_OT_set_labels, MOTION_TENSOR_OT_remove_clip, MOTION_TENSOR_OT_clear_clips)
