"""Retarget: a clip or the synthesized motion on the user's own armature, and its bone map presets.

The source is an armature MotionTensor made (a clip's, or the synthesis
target), its Action read at the scene's frame rate (resampled when it was keyed
at another, :func:`.bridge.at_scene_rate`), so the retarget's keys play at its
speed too; the target any armature, prepared by :mod:`.user_rig` (its skeleton,
the panel's bone map, the retargeted motion and its keys): a plain rig (Rigify's
human metarig included) is keyed on its mapped bones, a generated Rigify rig on
its FK controls with the limbs switched to FK (:mod:`.rigify`).  The operator
reports which bones took the keys and why.

With Live on and a retarget target set, :func:`follow_synthesis` (called by
the live path of :mod:`.synthesis`) rewrites the target's live retarget
Action in place on every slider change; the rig's skeleton, the map's plan
(cached by the core) and the model's cell contacts are made once.  A generated
Rigify rig is not followed live: its keys are solved by evaluating the rig, a
few seconds for a clip, so Retarget is pressed again after the sliders moved.
"""

from __future__ import annotations

import re

import bpy
from bpy.props import BoolProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from . import rigify
from .packed_model import has_model
from .scene_change import EXTEND_SCENE_RANGE, SceneChange, fit_scene_range, output_path
from .user_rig import armature, feet_summary, found_map, metres_per_unit, retargeted, rig_skeleton, store_map, \
    stored_map, synthesis_contacts, write_keys

#: Action custom property marking the Action the live sliders rewrite on a retarget target.
LIVE_RETARGET_PROPERTY = "motion_tensor_live_retarget"


def _is_synthesis(scene, source) -> bool:
    return source == scene.motion_tensor.target and has_model(scene)


# --- live ---------------------------------------------------------------------------------------------

def follow_synthesis(scene, motion) -> None:
    """The live path's retarget: key the freshly synthesized ``motion`` on the retarget target.

    Property updates cannot report, so a failure is printed and the Action stays as it was.  A
    generated Rigify rig is left alone (see the module notes; Retarget's report says so).
    """
    settings = scene.motion_tensor
    target, source = settings.retarget.target, settings.target
    if target is None or source is None or target == source or rigify.is_generated_rig(target):
        return
    try:
        skeleton = rig_skeleton(target)
        pairs = stored_map(scene, source, target)
        if pairs is None:
            found = found_map(motion.skeleton, skeleton, target)
            pairs = found.pairs
            store_map(scene, source, target, pairs, found.how)
        result, _, _ = retargeted(motion, skeleton, pairs, synthesis_contacts(scene, motion),
                                  settings.retarget.fix_feet, measure=False,
                                  metres_per_unit=metres_per_unit(scene, target))
        shown = target.animation_data.action if target.animation_data else None
        action = shown if shown is not None and shown.get(LIVE_RETARGET_PROPERTY) == target.name else None
        action, _ = write_keys(bpy.context.view_layer, target, result, pairs,
                               f"{source.name} Live -> {target.name}", action)
        action[LIVE_RETARGET_PROPERTY] = target.name
    except (ValueError, LookupError) as error:
        print(f"MotionTensor: live retarget onto {target.name} failed: {error}")


# --- operators ------------------------------------------------------------------------------------------

def default_source(context) -> str:
    """The synthesis target, else the active clip's armature, else ''."""
    settings = context.scene.motion_tensor
    if settings.target is not None:
        return settings.target.name
    clips = settings.clips
    if 0 <= settings.active_clip_index < len(clips) and clips[settings.active_clip_index].armature:
        return clips[settings.active_clip_index].armature.name
    return ""


def _target_name(operator, context) -> str:
    if operator.target:
        return operator.target
    chosen = context.scene.motion_tensor.retarget.target
    return chosen.name if chosen is not None else ""


#: Blender keeps a name to 63 bytes (its 64-byte buffers end in a terminator) and cuts what is longer.
NAME_BYTES = 63


def shortened_name(text: str, limit: int = NAME_BYTES) -> str:
    """``text`` within ``limit`` bytes of UTF-8: whole if it fits, else cut after a word with "…"
    (spaces, underscores, hyphens and dots end words), not mid-word as Blender would."""
    if len(text.encode()) <= limit:
        return text
    room = text.encode()[:limit - len("…".encode())].decode(errors="ignore")
    # where a word ends: before a separator, up to the one just past the room
    ends = [match.start() for match in re.finditer(r"[\s_.-]", text[:len(room) + 1]) if match.start() > 0]
    cut = room[:ends[-1]] if ends and ends[-1] >= len(room) // 2 else room  # a long word: cut inside it
    return cut.rstrip(" _.-") + "…"


def _add_strip(animation, action, slot, name: str):
    """A new top NLA track named ``name`` playing ``action`` through ``slot`` (4.4+; None: legacy)."""
    track = animation.nla_tracks.new()
    track.name = shortened_name(name)
    strip = track.strips.new(track.name, int(action.frame_range[0]), action)
    if slot is not None:
        strip.action_slot = slot
    return track


