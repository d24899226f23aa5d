"""What the Retarget panel's operators do: Retarget, Find/Load/Save Bone Map, Export Retargeted BVH.

The source is an armature MotionTensor made (a clip's, or the synthesis target), its Action read
at the scene's frame rate (resampled when it was keyed at another), so the retarget's keys play at
its speed too; the target any armature (:mod:`..retarget.targets`).  Retarget reports which bones took the
keys and why, and the feet as an onlooker sees them.
"""

from __future__ import annotations

import bpy

from ...motion_tensor.formats.bvh import save_bvh
from ...motion_tensor.retarget import find_bone_map, load_bone_map, retarget, save_bone_map
from ...motion_tensor.root_motion import root_motion
from ..bridge.armature import skeleton_of
from ..bridge.axes import y_up_skeleton
from ..bridge.clip_actions import motion_from_action
from ..bridge.object_motion import key_object_motion, object_base, root_motion_clause
from ..bridge.rig_actions import rig_motion_from_action
from ..bridge.timing import at_scene_rate
from ..retarget import rigify
from ..retarget.bone_maps import map_for, source_of_map, store_map
from ..retarget.keying import key_retarget, keyed_summary, push_to_nla, shortened_name
from ..retarget.targets import is_synthesis, metres_per_unit, playing_action, source_of, target_of, target_skeleton
from ..retarget.transfer import feet_summary, retargeted, synthesis_contacts
from ..scene_change import fit_scene_range, output_path
from .synthesis import shown_synthesis


def retarget_onto(operator, context) -> None:
    """Retarget: the source armature's motion onto the target as a new Action (or NLA strip)."""
    scene = context.scene
    source, target = source_of(operator, context), target_of(operator, context)
    if target == source:
        raise ValueError(f"source and target are both {target.name!r}")
    shown = source.animation_data.action if source.animation_data else None
    motion = at_scene_rate(motion_from_action(source, shown), scene)
    skeleton = target_skeleton(target)
    pairs, how = map_for(scene, source, target, motion.skeleton, skeleton)
    contacts = synthesis_contacts(shown_synthesis(scene, motion, shown)) if is_synthesis(scene, source) else None
    units = metres_per_unit(scene, target)
    result, before, after = retargeted(motion, skeleton, pairs, contacts, operator.fix_feet, metres_per_unit=units)
    previous = target.animation_data.action if target.animation_data else None
    previous_slot = getattr(target.animation_data, "action_slot", None) if previous is not None else None
    name = shortened_name(f"{motion.name} -> {target.name}")
    base = object_base(target)  # before the new Action plays: where the object stands without root motion
    split = root_motion(result, operator.root_motion)
    action, keyed = key_retarget(context.view_layer, target, split.motion, pairs, name,
                                 rigify_ik=operator.rigify_ik)
    key_object_motion(target, action, split, base)
    pushed = push_to_nla(target, action, name, previous, previous_slot) if operator.use_nla else ""
    if how is not None:
        store_map(scene, source, target, pairs, how)
    settings = scene.motion_tensor.retarget
    settings.target = target
    # The panel shows what an onlooker sees (motion_quality), never the fix's own contacts.
    feet = feet_summary(before, after, units)
    settings.rigify_ik = operator.rigify_ik  # what the live sliders key the rig with
    settings.skate_before, settings.skate_after = (q.toe_speed_low or 0.0 for q in (before, after))
    settings.feet_summary = feet
    operator.report({'INFO'}, f"Retargeted {motion.n_frames} frames onto {target.name} as {action.name!r}"
                              f" ({len(pairs)} bones mapped, {keyed_summary(keyed)}; {feet}{pushed})"
                              + root_motion_clause(operator.root_motion))
    fit_scene_range(operator, scene, action)


def find_map(operator, context) -> None:
    """Find Bone Map: the core's pairs of the source's joints and the target's bones, in the panel."""
    source, target = source_of(operator, context), target_of(operator, context)
    found = find_bone_map(skeleton_of(source), target_skeleton(target))
    store_map(context.scene, source, target, found.pairs, found.how)
    context.scene.motion_tensor.retarget.target = target
    operator.report({'INFO'}, f"{len(found.pairs)} joints mapped onto {target.name}; unmapped: "
                              f"{', '.join(found.unmapped_source) or 'none'}")


def load_map(operator, context) -> None:
    """Load Bone Map: a JSON preset for the source and target, in the panel."""
    source, target = source_of(operator, context), target_of(operator, context)
    pairs = load_bone_map(bpy.path.abspath(operator.filepath), source=skeleton_of(source),
                          target=target_skeleton(target))
    store_map(context.scene, source, target, pairs)
    context.scene.motion_tensor.retarget.target = target
    operator.report({'INFO'}, f"Loaded {len(pairs)} bone pairs from {operator.filepath}")


def save_map(operator, context) -> None:
    """Save Bone Map: the panel's pairs as a JSON preset."""
    settings = context.scene.motion_tensor.retarget
    if not len(settings.bone_map) or settings.target is None:
        raise ValueError("no bone map to save: Find Bone Map or Retarget first")
    source = source_of_map(context.scene)
    if source is None:
        raise LookupError("the source armature of the bone map is no longer in the file")
    path = output_path(operator.filepath, ".json")
    pairs = {p.name: p.target_bone for p in settings.bone_map if p.target_bone}
    save_bone_map(pairs, path, source=skeleton_of(source), target=target_skeleton(settings.target))
    operator.report({'INFO'}, f"Saved {len(pairs)} bone pairs to {path}")


def export_bvh(operator, context) -> None:
    """Export Retargeted BVH: the target's playing Action on its body bones, as Retarget keys them."""
    target = target_of(operator, context)
    if rigify.is_generated_rig(target):
        raise ValueError(f"{target.name!r} is a generated Rigify rig, keyed on its controls, not the "
                         "bones a BVH holds: export it as FBX, which bakes its deform bones")
    path = output_path(operator.filepath, operator.filename_ext)
    motion = rig_motion_from_action(target, target_skeleton(target), action=playing_action(target))
    # BVH is Y-up: the same rig in those axes, the motion carried over by the core's retarget
    y_up = y_up_skeleton(motion.skeleton)
    motion = retarget(motion, y_up, {name: name for name in y_up.names})
    save_bvh(motion, path)
    operator.report({'INFO'}, f"Wrote {motion.n_frames} frames of {motion.name!r} to {path}")
