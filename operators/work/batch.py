"""Batch Retarget: every clip file of a folder (or the files given) onto the user's rig, one Action per
file, and with an output folder one FBX per file.

The core does each file's work (:func:`~motion_tensor.batch.retarget_files`: read, bone map found
for its skeleton, retarget with the feet fixed, root motion split) in metres; each result is keyed
at the scene's rate in the rig's units on the bones its map pairs (:func:`..retarget.keying.key_retarget`,
a generated Rigify rig on its controls), the object's travel for ``'OBJECT'``
(:mod:`..bridge.object_motion`).  A file the core cannot read or retarget, or whose keys or FBX cannot
be written, is skipped and named in the one summary, its Action removed: none is left half-written.
The target plays what it played before when the batch is done; the FBX exporter bakes each Action
at the scene's frame rate over its own frames (the scene's range is put back after each file).
"""

from __future__ import annotations

import os

import bpy

from ...motion_tensor.batch import retarget_files
from ...motion_tensor.formats import clip_paths
from ...motion_tensor.root_motion import root_motion
from ..bridge.object_motion import key_object_motion, object_base
from ..bridge.timing import at_scene_rate
from ..retarget.keying import key_retarget, shortened_name
from ..retarget.targets import in_metres, metres_per_unit, target_of, target_skeleton
from ..scene_change import REFUSALS, action_frames, error_text, output_location


def _paths(operator) -> list:
    """The operator's files in ``directory``, else every clip file of ``directory``."""
    if not operator.directory:
        raise ValueError("no folder given: set 'directory' (and 'files' to take only some of its files)")
    folder = os.path.abspath(bpy.path.abspath(operator.directory))
    names = [f.name for f in operator.files if f.name]
    if not names and not os.path.isdir(folder):
        raise LookupError(f"there is no folder {folder}")
    paths = clip_paths([os.path.join(folder, n) for n in names] if names else folder)
    if not paths:
        raise LookupError(f"{folder} holds no clip files")
    return paths


def _output_folder(operator) -> str | None:
    if not operator.output.strip():
        return None
    path, _ = output_location(operator.output)
    os.makedirs(path, exist_ok=True)
    return path


def batch_retarget(operator, context) -> None:
    """Batch Retarget: the operator's files onto its target, one Action (and FBX) per file, one summary."""
    scene = context.scene
    target = target_of(operator, context)
    paths = _paths(operator)
    output = _output_folder(operator)
    skeleton = target_skeleton(target)
    units = metres_per_unit(scene, target)
    animation = target.animation_data
    previous = animation.action if animation else None
    previous_slot = getattr(animation, "action_slot", None) if previous is not None else None
    base = object_base(target)
    window_manager = context.window_manager if context.window is not None else None
    if window_manager is not None:
        window_manager.progress_begin(0, len(paths))
    retargeted, skipped = [], []
    try:
        items = retarget_files(paths, in_metres(skeleton, units), fix_feet=operator.fix_feet,
                               root_motion=operator.root_motion)
        for done, item in enumerate(items, 1):
            if item.skipped:
                skipped.append(item.reason)
            else:
                try:
                    action = _keyed(context, target, item, skeleton, units, base)
                except REFUSALS as error:
                    skipped.append(f"{item.path.name}: {error_text(error)}")
                    continue
                try:
                    if output is not None:
                        _export_fbx(context, target, action, os.path.join(output, item.path.stem + ".fbx"))
                except (*REFUSALS, RuntimeError) as error:  # bpy.ops reports an exporter's failure so
                    bpy.data.actions.remove(action)
                    skipped.append(f"{item.path.name}: the FBX could not be written: {error_text(error)}")
                    continue
                retargeted.append(action.name)
            if window_manager is not None:
                window_manager.progress_update(done)
    finally:
        if window_manager is not None:
            window_manager.progress_end()
        _put_back(target, previous, previous_slot, base)
    if not retargeted:
        raise ValueError(f"none of the {len(paths)} files could be retargeted onto {target.name}: "
                         + "; ".join(skipped))
    operator.report({'INFO'}, f"Retargeted {len(retargeted)} of {len(paths)} files onto {target.name}"
                              + (f" (FBX in {output})" if output else "") + f": {', '.join(retargeted)}"
                              + (f"; skipped {len(skipped)}: {'; '.join(skipped)}" if skipped else ""))


def _keyed(context, target, item, skeleton, units: float, base):
    """``item``'s result keyed on ``target`` at the scene's rate in the rig's units: a new Action."""
    split = item.result
    # Resampled whole (the object's travel with it), then split again at the scene's rate.
    world = at_scene_rate(split.in_world(), context.scene)
    world = world.copy(skeleton=skeleton, root_translation=world.root_translation / units)
    keyed = root_motion(world, "OBJECT" if split.mode == "OBJECT" else "KEEP")
    name = shortened_name(f"{item.path.stem} -> {target.name}")
    action, _ = key_retarget(context.view_layer, target, keyed.motion, item.bone_map, name)
    try:
        key_object_motion(target, action, keyed, base)
    except BaseException:
        bpy.data.actions.remove(action)
        raise
    return action


def _put_back(target, previous, previous_slot, base) -> None:
    """The target plays what it played before the batch, where it stood."""
    animation = target.animation_data
    if animation is not None:
        animation.action = previous
        if previous is not None and previous_slot is not None:
            animation.action_slot = previous_slot
    target.matrix_basis = type(target.matrix_basis)(base.tolist())


def _export_fbx(context, target, action, path: str) -> None:
    """``target`` alone, playing ``action``, as an FBX file at ``path``, baked over the Action's frames
    at the scene's rate; written beside and moved into place, so a failure leaves no partial file."""
    scene, view_layer = context.scene, context.view_layer
    saved = (scene.frame_start, scene.frame_end, view_layer.objects.active,
             [o for o in view_layer.objects if o.select_get()])
    partial = path + ".partial.fbx"
    try:
        scene.frame_start, scene.frame_end = action_frames(action)
        for obj in saved[3]:
            obj.select_set(False)
        target.select_set(True)
        view_layer.objects.active = target
        bpy.ops.export_scene.fbx(filepath=partial, use_selection=True, object_types={'ARMATURE'},
                                 bake_anim=True, bake_anim_use_all_actions=False,
                                 bake_anim_use_nla_strips=False, add_leaf_bones=False)
        os.replace(partial, path)
    finally:
        if os.path.exists(partial):
            os.remove(partial)
        scene.frame_start, scene.frame_end, view_layer.objects.active, selected = saved
        target.select_set(False)
        for obj in selected:
            obj.select_set(True)
