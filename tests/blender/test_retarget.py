"""Retargeting onto the user's rig (issue 14 §3): a clip and the live synthesis onto Rigify's metarig,
bone map presets, NLA, FBX round trip, and bad input refused with the scene unchanged."""

import importlib
import json

import bpy
import numpy as np
import pytest

CLIP = ("grabHighR", "HDM_bd_grabHighR_001_120.amc")
#: (source bone, metarig bone): thigh, shin, upper arm, forearm of both sides.
LIMBS = [(f"{s}femur", f"thigh.{S}") for s, S in (("l", "L"), ("r", "R"))] \
    + [(f"{s}tibia", f"shin.{S}") for s, S in (("l", "L"), ("r", "R"))] \
    + [(f"{s}humerus", f"upper_arm.{S}") for s, S in (("l", "L"), ("r", "R"))] \
    + [(f"{s}radius", f"forearm.{S}") for s, S in (("l", "L"), ("r", "R"))]


def add_metarig():
    import addon_utils
    addon_utils.enable("rigify", default_set=True)
    assert bpy.ops.object.armature_human_metarig_add() == {'FINISHED'}
    return bpy.context.object


@pytest.fixture
def clip_and_rig(clean_scene, mocap_dir):
    style, name = CLIP
    assert bpy.ops.motion_tensor.import_clips(
        directory=str(mocap_dir / "hdm05" / "cut_amc" / style), files=[{"name": name}]) == {'FINISHED'}
    source = clean_scene.motion_tensor.clips[0].armature
    return source, add_metarig()


def bone_directions(obj, bones, frames) -> np.ndarray:
    """``(F, B, 3)`` world directions (head -> tail) of evaluated pose bones."""
    out = np.empty((len(frames), len(bones), 3))
    for f, frame in enumerate(frames):
        bpy.context.scene.frame_set(frame)
        world = np.array(obj.matrix_world)
        for b, name in enumerate(bones):
            bone = obj.pose.bones[name]
            out[f, b] = world[:3, :3] @ (np.array(bone.tail) - np.array(bone.head))
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def limb_angles(source, target, frames, limbs=LIMBS) -> np.ndarray:
    """Degrees between the source's and the target's limb directions, per frame and limb."""
    a = bone_directions(source, [s for s, _ in limbs], frames)
    b = bone_directions(target, [t for _, t in limbs], frames)
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=-1), -1.0, 1.0)))


def frames_of(action, step=7):
    start, end = (int(round(x)) for x in action.frame_range)
    return range(start, end + 1, step)


def test_a_clip_onto_the_metarig_points_its_limbs_the_same_way(clip_and_rig):
    source, rig = clip_and_rig
    actions = len(bpy.data.actions)
    assert bpy.ops.motion_tensor.retarget(source=source.name, target=rig.name, fix_feet=False) == {'FINISHED'}
    assert len(bpy.data.actions) == actions + 1
    action = rig.animation_data.action
    assert action.name == f"{source.animation_data.action.name} -> {rig.name}"
    if bpy.app.version >= (4, 4, 0):
        assert rig.animation_data.action_slot is not None and len(action.slots) == 1
    angles = limb_angles(source, rig, frames_of(action))
    print(f"metarig, no fix: median {np.median(angles):.3g} deg, p95 {np.percentile(angles, 95):.3g} deg")
    assert np.median(angles) <= 5.0 and np.percentile(angles, 95) <= 12.0
    # the face rig and other unmapped bones are not keyed
    channels = action.layers[0].strips[0].channelbags[0] if bpy.app.version >= (4, 4, 0) else action
    keyed = {fc.data_path.split('"')[1] for fc in channels.fcurves}
    assert "thigh.L" in keyed and "spine" in keyed and not keyed & {"face", "jaw", "nose"}


