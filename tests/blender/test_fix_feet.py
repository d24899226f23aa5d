"""Retarget's Fix Feet as the animator sees it (issue 22 §3): a CMU walk and a style blend onto the
metarig, a generated Rigify rig and a plain BVH rig, measured on the evaluated pose bones.

The measures know nothing of the fix: each foot's lowest toe point (its toe bone's and the bones'
below it heads and tails, world space) against the source's floor (the core's ``find_floor`` of
the source; a capture floor may sit above 0 and tilt) carried onto the rig by the ratio of hip
heights: its horizontal speed while within 3 cm (scaled) of that floor, and how far below it goes.
"""

import importlib

import bpy
import numpy as np
import pytest
from test_retarget import add_generated_rig, add_metarig, generated_blend  # noqa: F401 (fixture)

HIPS = {"metarig": ("thigh.L", "thigh.R"), "rig": ("DEF-thigh.L", "DEF-thigh.R")}


def _skeleton(registered, obj):
    """A MotionTensor armature's skeleton, or the user's rig as Retarget sees it."""
    operators = registered.operators
    if obj.data.get(operators.names.SKELETON_ID_PROPERTY):
        return operators.bridge.skeleton_of(obj)
    # Imported here: the live path and the operators load it only when they first retarget.
    targets = importlib.import_module(f"{operators.__name__}.retarget.targets")
    return targets.target_skeleton(obj)


def _landmark_bones(registered, obj, landmark) -> list[str]:
    skeleton = _skeleton(registered, obj)
    joints = registered.motion_tensor.physics.landmarks.find_landmarks(skeleton).joints()
    return [skeleton.names[joints[f"{side}_{landmark}"]] for side in ("left", "right")]


def _toe_bones(registered, obj) -> list[list[str]]:
    """Per foot, the rig's toe bone (its landmark) and the bones below it."""
    return [[name] + [b.name for b in obj.data.bones[name].children_recursive]
            for name in _landmark_bones(registered, obj, "toe")]


def _hip_bones(registered, obj) -> tuple[str, str]:
    return tuple(_landmark_bones(registered, obj, "hip"))


def evaluated(obj, feet, hips, frames):
    """``(toes (2, F, P, 3), hips (F, 3))``: world toe points per foot and the hips' midpoint."""
    scene = bpy.context.scene
    width = max(2 * len(f) for f in feet)
    toes = np.empty((2, len(frames), width, 3))
    middle = np.empty((len(frames), 3))
    for f, frame in enumerate(frames):
        scene.frame_set(frame)
        world = obj.matrix_world
        for side, bones in enumerate(feet):
            points = [world @ p for b in bones for p in (obj.pose.bones[b].head, obj.pose.bones[b].tail)]
            points += points[-1:] * (width - len(points))
            toes[side, f] = np.array(points)
        middle[f] = np.mean([np.array(world @ obj.pose.bones[b].head) for b in hips], axis=0)
    return toes, middle


def toe_measures(toes, floor, scale, fps):
    """(toe speed near the floor or None, lowest toe height), ``floor`` a core Floor (Z up)."""
    heights = floor.heights(toes, 2)                                   # (2, F, P)
    lowest = np.argmin(heights, axis=-1)
    height = np.take_along_axis(heights, lowest[..., None], axis=-1)[..., 0]
    flat = toes.copy()
    flat[..., 2] = 0.0
    speeds = np.linalg.norm(np.gradient(flat, axis=1), axis=-1) * fps
    speed = np.take_along_axis(speeds, lowest[..., None], axis=-1)[..., 0]
    near = height < 0.03 * scale
    return (float(speed[near].mean()) if near.any() else None), float(height.min())


