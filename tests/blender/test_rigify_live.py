"""A generated Rigify rig as the retarget target (issue 27 §1): its controls keyed in closed form, FK or
IK as animators key them, judged on the rig evaluated with the keys, and the live sliders following it."""

import bpy
import numpy as np
import pytest

from test_retarget import CLIP, LIMBS, add_generated_rig, bone_directions, frames_of, generated_blend  # noqa: F401

#: The DEF bones of the limbs the keys are judged on: thigh, shin, upper arm, forearm of both sides.
DEF_LIMBS = ["DEF-" + bone for _, bone in LIMBS]


@pytest.fixture
def clip_and_generated_rig(clean_scene, mocap_dir, generated_blend):  # noqa: F811
    style, name = CLIP
    assert bpy.ops.motion_tensor.import_clips(
        directory=str(mocap_dir / "hdm05" / "cut_amc" / style), files=[{"name": name}]) == {'FINISHED'}
    return clean_scene.motion_tensor.clips[0].armature, add_generated_rig(generated_blend)


def source_motion(registered, source):
    """The source's motion as Retarget reads it: its Action at the scene's frame rate."""
    bridge = registered.operators.bridge
    return bridge.at_scene_rate(bridge.motion_from_action(source, source.animation_data.action), bpy.context.scene)


def retargeted(registered, source, rig, fix_feet: bool):
    """The motion Retarget keys on ``rig`` (the core's retarget onto its DEF skeleton), as its work does."""
    retarget = registered.operators.retarget
    scene = bpy.context.scene
    motion = source_motion(registered, source)
    skeleton = retarget.targets.target_skeleton(rig)
    pairs, _ = retarget.bone_maps.map_for(scene, source, rig, motion.skeleton, skeleton)
    result, _, _ = retarget.transfer.retargeted(motion, skeleton, pairs, None, fix_feet)
    return result


def wanted_directions(registered, rig, result, bones, frames) -> np.ndarray:
    """``(F, B, 3)`` world directions the retargeted ``result`` asks of DEF ``bones`` (their rest
    direction turned by their joint's world rotation)."""
    turns = registered.motion_tensor.rotations.quat_to_matrix(result.world_rotations())
    rest = np.array([np.array(rig.data.bones[b].matrix_local)[:3, 1] for b in bones])
    joints = [result.skeleton.index(b) for b in bones]
    world = np.array(rig.matrix_world)[:3, :3]
    out = np.einsum("ij,fbjk,bk->fbi", world, turns[[f - 1 for f in frames]][:, joints], rest)
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def degrees_between(a, b) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=-1), -1.0, 1.0)))


def keyed_paths(action) -> set:
    channels = action.layers[0].strips[0].channelbags[0] if bpy.app.version >= (4, 4, 0) else action
    return {fc.data_path for fc in channels.fcurves}


def curve_values(action, path, index=0) -> np.ndarray:
    channels = action.layers[0].strips[0].channelbags[0] if bpy.app.version >= (4, 4, 0) else action
    curve = channels.fcurves.find(path, index=index)
    values = np.empty(2 * len(curve.keyframe_points), dtype=np.float32)
    curve.keyframe_points.foreach_get("co", values)
    return values[1::2]


@pytest.mark.parametrize("ik", [False, True], ids=["fk", "ik"])
def test_the_keys_in_closed_form_point_the_def_limbs_as_retargeted(clip_and_generated_rig, registered, ik):
    source, rig = clip_and_generated_rig
    frame = bpy.context.scene.frame_current
    assert bpy.ops.motion_tensor.retarget(source=source.name, target=rig.name, fix_feet=False,
                                          rigify_ik=ik) == {'FINISHED'}
    assert bpy.context.scene.frame_current == frame
    action = rig.animation_data.action
    paths = keyed_paths(action)
    ik_controls = {"foot_ik.L", "foot_ik.R", "hand_ik.L", "hand_ik.R", "thigh_ik_target.L", "upper_arm_ik_target.R"}
    fk_controls = {"thigh_fk.L", "shin_fk.R", "foot_fk.L", "upper_arm_fk.R", "forearm_fk.L", "hand_fk.R"}
    keyed = {path.split('"')[1] for path in paths}
    assert (ik_controls <= keyed) == ik and (fk_controls <= keyed) != ik
    assert {"torso", "head", "spine_fk"} <= keyed
    assert not {bone for bone in keyed if bone.startswith(("DEF-", "ORG-"))}
    for master in ("thigh_parent.L", "upper_arm_parent.R"):
        assert np.all(curve_values(action, f'pose.bones["{master}"]["IK_FK"]') == (0.0 if ik else 1.0))
        assert (f'pose.bones["{master}"]["pole_vector"]' in paths) == ik
    result = retargeted(registered, source, rig, fix_feet=False)
    frames = list(frames_of(action, 3))
    angles = degrees_between(bone_directions(rig, DEF_LIMBS, frames),
                             wanted_directions(registered, rig, result, DEF_LIMBS, frames))
    print(f"generated rig {'IK' if ik else 'FK'}: DEF limbs off the retargeted motion by median "
          f"{np.median(angles):.3g} deg, p95 {np.percentile(angles, 95):.3g} deg")
    assert np.percentile(angles, 95) <= 1.0