def test_fixed_feet_skate_less_and_the_limbs_still_follow(clip_and_rig, registered):
    source, rig = clip_and_rig
    assert bpy.ops.motion_tensor.retarget(source=source.name, target=rig.name) == {'FINISHED'}
    settings = bpy.context.scene.motion_tensor.retarget
    assert settings.target == rig
    # The panel's figures are the independent measure (motion_quality on the source's floor): this
    # grab barely moves its feet (its toes hover 1 cm up, 0.02 m/s), so the fix that puts them on
    # the floor is judged against the source measured alike, scaled by the legs, not against 0.
    core = registered.motion_tensor
    motion = registered.operators.bridge.motion_from_action(source, source.animation_data.action)
    own = core.quality.motion_quality(motion, core.physics.contacts.find_floor(motion)).toe_speed_low
    ratio = ((rig.data.bones["foot.L"].head_local - rig.data.bones["thigh.L"].head_local).length
             / (source.data.bones["lfoot"].head_local - source.data.bones["lfemur"].head_local).length)
    assert settings.skate_after <= 1.2 * own * ratio
    assert settings.feet_summary.startswith("toe speed near the floor ")
    angles = limb_angles(source, rig, frames_of(rig.animation_data.action))
    print(f"metarig, feet fixed: median {np.median(angles):.3g} deg, p95 {np.percentile(angles, 95):.3g} deg")
    assert np.median(angles) <= 5.0 and np.percentile(angles, 95) <= 12.0
    # the panel lists every source joint, the map found pairs the limbs
    pairs = {p.name: p.target_bone for p in settings.bone_map}
    assert {pairs[s] for s, _ in LIMBS} == {t for _, t in LIMBS}


def _users_own_action(rig):
    """An Action of the user's on the rig (keyed from the pose, so 4.4+ gives it its slot): the thighs lifted."""
    for side in "LR":
        bone = rig.pose.bones[f"thigh.{side}"]
        bone.rotation_mode = 'QUATERNION'
        bone.rotation_quaternion = (0.7071, 0.7071, 0.0, 0.0)
        bone.keyframe_insert("rotation_quaternion", frame=1)
    action = rig.animation_data.action
    action.name = "My own pose"
    return action, getattr(rig.animation_data, "action_slot", None)


def test_push_to_nla_plays_the_new_strip_and_keeps_the_users_action_in_its_own(clip_and_rig, tmp_path):
    source, rig = clip_and_rig
    rig.name = "The hero of the second act, rigged for the stage"  # the track name would pass 63 bytes
    mine, my_slot = _users_own_action(rig)
    assert bpy.ops.motion_tensor.retarget(source=source.name, target=rig.name, fix_feet=False,
                                          use_nla=True) == {'FINISHED'}
    animation = rig.animation_data
    assert animation.action is None  # nothing overrides the strips in Replace mode
    tracks = list(animation.nla_tracks)
    assert [[s.action for s in t.strips] for t in tracks][0] == [mine] and len(tracks) == 2
    (kept,), (pushed,) = (list(t.strips) for t in tracks)
    assert tracks[0].name == kept.name == "My own pose"
    if bpy.app.version >= (4, 4, 0):
        assert my_slot is not None and kept.action_slot == my_slot
        assert pushed.action_slot is not None and pushed.action_slot in list(pushed.action.slots)
    full = f"{source.animation_data.action.name} -> {rig.name}"
    assert len(full.encode()) > 63
    for name in (tracks[1].name, pushed.name):
        assert name.endswith("…") and len(name.encode()) <= 63 and full.startswith(name[:-1])
        assert full[len(name) - 1] in " _.-"  # cut where a word ends
    # what plays is the retargeted motion, not the user's lifted thighs
    angles = limb_angles(source, rig, frames_of(pushed.action))
    print(f"after Push to NLA: median {np.median(angles):.3g} deg, p95 {np.percentile(angles, 95):.3g} deg")
    assert np.median(angles) <= 5.0 and np.percentile(angles, 95) <= 12.0
    # the retarget exports as it plays
    assert bpy.ops.motion_tensor.export_retarget_bvh(filepath=str(tmp_path / "pushed.bvh"),
                                                     target=rig.name) == {'FINISHED'}


def test_names_are_shortened_at_a_word(registered):
    shortened_name = registered.operators.retarget.keying.shortened_name
    assert shortened_name("walk -> rig") == "walk -> rig"
    text = "HDM_bd_grabHighR_001_120 retimed to the scene -> The hero of the second act"
    short = shortened_name(text)
    assert short == "HDM_bd_grabHighR_001_120 retimed to the scene -> The hero of…"
    assert len(short.encode()) <= 63
    assert len(shortened_name("é" * 40).encode()) <= 63  # bytes, not characters