def _push_to_nla(target, action, name: str, previous, previous_slot) -> str:
    """Make ``action`` the strip that plays on ``target``: the user's ``previous`` Action (with the slot
    it played through) goes into a track of its own below it, and no active Action overrides the
    strips.  Returns a clause for the report."""
    from . import bridge
    animation = target.animation_data
    below = ""
    if previous is not None and previous != action:
        kept = _add_strip(animation, previous, previous_slot, previous.name)
        below = f", above {previous.name!r} in track {kept.name!r}"
    track = _add_strip(animation, action, bridge.action_channels(action)[1], name)
    animation.action = None
    return f"; pushed to NLA track {track.name!r}{below}"


def playing_action(obj):
    """The Action ``obj`` shows: the active one, else the top NLA track's (after Push to NLA)."""
    animation = obj.animation_data
    if animation is None:
        return None
    if animation.action is not None:
        return animation.action
    strips = [strip for track in animation.nla_tracks if not track.mute for strip in track.strips
              if strip.action is not None]
    return strips[-1].action if strips else None


class MOTION_TENSOR_OT_retarget(bpy.types.Operator):
    """Retarget the source armature's motion onto your own armature as a new Action"""

    bl_idname = "motion_tensor.retarget"
    bl_label = "Retarget"
    bl_options = {'REGISTER', 'UNDO'}

    source: StringProperty(name="Source", description="Armature whose motion is retargeted (default: the "
                                                      "synthesis target, else the active clip's armature)")
    target: StringProperty(name="Target", description="Your armature (default: the Retarget panel's)")
    fix_feet: BoolProperty(name="Fix Feet", default=True,
                           description="Hold each foot where it lands while in contact (the source's contacts)")
    use_nla: BoolProperty(name="Push to NLA", default=False,
                          description="Add the result as an NLA strip instead of replacing the active action")
    match_scene_timing: BoolProperty(**EXTEND_SCENE_RANGE)

    def execute(self, context):
        from . import bridge
        scene = context.scene
        with SceneChange(self, context, "Cannot retarget") as change:
            source = armature(self.source or default_source(context), "source")
            target = armature(_target_name(self, context), "target")
            if target == source:
                raise ValueError(f"source and target are both {target.name!r}")
            shown = source.animation_data.action if source.animation_data else None
            motion = bridge.at_scene_rate(bridge.motion_from_action(source, shown), scene)
            skeleton = rig_skeleton(target)
            pairs = stored_map(scene, source, target)
            how = None
            if pairs is None:
                found = found_map(motion.skeleton, skeleton, target)
                pairs, how = found.pairs, found.how
            contacts = synthesis_contacts(scene, motion, shown) if _is_synthesis(scene, source) else None
            units = metres_per_unit(scene, target)
            result, before, after = retargeted(motion, skeleton, pairs, contacts, self.fix_feet,
                                               metres_per_unit=units)
            previous = target.animation_data.action if target.animation_data else None
            previous_slot = getattr(target.animation_data, "action_slot", None) if previous is not None else None
            name = shortened_name(f"{motion.name} -> {target.name}")
            window_manager = context.window_manager
            window_manager.progress_begin(0, 1)
            try:
                action, keyed = write_keys(context.view_layer, target, result, pairs, name,
                                           progress=window_manager.progress_update)
            finally:
                window_manager.progress_end()
            pushed = _push_to_nla(target, action, name, previous, previous_slot) if self.use_nla else ""
            if how is not None:
                store_map(scene, source, target, pairs, how)
            settings = scene.motion_tensor.retarget
            settings.target = target
            # The panel shows what an onlooker sees (motion_quality), never the fix's own contacts.
            feet = feet_summary(before, after, units)
            settings.skate_before, settings.skate_after = (q.toe_speed_low or 0.0 for q in (before, after))
            settings.feet_summary = feet
            live = "; the live sliders do not follow a generated rig: Retarget again after moving them" \
                if rigify.is_generated_rig(target) and _is_synthesis(scene, source) else ""
            self.report({'INFO'}, f"Retargeted {motion.n_frames} frames onto {target.name} as {action.name!r}"
                                  f" ({len(pairs)} bones mapped, {keyed}; {feet}"
                                  f"{live}{pushed})")
            fit_scene_range(self, scene, action)
        return change.result


class MOTION_TENSOR_OT_find_bone_map(bpy.types.Operator):
    """Pair the source armature's joints with the target's bones (names, then the rig's shape)"""

    bl_idname = "motion_tensor.find_bone_map"
    bl_label = "Find Bone Map"
    bl_options = {'REGISTER', 'UNDO'}

    source: StringProperty(name="Source", description="Default: the synthesis target, else the active clip's")
    target: StringProperty(name="Target", description="Default: the Retarget panel's")

    def execute(self, context):
        from . import bridge
        from ..motion_tensor.retarget import find_bone_map
        with SceneChange(self, context, "Cannot map the bones") as change:
            source = armature(self.source or default_source(context), "source")
            target = armature(_target_name(self, context), "target")
            found = find_bone_map(bridge.skeleton_of(source), rig_skeleton(target))
            store_map(context.scene, source, target, found.pairs, found.how)
            context.scene.motion_tensor.retarget.target = target
            self.report({'INFO'}, f"{len(found.pairs)} joints mapped onto {target.name}; unmapped: "
                                  f"{', '.join(found.unmapped_source) or 'none'}")
        return change.result


