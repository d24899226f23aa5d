"""Motion <-> armature + Action: evaluated Blender poses equal the core's kinematics.

Motions here are built in code (random rotations on a branching skeleton);
test_import_export.py repeats the position check on real clips.
"""

import json

import bpy
import numpy as np
import pytest

from blender_poses import evaluated_heads


def random_motion(core, n_frames=40, up_axis="y", animated_offsets=False, seed=0):
    """A branching 7-joint skeleton with end sites, moved by smooth random rotations."""
    rng = np.random.default_rng(seed)
    skeleton = core.Skeleton(
        names=["hips", "spine", "head", "arm.L", "hand.L", "leg \"R\"", "foot.R"],
        parents=[-1, 0, 1, 1, 3, 0, 5],
        offsets=[[0.1, 0.9, -0.2], [0, 0.3, 0.05], [0, 0.35, 0], [0.2, 0.25, 0],
                 [0.3, 0, 0.1], [-0.1, -0.1, 0], [0, -0.45, 0.05]],
        end_sites={2: [0, 0.15, 0], 4: [0.1, 0, 0]},
        up_axis=up_axis,
    )
    t = np.linspace(0, 2 * np.pi, n_frames)[:, None, None]
    axes = rng.normal(size=(1, skeleton.n_joints, 3))
    speeds = rng.uniform(0.5, 2.0, size=(1, skeleton.n_joints, 1))
    # half-angle vectors sweeping past 180 degrees so that quaternion signs would flip
    half_angles = axes / np.linalg.norm(axes, axis=-1, keepdims=True) * (1.7 * np.sin(speeds * t) + 0.3)
    rotations = core.rotations.quat_exp(half_angles)
    rotations[::7] *= -1  # a sign flip every 7 frames: same rotations, discontinuous quaternions
    root = np.stack([np.sin(t[:, 0, 0]), 0.9 + 0.1 * np.cos(t[:, 0, 0]), 0.5 * t[:, 0, 0]], axis=1)
    offsets = None
    if animated_offsets:
        offsets = np.repeat(skeleton.offsets[None], n_frames, axis=0)
        offsets[:, 3] += 0.05 * np.sin(t[:, :, 0])
    return core.Motion(skeleton, fps=30, root_translation=root, rotations=rotations,
                       name="random", offsets=offsets)


def blender_positions(bridge, motion, frames):
    """The core's joint positions at Blender frames (frame 1 is the motion's first)."""
    return bridge.to_blender_space(motion.positions()[np.asarray(frames) - 1], motion.skeleton.up_axis)


@pytest.mark.parametrize("up_axis", ["y", "z"])
@pytest.mark.parametrize("animated_offsets", [False, True])
def test_evaluated_pose_equals_core_kinematics(empty_scene, extension, bridge, up_axis, animated_offsets):
    motion = random_motion(extension.motion_tensor, up_axis=up_axis, animated_offsets=animated_offsets)
    obj = bridge.create_armature(bpy.context, motion.skeleton, "rig")
    bridge.write_action(obj, motion)
    frames = [1, 2, 8, 17, 40]
    np.testing.assert_allclose(evaluated_heads(obj, frames), blender_positions(bridge, motion, frames),
                               atol=1e-5)
    assert [b.name for b in obj.data.bones] == list(motion.skeleton.names)
    assert {b.rotation_mode for b in obj.pose.bones} == {'QUATERNION'}


def test_rest_pose_is_the_skeleton_rest_pose(empty_scene, extension, bridge):
    motion = random_motion(extension.motion_tensor)
    obj = bridge.create_armature(bpy.context, motion.skeleton, "rig")
    heads = np.array([b.head_local for b in obj.data.bones])
    np.testing.assert_allclose(heads, bridge.to_blender_space(motion.skeleton.rest_positions(), "y"),
                               atol=1e-6)
    tails = np.array([b.tail_local for b in obj.data.bones])
    # spine's tail is the mean of its children's heads (head and arm.L); the hand ends at its end site
    np.testing.assert_allclose(tails[1], heads[[2, 3]].mean(axis=0), atol=1e-6)
    np.testing.assert_allclose(tails[4], heads[4] + bridge.to_blender_space([0.1, 0, 0], "y"), atol=1e-6)
    assert np.all(np.linalg.norm(tails - heads, axis=1) > 1e-3)


def test_y_up_maps_like_io_anim_bvh(bridge):
    np.testing.assert_allclose(bridge.to_blender_space([1.0, 2.0, 3.0], "y"), [1.0, -3.0, 2.0])
    np.testing.assert_allclose(bridge.to_blender_space([1.0, 2.0, 3.0], "z"), [1.0, 2.0, 3.0])


def test_action_round_trips_to_the_same_motion(empty_scene, extension, bridge):
    core = extension.motion_tensor
    motion = random_motion(core, animated_offsets=True)
    obj = bridge.create_armature(bpy.context, motion.skeleton, "rig")
    action = bridge.write_action(obj, motion)
    back = bridge.motion_from_action(obj)
    assert back.name == action.name == "random"
    assert back.fps == motion.fps and back.n_frames == motion.n_frames
    np.testing.assert_allclose(back.positions(), motion.positions(), atol=1e-5)
    assert np.all(core.rotations.quat_angle(back.rotations, motion.rotations) < 1e-5)
    np.testing.assert_allclose(back.offsets, motion.offsets, atol=1e-6)
    assert bridge.skeleton_fingerprint(back.skeleton) == bridge.skeleton_fingerprint(motion.skeleton)


