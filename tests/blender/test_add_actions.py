"""Add Actions (issue 26 §1): any armature's Actions as clips, from Blender's own BVH and FBX importers.

Every file here is written from ../shared/mocap clips by our code (``save_bvh``) or by Blender's
exporters, then read back by Blender's importers, as a user's library would reach the scene.
"""

import bpy
import numpy as np
import pytest


def _written_as_bvh(registered, scene, folder):
    """Each of the built scene's clips as a BVH file (the core's writer), ``{clip name: path}``."""
    bridge, core = registered.operators.bridge, registered.motion_tensor
    paths = {}
    for clip in scene.motion_tensor.clips:
        motion = bridge.motion_from_action(clip.armature, clip.action, name=clip.name)
        paths[clip.name] = folder / f"{clip.name}.bvh"
        core.save_bvh(motion, paths[clip.name])
    return paths


def _blender_bvh(path):
    """``path`` opened with Blender's BVH importer at the file's rate: the armature it makes."""
    assert bpy.ops.import_anim.bvh(filepath=str(path), update_scene_fps=True) == {'FINISHED'}
    return bpy.context.view_layer.objects.active


def _halved_ranks(settings):
    """Every mode at half its size (at least 1): the model's E_total at full rank is 0."""
    for item in settings.mode_ranks:
        item.rank = max(1, item.maximum // 2)
    return settings.e_total


def _labels(clips):
    return {c.name: (c.actor, c.style, c.repetition) for c in clips}


@pytest.fixture
def library(scene, registered, tmp_path):
    """The built scene's figures and clips, and its clips written as BVH files."""
    settings = scene.motion_tensor
    built = {"shape": settings.tensor_shape, "e_total": _halved_ranks(settings), "labels": _labels(settings.clips),
             "frames": {c.name: c.frames for c in settings.clips}}
    return built, _written_as_bvh(registered, scene, tmp_path)


def test_clips_opened_by_blenders_bvh_importer_build_the_same_model(library):
    built, paths = library
    bpy.ops.wm.read_homefile(use_empty=True)
    for name, path in paths.items():
        rig = _blender_bvh(path)
        assert bpy.ops.motion_tensor.add_actions(armature=rig.name) == {'FINISHED'}
    settings = bpy.context.scene.motion_tensor
    assert _labels(settings.clips) == built["labels"]       # from the Actions' names, as from the files
    assert {c.name: c.frames for c in settings.clips} == built["frames"]
    assert all(c.source_action == c.name and c.source_armature for c in settings.clips)
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    _halved_ranks(settings)
    print(f"imported: {built['shape']} E_total {built['e_total']:.4f}; Blender's BVH importer + Add Actions: "
          f"{settings.tensor_shape} E_total {settings.e_total:.4f}")
    assert settings.tensor_shape == built["shape"]
    assert abs(settings.e_total / built["e_total"] - 1.0) <= 0.02


def _in_centimetres_y_up(rig):
    """``rig`` made a centimetre, Y-up rig standing where it stood: its bones and location keys x100 and
    turned -90 deg about X, its object scaled 0.01 and turned back (as a Mixamo FBX import has it)."""
    from mathutils import Matrix
    turn = Matrix.Rotation(-np.pi / 2, 4, 'X')
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode='EDIT')
    bones = rig.data.edit_bones
    placed = [(turn @ bone.matrix, 100.0 * bone.length) for bone in bones]
    for bone, (matrix, length) in zip(bones, placed):
        bone.use_connect = False
        matrix.translation *= 100.0
        bone.matrix = matrix     # the roll turned with the bone: keys, in each bone's frame, still hold
        bone.length = length
    bpy.ops.object.mode_set(mode='OBJECT')
    action = rig.animation_data.action
    channels = action.layers[0].strips[0].channelbag(rig.animation_data.action_slot) \
        if bpy.app.version >= (4, 4, 0) else action
    for fcurve in channels.fcurves:
        if fcurve.data_path.endswith(".location"):
            for key in fcurve.keyframe_points:
                key.co[1] *= 100.0
                key.handle_left[1] *= 100.0
                key.handle_right[1] *= 100.0
    rig.rotation_euler = (np.pi / 2, 0.0, 0.0)
    rig.scale = (0.01, 0.01, 0.01)
    return rig


def _world_points(registered, clip):
    """``(F, J, 3)`` joint positions (metres, Blender's axes) of a clip as its Action keys it."""
    bridge = registered.operators.bridge
    motion = bridge.motion_from_action(clip.armature, clip.action)
    return bridge.to_blender_space(motion.positions(), motion.skeleton.up_axis), motion.skeleton.names