def test_a_bone_map_preset_round_trips_and_an_edited_map_is_used(clip_and_rig, tmp_path):
    source, rig = clip_and_rig
    assert bpy.ops.motion_tensor.find_bone_map(source=source.name, target=rig.name) == {'FINISHED'}
    settings = bpy.context.scene.motion_tensor.retarget
    path = tmp_path / "metarig.json"
    assert bpy.ops.motion_tensor.save_bone_map(filepath=str(path)) == {'FINISHED'}
    saved = json.loads(path.read_text())["pairs"]
    assert saved["lhumerus"] == "upper_arm.L"
    for pair in settings.bone_map:
        pair.target_bone = ""
    assert bpy.ops.motion_tensor.load_bone_map(filepath=str(path), source=source.name,
                                               target=rig.name) == {'FINISHED'}
    assert {p.name: p.target_bone for p in settings.bone_map if p.target_bone} == saved
    # an edit of the map: the left arm unmapped, so the metarig's left arm stays at rest
    next(p for p in settings.bone_map if p.name == "lhumerus").target_bone = ""
    assert bpy.ops.motion_tensor.retarget(source=source.name, target=rig.name, fix_feet=False) == {'FINISHED'}
    channels = rig.animation_data.action
    if bpy.app.version >= (4, 4, 0):
        channels = channels.layers[0].strips[0].channelbags[0]
    keyed = {fc.data_path.split('"')[1] for fc in channels.fcurves}
    assert "upper_arm.L" not in keyed and "upper_arm.R" in keyed


def scene_state(scene):
    rig = scene.motion_tensor.retarget
    return (sorted(a.name for a in bpy.data.actions), sorted(o.name for o in bpy.data.objects),
            [(p.name, p.target_bone) for p in rig.bone_map], rig.target, rig.skate_before,
            {o.name: (o.animation_data.action if o.animation_data else None) for o in bpy.data.objects})


def test_bad_input_is_refused_by_name_with_the_scene_unchanged(clip_and_rig, tmp_path):
    source, rig = clip_and_rig
    scene = bpy.context.scene
    mesh = bpy.data.objects.new("NotARig", bpy.data.meshes.new("NotARig"))
    scene.collection.objects.link(mesh)
    stick_data = bpy.data.armatures.new("Stick")
    stick = bpy.data.objects.new("Stick", stick_data)
    scene.collection.objects.link(stick)
    bpy.context.view_layer.objects.active = stick
    bpy.ops.object.mode_set(mode='EDIT')
    bone = stick_data.edit_bones.new("pole")
    bone.tail = (0.0, 0.0, 1.0)
    bpy.ops.object.mode_set(mode='OBJECT')
    corrupt = tmp_path / "corrupt.json"
    corrupt.write_text('{"format": "motion_tensor.bone_map", "version": 1, "pairs": {"lfemur": ')
    before = scene_state(scene)
    refusals = [
        (dict(source=source.name, target="NotARig"), r"target 'NotARig' is a mesh object, not an armature"),
        (dict(source=source.name, target="Missing"), r"there is no object 'Missing'"),
        (dict(source=source.name, target="Stick"), r"cannot map onto 'Stick': no partner for the landmarks"),
    ]
    for arguments, message in refusals:
        with pytest.raises(RuntimeError, match=message):
            bpy.ops.motion_tensor.retarget(**arguments)
        assert scene_state(scene) == before
    with pytest.raises(RuntimeError, match=r"corrupt.json:1: the bone map is not JSON"):
        bpy.ops.motion_tensor.load_bone_map(filepath=str(corrupt), source=source.name, target=rig.name)
    assert scene_state(scene) == before
    # a map naming a bone the rig lacks
    assert bpy.ops.motion_tensor.find_bone_map(source=source.name, target=rig.name) == {'FINISHED'}
    next(p for p in scene.motion_tensor.retarget.bone_map if p.name == "lfemur").target_bone = "thigh.Left"
    before = scene_state(scene)
    with pytest.raises(RuntimeError, match=r"target joints the target skeleton .* lacks: thigh.Left"):
        bpy.ops.motion_tensor.retarget(source=source.name, target=rig.name)
    assert scene_state(scene) == before