def test_keys_are_linear_continuous_and_span_the_clip(empty_scene, extension, bridge, scene_change):
    motion = random_motion(extension.motion_tensor)
    obj = bridge.create_armature(bpy.context, motion.skeleton, "rig")
    action = bridge.write_action(obj, motion)
    scene_change.set_scene_timing(bpy.context.scene, motion.fps, motion.n_frames)
    channels, _ = bridge.action_channels(action)
    curves = list(channels.fcurves)
    assert len(curves) == 3 + 4 * motion.skeleton.n_joints
    assert {len(fc.keyframe_points) for fc in curves} == {motion.n_frames}
    assert {k.interpolation for fc in curves for k in fc.keyframe_points} == {'LINEAR'}
    assert tuple(action.frame_range) == (1.0, motion.n_frames)
    scene = bpy.context.scene
    assert scene.render.fps / scene.render.fps_base == pytest.approx(30.0)
    assert (scene.frame_start, scene.frame_end) == (1, motion.n_frames)
    quaternions = {}
    for fc in curves:
        if fc.data_path.endswith("rotation_quaternion"):
            co = np.empty(2 * motion.n_frames, dtype=np.float32)
            fc.keyframe_points.foreach_get("co", co)
            quaternions.setdefault(fc.data_path, [None] * 4)[fc.array_index] = co[1::2]
    for path, components in quaternions.items():
        q = np.stack(components, axis=1)
        assert np.all(np.sum(q[1:] * q[:-1], axis=1) > 0), path
    assert {fc.group.name for fc in curves} == set(motion.skeleton.names)


def test_non_integer_fps_uses_fps_base(empty_scene, bridge, scene_change):
    scene = bpy.context.scene
    scene_change.set_scene_timing(scene, 29.97, 10)
    assert scene.render.fps == 30
    assert scene.render.fps / scene.render.fps_base == pytest.approx(29.97)


def test_clips_share_one_slot_and_switching_actions_keeps_working(empty_scene, extension, bridge, names):
    core = extension.motion_tensor
    first, second = random_motion(core, seed=1), random_motion(core, n_frames=25, seed=2)
    second.name = "second"
    obj = bridge.create_armature(bpy.context, first.skeleton, "rig")
    action_1 = bridge.write_action(obj, first)
    action_2 = bridge.write_action(obj, second)
    obj.animation_data.action = action_1
    if bpy.app.version >= (4, 4, 0):
        assert obj.animation_data.action_slot.identifier == "OB" + names.SLOT_NAME
        assert [s.identifier for s in action_2.slots] == ["OB" + names.SLOT_NAME]
    np.testing.assert_allclose(evaluated_heads(obj, [5]), blender_positions(bridge, first, [5]), atol=1e-5)
    assert action_1.use_fake_user and action_2.use_fake_user


def test_rewriting_an_action_in_place_updates_the_pose(empty_scene, extension, bridge):
    core = extension.motion_tensor
    first, second = random_motion(core, seed=3), random_motion(core, seed=4)
    obj = bridge.create_armature(bpy.context, first.skeleton, "rig")
    action = bridge.write_action(obj, first)
    curves_before = [fc.as_pointer() for fc in bridge.action_channels(action)[0].fcurves]
    evaluated_heads(obj, [9])
    assert bridge.write_action(obj, second, action=action) == action
    assert [fc.as_pointer() for fc in bridge.action_channels(action)[0].fcurves] == curves_before
    np.testing.assert_allclose(evaluated_heads(obj, [9]), blender_positions(bridge, second, [9]), atol=1e-5)
    assert len(bpy.data.actions) == 1


def test_reading_back_a_shorter_or_longer_rewrite(empty_scene, extension, bridge):
    core = extension.motion_tensor
    motion = random_motion(core)
    obj = bridge.create_armature(bpy.context, motion.skeleton, "rig")
    action = bridge.write_action(obj, motion)
    shorter = motion[5:20]
    bridge.write_action(obj, shorter, action=action)
    back = bridge.motion_from_action(obj)
    assert back.n_frames == 15
    np.testing.assert_allclose(back.positions(), shorter.positions(), atol=1e-5)


def test_armature_for_another_skeleton_is_refused(empty_scene, extension, bridge):
    core = extension.motion_tensor
    motion = random_motion(core)
    other = random_motion(core, up_axis="z")
    obj = bridge.create_armature(bpy.context, other.skeleton, "rig")
    with pytest.raises(ValueError, match="not built for the skeleton"):
        bridge.write_action(obj, motion)
    assert len(bpy.data.actions) == 0
    assert bridge.find_armature(other.skeleton) == obj
    assert bridge.find_armature(motion.skeleton) is None