def check_fix_feet(registered, source, rig, hips_of_rig, leg_bones):
    """Retarget ``source`` onto ``rig`` with Fix Feet off, then on; the issue's three targets."""
    scene = bpy.context.scene
    bridge = registered.operators.bridge
    motion = bridge.motion_from_action(source, source.animation_data.action)
    floor = registered.motion_tensor.physics.contacts.find_floor(motion)
    # In Blender's axes (the armature turns a Y-up skeleton's world +90 deg about X).
    floor = type(floor)(bridge.to_blender_space(floor.normal, motion.skeleton.up_axis), floor.offset)
    assert bpy.ops.motion_tensor.retarget(source=source.name, target=rig.name, fix_feet=False) == {'FINISHED'}
    start, end = (int(round(x)) for x in rig.animation_data.action.frame_range)
    frames = range(start, end + 1)
    fps = scene.render.fps / scene.render.fps_base
    _, plain_hips = evaluated(rig, _toe_bones(registered, rig), hips_of_rig, frames)
    assert bpy.ops.motion_tensor.retarget(source=source.name, target=rig.name, fix_feet=True) == {'FINISHED'}
    toes, hips = evaluated(rig, _toe_bones(registered, rig), hips_of_rig, frames)
    source_toes, source_hips = evaluated(source, _toe_bones(registered, source),
                                         _hip_bones(registered, source), frames)
    ratio = np.median(hips[:, 2]) / np.median(source_hips[:, 2])
    on_rig = floor.moved(ratio)
    source_speed, _ = toe_measures(source_toes, floor, 1.0, fps)
    speed, lowest = toe_measures(toes, on_rig, ratio, fps)
    leg = (rig.data.bones[leg_bones[1]].head_local - rig.data.bones[leg_bones[0]].head_local).length
    drift = np.linalg.norm((hips - plain_hips)[:, :2], axis=-1).max()
    summary = scene.motion_tensor.retarget.feet_summary
    print(f"{source.name} -> {rig.name}: toe speed {speed} (source {source_speed:.3f} x {ratio:.3f}), lowest "
          f"{100 * lowest:.2f} cm, hips {100 * drift / leg:.2f} % of the leg from Fix Feet off; {summary!r}")
    assert drift <= 0.05 * leg
    assert speed is not None and speed <= 1.2 * source_speed * ratio
    assert lowest >= -0.01 * ratio
    assert summary.startswith("toe speed near the floor ") and " m/s, lowest toe " in summary


@pytest.fixture
def walk(clean_scene, mocap_dir):
    assert bpy.ops.motion_tensor.import_clips(directory=str(mocap_dir / "cmu_asfamc" / "02"),
                                              files=[{"name": "02_01.amc"}]) == {'FINISHED'}
    return clean_scene.motion_tensor.clips[0].armature


def test_a_walk_onto_the_metarig_keeps_its_feet_and_its_path(registered, walk):
    check_fix_feet(registered, walk, add_metarig(), HIPS["metarig"], ("thigh.L", "foot.L"))


def test_a_walk_onto_a_generated_rigify_rig_keeps_its_feet_and_its_path(registered, walk, generated_blend):
    check_fix_feet(registered, walk, add_generated_rig(generated_blend), HIPS["rig"],
                   ("DEF-thigh.L", "DEF-foot.L"))


def test_a_walk_onto_a_plain_bvh_rig_keeps_its_feet_and_its_path(registered, walk, mocap_dir):
    assert bpy.ops.import_anim.bvh(filepath=str(mocap_dir / "bvh_fixtures/pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh"),
                                   use_cyclic=False) == {'FINISHED'}
    rig = bpy.context.object
    hips = _hip_bones(registered, rig)
    check_fix_feet(registered, walk, rig, hips, (hips[0], _landmark_bones(registered, rig, "ankle")[0]))


def test_a_style_blend_onto_the_metarig_keeps_its_feet_and_its_path(registered, scene):
    assert bpy.ops.motion_tensor.synthesize(weights='{"style": [0.5, 0.5]}') == {'FINISHED'}
    check_fix_feet(registered, scene.motion_tensor.target, add_metarig(), HIPS["metarig"], ("thigh.L", "foot.L"))