def retarget_settings(scene):
    rig = scene.motion_tensor.retarget
    return ([(p.name, p.target_bone, p.how) for p in rig.bone_map], rig.target, rig.map_source,
            rig.map_target, rig.fix_feet, rig.skate_before, rig.skate_after, rig.active_pair_index)


def test_a_retarget_failing_after_it_stored_the_map_puts_the_retarget_settings_back(
        clip_and_rig, registered, monkeypatch):
    source, rig = clip_and_rig
    scene = bpy.context.scene
    assert bpy.ops.motion_tensor.find_bone_map(source=source.name, target=rig.name) == {'FINISHED'}
    settings = scene.motion_tensor.retarget
    next(p for p in settings.bone_map if p.name == "lfemur").target_bone = "thigh.R"
    settings.fix_feet, settings.skate_before, settings.skate_after, settings.active_pair_index = \
        False, 0.25, 0.125, 3
    other = add_metarig()
    before = retarget_settings(scene)
    operators = importlib.import_module(registered.operators.__name__ + ".work.retarget")  # Retarget's work
    store_map = operators.store_map

    def store_then_fail(*arguments, **keywords):
        store_map(*arguments, **keywords)
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(operators, "store_map", store_then_fail)
    with pytest.raises(RuntimeError, match="Cannot retarget: No space left on device"):
        bpy.ops.motion_tensor.retarget(source=source.name, target=other.name)
    assert retarget_settings(scene) == before
    assert settings.target == rig and settings.map_target == rig.name


@pytest.fixture(scope="module")
def generated_blend(extension, tmp_path_factory):
    """A .blend holding the rig Rigify generates from its human metarig (made once: it takes seconds)."""
    bpy.ops.wm.read_homefile(use_empty=True)
    add_metarig()
    assert bpy.ops.pose.rigify_generate() == {'FINISHED'}
    path = tmp_path_factory.mktemp("rigify") / "generated.blend"
    assert bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True) == {'FINISHED'}
    return path


def add_generated_rig(path):
    with bpy.data.libraries.load(str(path)) as (data_from, data_to):
        data_to.objects = ["rig"]
    rig = data_to.objects[0]
    bpy.context.scene.collection.objects.link(rig)
    return rig


#: (source bone, generated rig bone) for the limbs the evaluated DEF bones are compared on.
DEF_LIMBS = [(source, "DEF-" + bone) for source, bone in LIMBS]


def keyed_bones(action) -> set:
    channels = action.layers[0].strips[0].channelbags[0] if bpy.app.version >= (4, 4, 0) else action
    return {fc.data_path.split('"')[1] for fc in channels.fcurves}


def test_a_clip_onto_a_generated_rigify_rig_keys_its_fk_controls(clean_scene, mocap_dir, generated_blend):
    import time
    style, name = CLIP
    assert bpy.ops.motion_tensor.import_clips(
        directory=str(mocap_dir / "hdm05" / "cut_amc" / style), files=[{"name": name}]) == {'FINISHED'}
    source = clean_scene.motion_tensor.clips[0].armature
    rig = add_generated_rig(generated_blend)
    frame = clean_scene.frame_current
    start = time.perf_counter()
    assert bpy.ops.motion_tensor.retarget(source=source.name, target=rig.name, fix_feet=False) == {'FINISHED'}
    seconds = time.perf_counter() - start
    action = rig.animation_data.action
    assert clean_scene.frame_current == frame
    keyed = keyed_bones(action)
    assert {"thigh_fk.L", "shin_fk.R", "foot_fk.L", "upper_arm_fk.R", "forearm_fk.L", "hand_fk.R", "head",
            "torso", "thigh_parent.L", "upper_arm_parent.R"} <= keyed
    assert not {bone for bone in keyed if bone.startswith(("DEF-", "ORG-", "MCH-"))}
    frames = frames_of(action)
    angles = limb_angles(source, rig, frames, DEF_LIMBS)
    print(f"generated rig, {action.frame_range[1]:.0f} frames in {seconds:.1f} s: DEF limbs median "
          f"{np.median(angles):.3g} deg, p95 {np.percentile(angles, 95):.3g} deg")
    assert np.median(angles) <= 5.0 and np.percentile(angles, 95) <= 12.0
    # the hips ride at the source's height times the ratio of leg lengths
    def leg(obj, hip, ankle):
        return (obj.data.bones[ankle].head_local - obj.data.bones[hip].head_local).length
    ratio = leg(rig, "DEF-thigh.L", "DEF-foot.L") / leg(source, "lfemur", "lfoot")
    heights = []
    for obj, hips in ((source, ("lfemur", "rfemur")), (rig, ("DEF-thigh.L", "DEF-thigh.R"))):
        for frame_number in frames:
            clean_scene.frame_set(frame_number)
            heights.append(np.mean([(obj.matrix_world @ obj.pose.bones[b].head).z for b in hips]))
    heights = np.array(heights).reshape(2, -1)
    assert abs(np.median(heights[1] / heights[0]) / ratio - 1.0) < 0.05