def test_armatures_saved_before_skeleton_to_dict_still_read(empty_scene, extension, bridge, names):
    core = extension.motion_tensor
    motion = random_motion(core, animated_offsets=True)
    skeleton = core.Skeleton(names=motion.skeleton.names, parents=motion.skeleton.parents,
                             offsets=motion.skeleton.offsets, end_sites=motion.skeleton.end_sites,
                             metadata={"source": __import__("pathlib").Path("/clips/random.bvh")})
    motion = motion.copy(skeleton=skeleton)
    obj = bridge.create_armature(bpy.context, skeleton, "rig")
    # what bridge stored by hand before Skeleton.to_dict: no "version", str() for other values
    obj.data[names.SKELETON_PROPERTY] = json.dumps({
        "names": list(skeleton.names), "parents": skeleton.parents.tolist(),
        "offsets": skeleton.offsets.tolist(), "channels": [list(c) for c in skeleton.channels],
        "end_sites": {str(k): v.tolist() for k, v in sorted(skeleton.end_sites.items())},
        "up_axis": skeleton.up_axis, "axis_rotations": skeleton.axis_rotations.tolist(),
        "metadata": skeleton.metadata}, default=str, sort_keys=True)
    stored = bridge.skeleton_of(obj)
    assert stored.metadata == {"source": "/clips/random.bvh"}
    np.testing.assert_array_equal(stored.offsets, skeleton.offsets)
    assert bridge.skeleton_fingerprint(stored) == obj.data[names.SKELETON_ID_PROPERTY]
    bridge.write_action(obj, motion)
    np.testing.assert_allclose(bridge.motion_from_action(obj).positions(), motion.positions(), atol=1e-5)


def test_armatures_store_the_skeleton_description(empty_scene, extension, bridge, names):
    motion = random_motion(extension.motion_tensor)
    obj = bridge.create_armature(bpy.context, motion.skeleton, "rig")
    assert json.loads(obj.data[names.SKELETON_PROPERTY]) == \
        json.loads(json.dumps(motion.skeleton.to_dict()))


def test_progress_is_reported_after_every_curve(empty_scene, extension, bridge):
    motion = random_motion(extension.motion_tensor)
    obj = bridge.create_armature(bpy.context, motion.skeleton, "rig")
    fractions = []
    action = bridge.write_action(obj, motion, progress=fractions.append)
    n_curves = len(bridge.action_channels(action)[0].fcurves)
    assert fractions == pytest.approx([(i + 1) / n_curves for i in range(n_curves)])


def test_zero_length_bones_get_a_stub_along_their_parent(empty_scene, extension, bridge):
    core = extension.motion_tensor
    skeleton = core.Skeleton(names=["root", "a", "b", "c"], parents=[-1, 0, 1, 2],
                             offsets=[[0, 1, 0], [0, 0.5, 0], [0, 0, 0], [0, 0, 0]], up_axis="z")
    obj = bridge.create_armature(bpy.context, skeleton, "rig")
    heads = np.array([b.head_local for b in obj.data.bones])
    tails = np.array([b.tail_local for b in obj.data.bones])
    np.testing.assert_allclose(heads, [[0, 1, 0], [0, 1.5, 0], [0, 1.5, 0], [0, 1.5, 0]], atol=1e-6)
    # a quarter of the mean non-zero offset (0.5), along the root bone (+y), down the chain
    np.testing.assert_allclose(tails, [[0, 1.5, 0], [0, 1.625, 0], [0, 1.625, 0], [0, 1.625, 0]], atol=1e-6)


def test_keys_get_handles_and_curves_the_users_auto_smoothing(empty_scene, extension, bridge):
    motion = random_motion(extension.motion_tensor)
    obj = bridge.create_armature(bpy.context, motion.skeleton, "rig")
    action = bridge.write_action(obj, motion)
    made = bridge.make_fcurve(bridge.action_channels(action)[0], "location", 0, "extra",
                              np.array([[1, 0.0], [2, 1.0], [3, 0.5]], dtype=np.float32))
    assert [k.interpolation for k in made.keyframe_points] == ['LINEAR'] * 3
    curves = list(bridge.action_channels(action)[0].fcurves)
    assert {fc.auto_smoothing for fc in curves} == {bpy.context.preferences.edit.fcurve_new_auto_smoothing}
    for fc in curves:
        n = len(fc.keyframe_points)
        co, left, right = (np.empty(2 * n, dtype=np.float32) for _ in range(3))
        for name, out in (("co", co), ("handle_left", left), ("handle_right", right)):
            fc.keyframe_points.foreach_get(name, out)
        # Bezier handles as Blender computes them: between the neighbouring keys' frames
        assert np.all((left[2::2] > co[0:-2:2]) & (left[2::2] < co[2::2])), fc.data_path
        assert np.all((right[0:-2:2] > co[0:-2:2]) & (right[0:-2:2] < co[2::2])), fc.data_path
    with pytest.raises(ValueError, match="whole frames"):
        bridge.make_fcurve(bridge.action_channels(action)[0], "location", 1, "extra",
                           np.array([[1, 0.0], [3, 1.0]], dtype=np.float32))