def test_a_planted_foot_is_a_still_ik_control(clean_scene, mocap_dir, generated_blend, registered):  # noqa: F811
    assert bpy.ops.motion_tensor.import_clips(directory=str(mocap_dir / "cmu_asfamc" / "02"),
                                              files=[{"name": "02_01.amc"}]) == {'FINISHED'}
    source, rig = clean_scene.motion_tensor.clips[0].armature, add_generated_rig(generated_blend)
    assert bpy.ops.motion_tensor.retarget(source=source.name, target=rig.name, rigify_ik=True) == {'FINISHED'}
    action = rig.animation_data.action
    core = registered.motion_tensor
    motion = source_motion(registered, source)
    contacts = core.physics.contacts.foot_contacts(motion, core.physics.contacts.find_floor(motion))
    located = np.stack([curve_values(action, 'pose.bones["foot_ik.L"].location', i) for i in range(3)], axis=1)
    # Fix Feet holds the planted foot (rolling on heel and toe): its control moves a fraction of the swing's speed
    speed = np.linalg.norm(np.diff(located, axis=0), axis=1)
    planted = contacts[1:, 0] & contacts[:-1, 0]
    swinging = ~contacts[1:, 0] & ~contacts[:-1, 0]
    assert planted.sum() >= 10 and swinging.sum() >= 5
    print(f"foot_ik.L: median {np.median(speed[planted]) * 1000:.2g} mm/frame planted, "
          f"{np.median(speed[swinging]) * 1000:.2g} mm/frame in the air")
    assert np.median(speed[planted]) <= 0.1 * np.median(speed[swinging])
    leg = (rig.data.bones["DEF-foot.L"].head_local - rig.data.bones["DEF-thigh.L"].head_local).length
    # and it is where the foot is: the evaluated ankle on the control
    for frame in frames_of(action, 11):
        bpy.context.scene.frame_set(frame)
        pose = rig.pose.bones
        assert (pose["foot_ik.L"].head - pose["DEF-foot.L"].head).length <= 1e-3 * leg


def test_live_sliders_follow_a_generated_rig(scene, registered, generated_blend):  # noqa: F811
    names = registered.operators.names
    rig = add_generated_rig(generated_blend)
    settings = scene.motion_tensor
    assert bpy.ops.motion_tensor.synthesize(weights='{"style": [0.5, 0.5]}') == {'FINISHED'}
    assert bpy.ops.motion_tensor.retarget(target=rig.name) == {'FINISHED'}
    settings.live = True
    style = [w for w in settings.weights if w.mode == "style"]
    style[0].weight, style[1].weight = 1.0, 0.0
    live = rig.animation_data.action
    assert live.get(names.LIVE_RETARGET_PROPERTY) == rig.name
    frames = list(frames_of(live, 5))
    before = bone_directions(rig, DEF_LIMBS, frames)
    synthesis = bone_directions(settings.target, [s for s, _ in LIMBS], frames)
    style[0].weight, style[1].weight = 0.0, 1.0
    assert rig.animation_data.action == live  # rewritten in place
    after = bone_directions(rig, DEF_LIMBS, frames)
    moved = bone_directions(settings.target, [s for s, _ in LIMBS], frames)
    # the DEF bones follow the synthesis as Retarget keys them (Fix Feet bends the legs: arms only)
    for rig_limbs, source_limbs in ((before, synthesis), (after, moved)):
        arms = degrees_between(rig_limbs, source_limbs)[:, 4:]
        assert np.median(arms) <= 5.0 and np.percentile(arms, 95) <= 12.0
    assert np.percentile(degrees_between(before, after), 90) > 2.0  # the slider moved them
    # with Rigify IK the next slider change keys the IK controls, the rig's FK pose left from before
    settings.retarget.rigify_ik = True
    style[0].weight, style[1].weight = 0.5, 0.5
    assert np.all(curve_values(live, 'pose.bones["thigh_parent.L"]["IK_FK"]') == 0.0)
    assert 'pose.bones["foot_ik.L"].location' in keyed_paths(live)
    arms = degrees_between(bone_directions(rig, DEF_LIMBS, frames),
                           bone_directions(settings.target, [s for s, _ in LIMBS], frames))[:, 4:]
    assert np.median(arms) <= 5.0 and np.percentile(arms, 95) <= 12.0