def test_live_sliders_update_the_retarget_target(scene, ops):
    rig = add_metarig()
    settings = scene.motion_tensor
    assert bpy.ops.motion_tensor.synthesize(weights='{"style": [0.5, 0.5]}') == {'FINISHED'}
    source = settings.target
    assert bpy.ops.motion_tensor.retarget(target=rig.name) == {'FINISHED'}
    assert bpy.ops.motion_tensor.retarget(target=rig.name) == {'FINISHED'}
    settings.live = True
    style = [w for w in settings.weights if w.mode == "style"]
    style[0].weight, style[1].weight = 1.0, 0.0
    live = rig.animation_data.action
    assert live.get("motion_tensor_live_retarget") == rig.name
    angles = limb_angles(source, rig, frames_of(live, 3))
    style[0].weight, style[1].weight = 0.0, 1.0
    assert rig.animation_data.action == live  # rewritten in place
    moved = limb_angles(source, rig, frames_of(live, 3))
    assert np.median(angles) <= 5.0 and np.median(moved) <= 5.0


def test_live_sliders_derive_the_rig_once_and_again_when_its_map_or_units_change(scene, registered, monkeypatch):
    """The core keeps its retarget plan and foot rig per Skeleton: while the rig, its map and the units
    stand, every slider change hands it the same rig skeleton (in metres, for a rig in centimetres),
    and an edited map or other units are taken at the next change."""
    rig = add_metarig()
    settings = scene.motion_tensor
    assert bpy.ops.motion_tensor.synthesize(weights='{"style": [0.5, 0.5]}') == {'FINISHED'}
    scene.unit_settings.system, scene.unit_settings.scale_length = 'METRIC', 0.01
    assert bpy.ops.motion_tensor.retarget(target=rig.name) == {'FINISHED'}
    transfer = registered.operators.retarget.transfer
    handed, retarget = [], transfer.retarget
    monkeypatch.setattr(transfer, "retarget", lambda motion, skeleton, pairs: handed.append((skeleton, dict(pairs)))
                        or retarget(motion, skeleton, pairs))
    settings.live = True   # a change too
    style = next(w for w in settings.weights if w.mode == "style")
    for weight in (0.6, 0.7):
        style.weight = weight
    first, pairs = handed[0]
    assert len(handed) == 3 and all(skeleton is first for skeleton, _ in handed) and settings.live_note == ""
    unit_bones = registered.operators.retarget.targets.target_skeleton(rig)
    np.testing.assert_allclose(first.offsets, 0.01 * unit_bones.offsets)
    unmapped = next(pair for pair in settings.retarget.bone_map if pair.target_bone)
    unmapped.target_bone = ""
    style.weight = 0.8
    assert unmapped.name in pairs and unmapped.name not in handed[-1][1]
    scene.unit_settings.scale_length = 0.02
    style.weight = 0.9
    np.testing.assert_allclose(handed[-1][0].offsets, 0.02 * unit_bones.offsets)
    assert settings.live_note == "" and rig.animation_data.action.get("motion_tensor_live_retarget") == rig.name