class MOTION_TENSOR_OT_load_bone_map(bpy.types.Operator, ImportHelper):
    """Load a bone map preset (JSON) for the source armature and the retarget target"""

    bl_idname = "motion_tensor.load_bone_map"
    bl_label = "Load Bone Map"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".json"
    filter_glob: StringProperty(default="*.json", options={'HIDDEN'})
    source: StringProperty(name="Source", description="Default: the synthesis target, else the active clip's")
    target: StringProperty(name="Target", description="Default: the Retarget panel's")

    def execute(self, context):
        from . import bridge
        from ..motion_tensor.retarget import load_bone_map
        with SceneChange(self, context, "Cannot load the bone map") as change:
            source = armature(self.source or default_source(context), "source")
            target = armature(_target_name(self, context), "target")
            pairs = load_bone_map(bpy.path.abspath(self.filepath), source=bridge.skeleton_of(source),
                                  target=rig_skeleton(target))
            store_map(context.scene, source, target, pairs)
            context.scene.motion_tensor.retarget.target = target
            self.report({'INFO'}, f"Loaded {len(pairs)} bone pairs from {self.filepath}")
        return change.result


class MOTION_TENSOR_OT_save_bone_map(bpy.types.Operator, ExportHelper):
    """Save the Retarget panel's bone map as a JSON preset"""

    bl_idname = "motion_tensor.save_bone_map"
    bl_label = "Save Bone Map"
    bl_options = {'REGISTER'}

    filename_ext = ".json"
    filter_glob: StringProperty(default="*.json", options={'HIDDEN'})

    def execute(self, context):
        from . import bridge
        from ..motion_tensor.retarget import save_bone_map
        settings = context.scene.motion_tensor.retarget
        with SceneChange(self, context, "Cannot save the bone map") as change:
            if not len(settings.bone_map) or settings.target is None:
                raise ValueError("no bone map to save: Find Bone Map or Retarget first")
            source = next((o for o in bpy.data.objects if o.type == 'ARMATURE'
                           and o.data.get(bridge.SKELETON_ID_PROPERTY) == settings.map_source), None)
            if source is None:
                raise LookupError("the source armature of the bone map is no longer in the file")
            path = output_path(self.filepath, ".json")
            pairs = {p.name: p.target_bone for p in settings.bone_map if p.target_bone}
            save_bone_map(pairs, path, source=bridge.skeleton_of(source), target=rig_skeleton(settings.target))
            self.report({'INFO'}, f"Saved {len(pairs)} bone pairs to {path}")
        return change.result


class MOTION_TENSOR_OT_export_retarget_bvh(bpy.types.Operator, ExportHelper):
    """Export the retarget target's Action as a BVH file (the rig's body bones, as Retarget keys them)"""

    bl_idname = "motion_tensor.export_retarget_bvh"
    bl_label = "Export Retargeted BVH"
    bl_options = {'REGISTER'}

    filename_ext = ".bvh"
    filter_glob: StringProperty(default="*.bvh", options={'HIDDEN'})
    target: StringProperty(name="Target", description="Armature to export (default: the Retarget panel's)")

    def execute(self, context):
        from . import bridge
        from ..motion_tensor.formats.bvh import save_bvh
        from ..motion_tensor.retarget import retarget
        with SceneChange(self, context, "Cannot export the retargeted BVH") as change:
            target = armature(_target_name(self, context), "target")
            if rigify.is_generated_rig(target):
                raise ValueError(f"{target.name!r} is a generated Rigify rig, keyed on its controls, not the "
                                 "bones a BVH holds: export it as FBX, which bakes its deform bones")
            path = output_path(self.filepath, self.filename_ext)
            motion = bridge.rig_motion_from_action(target, rig_skeleton(target), action=playing_action(target))
            # BVH is Y-up: the same rig in those axes, the motion carried over by the core's retarget
            y_up = bridge.y_up_skeleton(motion.skeleton)
            motion = retarget(motion, y_up, {name: name for name in y_up.names})
            save_bvh(motion, path)
            self.report({'INFO'}, f"Wrote {motion.n_frames} frames of {motion.name!r} to {path}")
        return change.result


classes = (MOTION_TENSOR_OT_retarget, MOTION_TENSOR_OT_export_retarget_bvh, MOTION_TENSOR_OT_find_bone_map, MOTION_TENSOR_OT_load_bone_map,
           MOTION_TENSOR_OT_save_bone_map)