def test_an_armature_from_blenders_fbx_importer_adds_with_its_frames_labels_and_pose(library, registered,
                                                                                      tmp_path):
    built, paths = library
    name = "HDM_bd_grabHighR_001_120"
    original = bpy.context.scene.motion_tensor.clips[name]
    points, joints = _world_points(registered, original)
    bpy.ops.wm.read_homefile(use_empty=True)
    rig = _in_centimetres_y_up(_blender_bvh(paths[name]))
    bpy.context.scene.frame_end = int(rig.animation_data.action.frame_range[1])  # the exporter bakes the range
    fbx = tmp_path / f"{name}.fbx"
    rig.select_set(True)
    assert bpy.ops.export_scene.fbx(filepath=str(fbx), use_selection=True, object_types={'ARMATURE'},
                                    bake_anim=True, bake_anim_use_all_actions=False,
                                    bake_anim_use_nla_strips=False) == {'FINISHED'}
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.context.scene.render.fps = 120
    assert bpy.ops.import_scene.fbx(filepath=str(fbx)) == {'FINISHED'}
    imported = next(o for o in bpy.context.scene.objects if o.type == 'ARMATURE')
    action = imported.animation_data.action
    print(f"FBX import: {imported.name!r} scale {tuple(round(s, 4) for s in imported.scale)}, rotation "
          f"{tuple(round(np.degrees(a), 1) for a in imported.rotation_euler)}, Action {action.name!r}")
    assert bpy.ops.motion_tensor.add_actions(armature=imported.name) == {'FINISHED'}
    clip = bpy.context.scene.motion_tensor.clips[-1]
    assert clip.frames == built["frames"][name]
    assert (clip.actor, clip.style, clip.repetition) == built["labels"][name]
    assert (clip.source_armature, clip.source_action) == (imported.name, action.name)
    # the clip poses its joints where Blender shows the imported rig's bones (the exporter's curve
    # simplification moves them up to ~1 cm from the original: Blender's own loss, not the clip's)
    again, again_joints = _world_points(registered, clip)
    assert set(joints) <= set(again_joints)  # and the exporter's leaf bones ("lfoot_end")
    frames = np.arange(1, clip.frames + 1, 10)
    first = int(action.frame_range[0])  # the importer starts the keys at frame 2 (its Animation Offset)
    shown = np.empty((len(frames), len(joints), 3))
    for k, frame in enumerate(frames):
        bpy.context.scene.frame_set(first + int(frame) - 1)
        shown[k] = [imported.matrix_world @ imported.pose.bones[n].head for n in joints]
    error = np.linalg.norm(again[frames - 1][:, [again_joints.index(n) for n in joints]] - shown, axis=-1).max()
    lost = np.linalg.norm(shown - points[frames - 1], axis=-1).max()
    size = np.ptp(points.reshape(-1, 3), axis=0).max()
    print(f"clip vs Blender's pose of the FBX rig: {1000 * error:.4f} mm; FBX round trip itself: {1000 * lost:.2f} mm")
    assert error <= 100 * np.finfo(np.float32).eps * size


def test_all_takes_the_nla_strips_and_a_bad_name_leaves_the_scene_as_it_was(library):
    _, paths = library
    bpy.ops.wm.read_homefile(use_empty=True)
    rig = _blender_bvh(paths["HDM_bd_grabHighR_001_120"])
    mine = rig.animation_data.action
    copy = mine.copy()
    copy.name = "HDM_bd_grabHighR_002_120"
    track = rig.animation_data.nla_tracks.new()
    strip = track.strips.new(copy.name, 1, copy)
    if bpy.app.version >= (4, 4, 0):
        strip.action_slot = copy.slots[0]
    settings = bpy.context.scene.motion_tensor
    objects, actions = len(bpy.data.objects), len(bpy.data.actions)
    with pytest.raises(RuntimeError, match="no Action 'Nope'"):
        bpy.ops.motion_tensor.add_actions(armature=rig.name, actions=f"{mine.name}, Nope")
    assert (len(settings.clips), len(bpy.data.objects), len(bpy.data.actions)) == (0, objects, actions)
    assert bpy.ops.motion_tensor.add_actions(armature=rig.name, actions="ALL") == {'FINISHED'}
    assert sorted(c.name for c in settings.clips) == sorted([mine.name, copy.name])
    assert [(c.actor, c.style, c.repetition) for c in settings.clips] in (
        [("bd", "grabHighR", "1"), ("bd", "grabHighR", "2")], [("bd", "grabHighR", "2"), ("bd", "grabHighR", "1")])
    # adding again refreshes the clips, labels kept: no new clip, Action or armature
    settings.clips[0].style = "grab"
    objects, actions = len(bpy.data.objects), len(bpy.data.actions)
    assert bpy.ops.motion_tensor.add_actions(armature=rig.name, actions="ALL") == {'FINISHED'}
    assert (len(settings.clips), len(bpy.data.objects), len(bpy.data.actions)) == (2, objects, actions)
    assert settings.clips[0].style == "grab"


def test_files_and_actions_build_together(library, registered):
    """bk's takes as Actions (Blender's axes, Z up) beside bd's files (the ASF's, Y up): the Actions'
    clips are retargeted onto the reference's skeleton, never mixed in as rotations in other axes."""
    built, paths = library
    scene = bpy.context.scene
    settings = scene.motion_tensor
    registered.operators.clip_list.remove_clips(scene, [i for i, c in enumerate(settings.clips) if c.actor == "bk"])
    for name in [n for n, labels in built["labels"].items() if labels[0] == "bk"]:
        rig = _blender_bvh(paths[name])
        assert bpy.ops.motion_tensor.add_actions(armature=rig.name) == {'FINISHED'}
    added = sorted(c.name for c in settings.clips if c.source_action)
    assert len(added) == 4 and len(settings.clips) == 8
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    tensor = registered.operators.packed_model.scene_model(scene).tensor
    e_total = _halved_ranks(settings)
    print(f"4 files + 4 Actions: {settings.tensor_shape} E_total {e_total:.4f} (all files {built['e_total']:.4f})")
    assert settings.tensor_shape == built["shape"]
    assert sorted(tensor.reference["retargeted"]) == added