def test_the_retargeted_action_exports_to_fbx_and_back(clip_and_rig, tmp_path):
    source, rig = clip_and_rig
    assert bpy.ops.motion_tensor.retarget(source=source.name, target=rig.name, fix_feet=False) == {'FINISHED'}
    frames = frames_of(rig.animation_data.action, 29)
    path = tmp_path / "metarig.fbx"
    for obj in bpy.context.view_layer.objects:
        obj.select_set(obj == rig)
    bpy.context.view_layer.objects.active = rig
    assert bpy.ops.export_scene.fbx(filepath=str(path), use_selection=True, object_types={'ARMATURE'},
                                    add_leaf_bones=False, bake_anim=True, bake_anim_use_all_actions=False,
                                    bake_anim_use_nla_strips=False, bake_anim_simplify_factor=0.0) == {'FINISHED'}
    names = {o.name for o in bpy.data.objects}
    assert bpy.ops.import_scene.fbx(filepath=str(path)) == {'FINISHED'}
    imported = next(o for o in bpy.data.objects if o.name not in names and o.type == 'ARMATURE')
    # the file still meets the retarget's own criterion against the source clip
    angles = limb_angles(source, imported, frames)
    print(f"FBX round trip: median {np.median(angles):.3g} deg, p95 {np.percentile(angles, 95):.3g} deg")
    assert np.median(angles) <= 5.0 and np.percentile(angles, 95) <= 12.0


def test_the_retargeted_action_exports_to_our_bvh(clip_and_rig, tmp_path, registered):
    source, rig = clip_and_rig
    assert bpy.ops.motion_tensor.retarget(source=source.name, target=rig.name) == {'FINISHED'}
    path = tmp_path / "metarig.bvh"
    assert bpy.ops.motion_tensor.export_retarget_bvh(filepath=str(path)) == {'FINISHED'}
    core = registered.motion_tensor
    exported = core.read_bvh(path)
    frames = list(frames_of(rig.animation_data.action, 17))
    to_blender = registered.operators.bridge.axis_matrix(exported.skeleton.up_axis)
    joints = [exported.skeleton.index(name) for _, name in LIMBS]
    written = exported.positions()[[f - 1 for f in frames]][:, joints] @ to_blender.T
    for f, frame in enumerate(frames):
        bpy.context.scene.frame_set(frame)
        heads = np.array([rig.matrix_world @ rig.pose.bones[name].head for _, name in LIMBS])
        assert np.abs(written[f] - heads).max() < 1e-3, frame  # BVH text keeps 6 digits
def test_the_readme_example_puts_a_style_blend_on_a_metarig(clean_scene, tmp_path, monkeypatch):
    import runpy
    from pathlib import Path
    examples = Path(__file__).parent / "examples"
    monkeypatch.setattr("sys.argv", ["blender", "--background", "--python", "your_character.py", "--",
                                     str(tmp_path)])
    runpy.run_path(str(examples / "your_character.py"), run_name="__main__")
    character = bpy.data.objects["metarig"]
    settings = bpy.context.scene.motion_tensor
    assert character.animation_data.action.name.endswith("-> metarig")
    angles = limb_angles(settings.target, character, frames_of(character.animation_data.action, 3),
                         )
    # Fix Feet holds the planted feet while the hips keep the source's path (issue 22: the body is
    # never pulled back), so the legs bend away from the source's by design; the arms follow it.
    legs, arms = angles[:, :4], angles[:, 4:]
    assert np.median(arms) <= 5.0 and np.percentile(arms, 95) <= 12.0
    assert np.median(legs) <= 12.0 and np.percentile(legs, 95) <= 30.0
    assert settings.retarget.skate_after <= settings.retarget.skate_before
    assert json.loads((tmp_path / "metarig_map.json").read_text())["pairs"]
    assert (tmp_path / "character.fbx").stat().st_size > 0 and (tmp_path / "character.blend").exists()
    readme = (examples.parents[2] / "README.md").read_text(encoding="utf-8")
    text = (examples / "your_character.py").read_text(encoding="utf-8")
    assert text[text.index("import json"):] in readme, "README's copy of your_character.py is out of date"


def test_the_live_contacts_follow_a_blended_timing(scene, registered):
    """With Blend Timing the synthesis has its own length: the model's contacts are taken on its frames."""
    settings = scene.motion_tensor
    settings.blend_timing = True
    model = registered.operators.packed_model.working_model(scene)
    style = [w for w in settings.weights if w.mode == "style"]
    style[0].weight, style[1].weight = 0.9, 0.1
    weights = registered.operators.weights.weights_of(scene, model)
    shown = registered.operators.work.synthesis.shown_synthesis

    def contacts_of(motion):
        return registered.operators.retarget.transfer.synthesis_contacts(shown(scene, motion))

    timed = model.synthesize(weights, skeleton=model.tensor.reference_skeleton, timing=True)
    aligned = model.synthesize(weights, skeleton=model.tensor.reference_skeleton)
    assert timed.n_frames != aligned.n_frames
    on_timed, on_aligned = contacts_of(timed), contacts_of(aligned)
    assert on_timed.shape == (timed.n_frames, 2) and on_aligned.shape == (aligned.n_frames, 2)
    assert np.array_equal(on_timed[[0, -1]], on_aligned[[0, -1]])
    assert abs(on_timed.mean() - on_aligned.mean()) < 0.1


def test_retarget_takes_the_contacts_of_the_weights_the_target_was_synthesized_with(scene, registered):
    """Sliders moved with Live off leave the target's Action as it was: its feet are held as it was made."""
    settings = scene.motion_tensor
    rig = add_metarig()
    shown_synthesis = registered.operators.work.synthesis.shown_synthesis

    def contacts_of(scene, motion, action=None):
        return registered.operators.retarget.transfer.synthesis_contacts(shown_synthesis(scene, motion, action))

    bridge = registered.operators.bridge
    assert bpy.ops.motion_tensor.synthesize(weights='{"style": [1.0, 0.0]}') == {'FINISHED'}
    made = settings.target.animation_data.action
    shown = bridge.motion_from_action(settings.target, made)
    recorded = contacts_of(scene, shown, made)
    style = [w for w in settings.weights if w.mode == "style"]
    style[0].weight, style[1].weight = 0.0, 1.0   # Live is off: the target keeps its Action
    assert settings.target.animation_data.action == made
    assert not np.array_equal(contacts_of(scene, shown), recorded)   # the sliders' weights differ
    assert np.array_equal(contacts_of(scene, shown, made), recorded)
    assert bpy.ops.motion_tensor.retarget(target=rig.name) == {'FINISHED'}
    first = (settings.retarget.skate_before, settings.retarget.skate_after)
    style[0].weight, style[1].weight = 1.0, 0.0
    assert bpy.ops.motion_tensor.retarget(target=rig.name) == {'FINISHED'}
    assert (settings.retarget.skate_before, settings.retarget.skate_after) == first


def test_a_live_retarget_that_fails_says_why_in_the_synthesis_panel(scene, capsys):
    """Property updates cannot report: the live path's failure is kept in the scene and drawn under the
    sliders, the rig's Action left as it was, until a change goes through again."""
    from panel_layout import draw_panels
    settings = scene.motion_tensor
    assert bpy.ops.motion_tensor.synthesize(weights='{"style": [0.5, 0.5]}') == {'FINISHED'}
    stick = bpy.data.objects.new("Stick", bpy.data.armatures.new("Stick"))  # one bone: no legs, arms or neck
    bpy.context.scene.collection.objects.link(stick)
    bpy.context.view_layer.objects.active = stick
    bpy.ops.object.mode_set(mode='EDIT')
    bone = stick.data.edit_bones.new("root")
    bone.head, bone.tail = (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)
    bpy.ops.object.mode_set(mode='OBJECT')
    settings.retarget.target = stick
    settings.live = True
    style = [w for w in settings.weights if w.mode == "style"]
    style[0].weight, style[1].weight = 0.8, 0.2
    assert settings.live_note.startswith("live retarget onto Stick failed: cannot map onto 'Stick'")
    assert stick.animation_data is None or stick.animation_data.action is None
    labels = [text for kind, text in draw_panels(("synthesis",)) if kind == "label"]
    assert settings.live_note[:1].upper() + settings.live_note[1:] in labels
    assert "live retarget onto Stick failed" in capsys.readouterr().out
    settings.retarget.target = None
    style[0].weight = 0.7   # the next change goes through: the note goes
    assert settings.live_note == ""
    assert not [text for kind, text in draw_panels(("synthesis",)) if kind == "label" and "failed" in text]
