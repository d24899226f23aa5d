"""Frame rates at Import (issue 14 §3, issue 25 §4): the scene's fps and frame range change only when asked.

A 120 Hz HDM05 capture imported into a 24 fps scene keys every captured
frame at its own time on the scene's timeline (0.2 frames apart, linear
between them), so it plays at its speed and reads back at 120 fps with every
sample: the same clips imported so and with Use Clip Frame Rate build the same
model.  Use Clip Frame Rate keys every captured frame on a whole frame and
sets the scene's rate instead; Update Scene Duration sets the range.  The
model's outputs (the synthesis target, live or not, with its estimated error,
Compare's figures, Retarget from the target with the model's contacts) are
keyed on a 24 fps scene's frames, resampled, when Match Scene Timing is off.
"""

import importlib
import math
import shutil

import bpy
import numpy as np
import pytest

from blender_poses import evaluated_heads
from model_clips import CLIPS
from test_import_export import counts, existing, import_clips

CLIP = "hdm05/cut_amc/grabHighR/HDM_bd_grabHighR_001_120.amc"


def timing(scene):
    return scene.render.fps, scene.render.fps_base, scene.frame_start, scene.frame_end


@pytest.fixture
def scene_24(clean_scene):
    """The empty scene at 24 fps, frames 1-250 (Blender's defaults, set here so the tests say so)."""
    clean_scene.render.fps, clean_scene.render.fps_base = 24, 1.0
    clean_scene.frame_start, clean_scene.frame_end = 1, 250
    return clean_scene


def key_frames(bridge, action) -> np.ndarray:
    """The frames keyed on each F-curve of ``action`` (one row per curve)."""
    channels, _ = bridge.action_channels(action)
    rows = []
    for fcurve in channels.fcurves:
        co = np.empty(2 * len(fcurve.keyframe_points), dtype=np.float32)
        fcurve.keyframe_points.foreach_get("co", co)
        rows.append(co[0::2])
    return np.array(rows)


def float32_tolerance(bridge, motion) -> float:
    """How far keying in float32 may move a joint: every key is rounded to float32 (a rotation by
    about 2 eps, a location by eps of itself) and Blender composes the chain in float32 (about eps per
    joint); each joint's error swings the joints below it, at most the clip's extent away."""
    skeleton = motion.skeleton
    depth = np.zeros(skeleton.n_joints, dtype=int)
    for j in range(1, skeleton.n_joints):
        depth[j] = depth[skeleton.parents[j]] + 1
    extent = np.abs(bridge.to_blender_space(motion.positions(), skeleton.up_axis)).max()
    return 4 * np.finfo(np.float32).eps * (depth.max() + 1) * extent


def heads_error(bridge, obj, motion, frames, subframe: float = 0.0) -> float:
    """Largest distance (m) between the evaluated bone heads at scene ``frames`` (plus ``subframe``) and
    ``motion``'s joints, its frame ``i`` against ``frames[i]``."""
    expected = bridge.to_blender_space(motion.positions(), motion.skeleton.up_axis)
    names = [b.name for b in obj.pose.bones]
    order = [names.index(n) for n in motion.skeleton.names]
    return float(np.abs(evaluated_heads(obj, frames, subframe)[:, order] - expected).max())


def pose_error(bridge, obj, motion, frames, subframe: float = 0.0) -> float:
    """:func:`heads_error` of scene ``frames`` against ``motion``'s frames ``frames - 1``."""
    return heads_error(bridge, obj, motion[np.array(frames) - 1], frames, subframe)


def interpolation_kinds(bridge, action) -> set:
    channels, _ = bridge.action_channels(action)
    return {k.interpolation for fcurve in channels.fcurves for k in fcurve.keyframe_points}


def played(registered, captured, positions: np.ndarray):
    """``captured`` at fractional frame ``positions`` as Blender plays linear keys: each quaternion
    component and the root's translation linear between the two samples, the quaternion normalised
    (the keyed bone-space quaternion is a fixed linear map of the core's local one, so lerping either
    is the same; the keys are made continuous in time, as written)."""
    core = registered.motion_tensor
    rotations = core.rotations.make_continuous(captured.rotations, axis=0)
    below = np.minimum(np.floor(positions).astype(int), captured.n_frames - 2)
    t = (positions - below)[:, None, None]
    mixed = (1 - t) * rotations[below] + t * rotations[below + 1]
    translation = (1 - t[:, 0]) * captured.root_translation[below] + t[:, 0] * captured.root_translation[below + 1]
    return core.Motion(captured.skeleton, fps=captured.fps, root_translation=translation,
                       rotations=mixed / np.linalg.norm(mixed, axis=-1, keepdims=True))


def test_a_120_hz_clip_in_a_24_fps_scene_keys_every_captured_frame_at_its_time(
        scene_24, registered, bridge, mocap_dir, capsys, names):
    path, = existing(mocap_dir, [CLIP])
    before = timing(scene_24)
    assert bpy.ops.motion_tensor.import_clips(filepath=str(path)) == {'FINISHED'}
    assert timing(scene_24) == before
    assert "keyed at their own 120 fps on the scene's 24 fps timeline" in capsys.readouterr().out
    captured = registered.motion_tensor.formats.load(path)
    clip = scene_24.motion_tensor.clips[0]
    assert clip.fps == captured.fps == 120.0 and clip.frames == captured.n_frames  # the capture's
    keys = key_frames(bridge, clip.action)
    times = (1 + np.arange(captured.n_frames) * 24 / 120).astype(np.float32)  # captured frame k at k / 120 s
    assert keys.shape[1] == captured.n_frames and (keys == times).all()
    assert interpolation_kinds(bridge, clip.action) == {'LINEAR'}
    assert clip.action[names.FPS_PROPERTY] == 120.0
    assert tuple(clip.action.frame_range) == pytest.approx((1, times[-1]))
    from panel_layout import draw_panels
    assert ("label", f"Captured at 120 fps, {captured.n_frames} frames, keyed at its 120 fps on the scene's "
                     "24 fps timeline") in draw_panels(("clips",))

    tolerance = float32_tolerance(bridge, captured)
    n_frames = math.floor(times[-1])
    frames = sorted({1, 2, n_frames // 3, n_frames // 2, n_frames})
    # 120 / 24 = 5: scene frame f (time (f - 1) / 24 s) shows captured frame 5 (f - 1) itself ...
    assert pose_error(bridge, clip.armature, captured[::5], frames) < tolerance
    # ... and a tenth of a frame later the pose halfway to the next sample (slerp's, there)
    halfway = registered.motion_tensor.resample(captured, fps=240)[1::10]
    assert pose_error(bridge, clip.armature, halfway, frames, subframe=0.1) < tolerance

    back = bridge.motion_from_action(clip.armature, clip.action)
    assert back.fps == 120.0 and back.n_frames == captured.n_frames
    assert np.abs(back.positions() - captured.positions()).max() < tolerance


def test_use_clip_frame_rate_sets_the_scene_rate_and_keys_every_frame(scene_24, registered, bridge,
                                                                      mocap_dir, capsys):
    path, = existing(mocap_dir, [CLIP])
    assert bpy.ops.motion_tensor.import_clips(filepath=str(path), use_clip_frame_rate=True) == {'FINISHED'}
    captured = registered.motion_tensor.formats.load(path)
    assert timing(scene_24) == (120, 1.0, 1, 250)  # the rate asked for, the range kept
    assert "Scene timing set to 120 fps, frames 1-250 (was 24 fps, frames 1-250); untick Use Clip " \
           "Frame Rate to keep it" in capsys.readouterr().out
    clip = scene_24.motion_tensor.clips[0]
    keys = key_frames(bridge, clip.action)
    assert keys.shape[1] == captured.n_frames and (keys == np.arange(1, captured.n_frames + 1)).all()
    back = bridge.motion_from_action(clip.armature, clip.action)
    assert back.fps == 120.0 and back.n_frames == captured.n_frames
    from panel_layout import draw_panels
    assert ("label", f"Captured at 120 fps, {captured.n_frames} frames, keyed frame for frame") \
        in draw_panels(("clips",))


def test_update_scene_duration_sets_only_the_frame_range(scene_24, registered, mocap_dir, capsys):
    path, = existing(mocap_dir, [CLIP])
    assert bpy.ops.motion_tensor.import_clips(filepath=str(path), update_scene_duration=True) == {'FINISHED'}
    last_key = 1 + (registered.motion_tensor.formats.load(path).n_frames - 1) * 24 / 120
    n_keys = math.ceil(last_key)  # the scene frames up to the last captured frame's time
    assert n_keys > last_key and timing(scene_24) == (24, 1.0, 1, n_keys)
    assert f"Scene timing set to 24 fps, frames 1-{n_keys} (was 24 fps, frames 1-250); untick Update " \
           "Scene Duration to keep it" in capsys.readouterr().out
    assert bpy.ops.motion_tensor.import_clips(filepath=str(path), use_clip_frame_rate=True,
                                              update_scene_duration=True) == {'FINISHED'}  # a refresh
    frames = scene_24.motion_tensor.clips[0].frames
    assert timing(scene_24) == (120, 1.0, 1, frames)
    assert "untick Use Clip Frame Rate and Update Scene Duration to keep it" in capsys.readouterr().out


def test_a_non_integer_scene_rate(clean_scene, registered, bridge, mocap_dir, names):
    """At 29.97 fps no scene frame is on a captured one: each shows its time's pose, linear between the
    two samples around it, as Blender plays the keys."""
    scene = clean_scene
    scene.render.fps, scene.render.fps_base = 30, 1.001
    before = timing(scene)
    rate = scene.render.fps / scene.render.fps_base  # 29.97, fps_base as Blender stores it (float32)
    path, = existing(mocap_dir, [CLIP])
    assert bpy.ops.motion_tensor.import_clips(filepath=str(path)) == {'FINISHED'}
    assert timing(scene) == before
    captured = registered.motion_tensor.formats.load(path)
    clip = scene.motion_tensor.clips[0]
    keys = key_frames(bridge, clip.action)
    np.testing.assert_allclose(keys[0], 1 + np.arange(captured.n_frames) * rate / 120, rtol=0, atol=2e-4)
    n_frames = math.floor(keys[0, -1])
    frames = np.array(sorted({1, 2, n_frames // 2, n_frames}))
    shown = played(registered, captured, (frames - 1) * 120 / rate)  # scene frame f is at (f - 1) / rate s
    assert heads_error(bridge, clip.armature, shown, frames) < float32_tolerance(bridge, captured)
    back = bridge.motion_from_action(clip.armature, clip.action)
    assert back.fps == 120.0 and back.n_frames == captured.n_frames


def test_import_is_one_undo_step(scene_24, mocap_dir):
    path, = existing(mocap_dir, [CLIP])
    bpy.ops.ed.undo_push(message="before the import")
    before = counts()
    # 'EXEC_DEFAULT', True: pushes the operator's undo step, as a call from the interface does
    assert bpy.ops.motion_tensor.import_clips('EXEC_DEFAULT', True, filepath=str(path),
                                              use_clip_frame_rate=True, update_scene_duration=True) \
        == {'FINISHED'}
    assert counts() != before and bpy.context.scene.render.fps == 120
    assert bpy.ops.ed.undo() == {'FINISHED'}
    scene = bpy.context.scene  # undo replaces the data: fetch it again
    assert counts() == before and timing(scene) == (24, 1.0, 1, 250)
    assert bpy.ops.ed.redo() == {'FINISHED'}
    assert len(bpy.context.scene.motion_tensor.clips) == 1 and bpy.context.scene.render.fps == 120


@pytest.fixture
def mixed_rates(mocap_dir, tmp_path):
    """A 24 fps and a 30 fps BVH in one folder (one batch)."""
    sources = existing(mocap_dir, ["bvh_fixtures/bvh-toolbox/walk01.bvh",
                                   "bvh_fixtures/bvh-python/test_mocapbank.bvh"])
    for source in sources:
        shutil.copy(source, tmp_path / source.name)
    return [str(tmp_path / s.name) for s in sources]


def test_clips_of_different_rates_are_each_keyed_at_their_own(scene_24, registered, bridge, mixed_rates, capsys,
                                                             names):
    assert import_clips(mixed_rates) == {'FINISHED'}
    printed = capsys.readouterr().out
    assert "different frame rates" not in printed
    assert "keyed at their own 30 fps on the scene's 24 fps timeline" in printed
    walk, mocapbank = scene_24.motion_tensor.clips
    assert (round(walk.fps), round(mocapbank.fps)) == (24, 30) and timing(scene_24) == (24, 1.0, 1, 250)
    # walk01's Frame Time 0.0416667 is 23.99998 fps, the scene's rate (same_rate): its frames on whole frames
    assert walk.action[names.FPS_PROPERTY] == pytest.approx(walk.fps, rel=1e-7)  # the clip's is a float32
    assert (key_frames(bridge, walk.action) == np.arange(1, walk.frames + 1)).all()
    assert mocapbank.action[names.FPS_PROPERTY] == pytest.approx(mocapbank.fps, rel=1e-7)
    keys = key_frames(bridge, mocapbank.action)
    np.testing.assert_allclose(keys[0], 1 + np.arange(mocapbank.frames) * 24 / mocapbank.fps, rtol=0, atol=1e-4)
    for clip in (walk, mocapbank):
        back = bridge.motion_from_action(clip.armature, clip.action)
        assert back.n_frames == clip.frames and back.fps == pytest.approx(clip.fps, rel=1e-7)


def test_clips_of_different_rates_at_the_clip_rate_warn(scene_24, mixed_rates, capsys):
    assert import_clips(mixed_rates, use_clip_frame_rate=True) == {'FINISHED'}
    assert "Clips have different frame rates" in capsys.readouterr().out
    assert round(scene_24.render.fps / scene_24.render.fps_base, 3) == 30.0


def test_a_refresh_follows_the_scene_rate(scene_24, registered, bridge, mocap_dir, names):
    path, = existing(mocap_dir, [CLIP])
    assert bpy.ops.motion_tensor.import_clips(filepath=str(path), use_clip_frame_rate=True) == {'FINISHED'}
    clip = scene_24.motion_tensor.clips[0]
    assert (key_frames(bridge, clip.action) == np.arange(1, clip.frames + 1)).all()
    scene_24.render.fps = 24
    from panel_layout import draw_panels
    assert ("label", f"Captured at 120 fps, {clip.frames} frames, keyed frame for frame: plays 0.2x its speed "
                     "at the scene's 24 fps") in draw_panels(("clips",))
    assert bpy.ops.motion_tensor.import_clips(filepath=str(path)) == {'FINISHED'}
    assert len(scene_24.motion_tensor.clips) == 1 and scene_24.render.fps == 24
    keys = key_frames(bridge, clip.action)
    assert (keys == (1 + np.arange(clip.frames) * 24 / 120).astype(np.float32)).all()
    assert clip.action[names.FPS_PROPERTY] == 120.0
    assert (clip.fps, clip.frames) == (120.0, registered.motion_tensor.formats.load(path).n_frames)
    assert bridge.motion_from_action(clip.armature, clip.action).n_frames == clip.frames


def test_export_of_a_clip_keyed_at_its_own_rate_writes_the_scene_rate(scene_24, registered, mocap_dir, tmp_path):
    path, = existing(mocap_dir, [CLIP])
    assert bpy.ops.motion_tensor.import_clips(filepath=str(path)) == {'FINISHED'}
    exported = tmp_path / "at_24.bvh"
    assert bpy.ops.motion_tensor.export_bvh(filepath=str(exported)) == {'FINISHED'}
    core = registered.motion_tensor
    keyed = core.resample(core.formats.load(path), fps=24)
    again = core.formats.load(exported)
    assert again.n_frames == keyed.n_frames and again.fps == pytest.approx(24, rel=1e-5)
    np.testing.assert_allclose(again.positions(), keyed.positions(), atol=1e-5)


def test_an_fbx_export_of_a_clip_keyed_at_its_time_bakes_the_scene_frames(scene_24, registered, mocap_dir,
                                                                           tmp_path):
    """Blender's FBX exporter bakes the clip at the scene's frames: re-imported, scene frame f holds
    captured frame 5 (f - 1), as the clip showed it (the exporter's float32 axes and unit change
    allowing a tenth of a millimetre)."""
    path, = existing(mocap_dir, [CLIP])
    assert bpy.ops.motion_tensor.import_clips(filepath=str(path), update_scene_duration=True) == {'FINISHED'}
    clip = scene_24.motion_tensor.clips[0]
    frames = np.arange(1, scene_24.frame_end + 1)
    shown = evaluated_heads(clip.armature, frames)
    names = [b.name for b in clip.armature.pose.bones]
    clip.armature.select_set(True)
    fbx = tmp_path / "clip.fbx"
    assert bpy.ops.export_scene.fbx(filepath=str(fbx), use_selection=True, object_types={'ARMATURE'},
                                    bake_anim=True, bake_anim_use_all_actions=False, bake_anim_use_nla_strips=False,
                                    bake_anim_simplify_factor=0.0, add_leaf_bones=False) == {'FINISHED'}
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = 24, 1.0
    assert bpy.ops.import_scene.fbx(filepath=str(fbx)) == {'FINISHED'}
    imported = next(o for o in scene.objects if o.type == 'ARMATURE')
    start, end = imported.animation_data.action.frame_range
    assert end - start + 1 == len(frames)
    again = evaluated_heads(imported, frames + int(start) - 1)
    order = [[b.name for b in imported.pose.bones].index(n) for n in names]
    assert np.abs(again[:, order] - shown).max() < 1e-4


def keyed_as_before(registered, bridge, clip) -> None:
    """Key ``clip`` at the scene's 24 fps, resampled, as Import did before issue 25 §4 (and as a .blend
    saved then holds): 24 keys a second of a 120 Hz capture."""
    captured = registered.motion_tensor.formats.load(clip.source_path)
    bridge.write_action(clip.armature, registered.motion_tensor.resample(captured, fps=24), action=clip.action)


def test_build_analyse_and_add_warn_about_clips_keyed_below_the_model_rate(scene_24, registered, bridge,
                                                                           mocap_dir, capsys):
    folder = mocap_dir / "hdm05" / "cut_amc" / "grabHighR"
    files = [{"name": n} for n in CLIPS["grabHighR"][:2]]
    assert bpy.ops.motion_tensor.import_clips(directory=str(folder), files=files) == {'FINISHED'}
    assert bpy.ops.motion_tensor.build_model(match_scene_timing=False) == {'FINISHED'}
    assert "keyed below" not in capsys.readouterr().out  # every captured frame is keyed, at 24 fps too
    for clip in scene_24.motion_tensor.clips:
        keyed_as_before(registered, bridge, clip)
    assert bpy.ops.motion_tensor.build_model(match_scene_timing=False) == {'FINISHED'}
    names = [c.name for c in scene_24.motion_tensor.clips]
    assert f"2 clip(s) are keyed below the model's 30 fps, so the model misses captured detail: " \
           f"{names[0]} (24 of 120 fps), {names[1]} (24 of 120 fps); re-import them (Import keys every captured " \
           "frame)" in capsys.readouterr().out
    scene_24.motion_tensor.active_clip_index = 0
    assert bpy.ops.motion_tensor.analyse_clip() == {'FINISHED'}
    assert f"1 clip(s) are keyed below the model's 30 fps, so the analysis misses captured detail: " \
           f"{names[0]} (24 of 120 fps)" in capsys.readouterr().out
    new = CLIPS["grabHighR"][2]   # another actor's take, keyed at 24 fps as before too
    assert bpy.ops.motion_tensor.import_clips(directory=str(folder), files=[{"name": new}]) == {'FINISHED'}
    keyed_as_before(registered, bridge, scene_24.motion_tensor.clips[-1])
    scene_24.motion_tensor.active_clip_index = len(scene_24.motion_tensor.clips) - 1
    capsys.readouterr()
    assert bpy.ops.motion_tensor.add_to_model() == {'FINISHED'}
    added = scene_24.motion_tensor.clips[-1].name
    assert f"so the model misses captured detail: {added} (24 of 120 fps)" in capsys.readouterr().out
    assert bpy.ops.motion_tensor.import_clips(directory=str(folder), files=files) == {'FINISHED'}  # the remedy
    # keys at 120 and 24 fps build one model (resampled to the reference's rate), naming the sparse one
    assert bpy.ops.motion_tensor.build_model(match_scene_timing=False) == {'FINISHED'}
    out = capsys.readouterr().out
    assert f"1 clip(s) are keyed below the model's 30 fps, so the model misses captured detail: {added} " \
           "(24 of 120 fps)" in out
    assert bpy.ops.motion_tensor.import_clips(directory=str(folder), files=[{"name": new}]) == {'FINISHED'}
    assert bpy.ops.motion_tensor.build_model(match_scene_timing=False) == {'FINISHED'}
    assert "keyed below" not in capsys.readouterr().out and timing(scene_24) == (24, 1.0, 1, 250)


# --- the model's outputs in a scene at another rate (the model is at 30 fps) -------------------------

def model_motion(registered, scene, blend_timing: bool):
    """The sliders' synthesis at the model's rate, as the core makes it."""
    packed = registered.operators.packed_model
    model = packed.working_model(scene)
    weights = registered.operators.weights.weights_of(scene, model)
    return model, weights, model.synthesize(weights, skeleton=model.tensor.reference_skeleton,
                                            timing=blend_timing)


def played_model_frames(motion, n_keys: int) -> np.ndarray:
    """The model frame scene frame ``1 + k`` (24 fps) should play: its time, through a timing blend's
    frame positions when it has them (written out here, not taken from the extension)."""
    at_model_rate = np.arange(n_keys) * 30 / 24
    timing = motion.metadata.get("timing")
    return at_model_rate if timing is None else np.interp(at_model_rate, np.arange(motion.n_frames),
                                                          timing.frame_positions)


def keyed_values(bridge, action, data_path: str) -> np.ndarray:
    channels, _ = bridge.action_channels(action)
    fcurve = channels.fcurves.find(data_path)
    co = np.empty(2 * len(fcurve.keyframe_points), dtype=np.float32)
    fcurve.keyframe_points.foreach_get("co", co)
    return co[1::2]


def assert_plays_at_its_speed(bridge, names, action, motion, n_keys: int) -> None:
    """``action`` keys ``motion`` (30 fps) at 24 fps: every curve ``n_keys`` keys over the same seconds."""
    assert action[names.FPS_PROPERTY] == 24.0
    keys = key_frames(bridge, action)
    assert keys.shape[1] == n_keys and (keys == np.arange(1, n_keys + 1)).all()
    assert tuple(action.frame_range) == (1, n_keys)
    assert abs(n_keys / 24 - motion.duration) <= 1 / 24


@pytest.mark.parametrize("blend_timing", [False, True])
def test_the_synthesis_in_a_24_fps_scene_plays_at_its_speed(scene, registered, bridge, blend_timing, names):
    """The scene's rate changed after Build: Synthesize keys the 30 fps model's motion 24 times a second,
    scene frame 4 m + 1 showing model frame 5 m, and its estimated error once per key."""
    settings = scene.motion_tensor
    scene.render.fps, scene.render.fps_base = 24, 1.0
    settings.blend_timing = blend_timing
    assert bpy.ops.motion_tensor.synthesize(weights='{"style": [0.8, 0.2]}') == {'FINISHED'}
    model, weights, motion = model_motion(registered, scene, blend_timing)
    assert motion.fps == 30.0 and ("timing" in motion.metadata) == blend_timing
    target = settings.target
    action = target.animation_data.action
    n_keys = math.floor((motion.n_frames - 1) / 30 * 24) + 1
    assert n_keys < motion.n_frames
    assert_plays_at_its_speed(bridge, names, action, motion, n_keys)

    # the pose: scene frame 4 m + 1 is at (4 m) / 24 s = model frame 5 m
    frames = np.arange(1, n_keys + 1, 4)[[0, 1, -1]]
    expected = bridge.to_blender_space(motion.positions()[5 * (frames - 1) // 4], motion.skeleton.up_axis)
    names = [b.name for b in target.pose.bones]
    heads = evaluated_heads(target, frames)[:, [names.index(n) for n in motion.skeleton.names]]
    assert np.abs(heads - expected).max() < float32_tolerance(bridge, motion)

    # the estimated error: the model's curve at the model frame each key plays
    errors = registered.operators.packed_model.leave_one_out_errors(scene, model)
    per_model_frame = registered.motion_tensor.confidence(model, weights, errors)
    expected = np.interp(played_model_frames(motion, n_keys), np.arange(len(per_model_frame)), per_model_frame)
    confidence = keyed_values(bridge, action, f'["{registered.operators.names.CONFIDENCE_PROPERTY}"]')
    np.testing.assert_allclose(confidence, expected, rtol=1e-5, atol=1e-5)
    assert settings.reliability_frames == n_keys


@pytest.mark.parametrize("match_scene_timing", [False, True])
def test_build_in_a_24_fps_scene_keys_the_target_at_the_rate_the_scene_ends_with(scene, registered, bridge,
                                                                                match_scene_timing, names):
    scene.render.fps, scene.render.fps_base = 24, 1.0
    scene.motion_tensor.blend_timing = False  # the mean motion: the model's own frame count
    assert bpy.ops.motion_tensor.build_model(match_scene_timing=match_scene_timing) == {'FINISHED'}
    _, _, motion = model_motion(registered, scene, False)
    action = scene.motion_tensor.target.animation_data.action
    if match_scene_timing:  # the scene takes the model's rate before the target is keyed
        assert scene.render.fps / scene.render.fps_base == 30.0 and action[names.FPS_PROPERTY] == 30.0
        assert key_frames(bridge, action).shape[1] == motion.n_frames
    else:
        assert (scene.render.fps, scene.render.fps_base) == (24, 1.0)
        assert_plays_at_its_speed(bridge, names, action, motion, math.floor((motion.n_frames - 1) / 30 * 24) + 1)


def test_compare_in_a_24_fps_scene_keys_both_figures_at_24_fps(scene, registered, bridge, names):
    scene.render.fps, scene.render.fps_base = 24, 1.0
    assert bpy.ops.motion_tensor.compare(clip_index=0, ranks="dof=8", match_scene_timing=False) == {'FINISHED'}
    render = registered.operators.render
    model = registered.operators.packed_model.scene_model(scene)
    original = model.tensor.motion(registered.operators.work.compare.compare_cell(model, scene.motion_tensor.clips[0]))
    n_keys = math.floor((original.n_frames - 1) / 30 * 24) + 1
    for role in ("original", "reconstruction"):
        assert_plays_at_its_speed(bridge, names, render.role_object(scene, role).animation_data.action, original, n_keys)
    assert bpy.ops.motion_tensor.compare(clip_index=0, ranks="dof=8") == {'FINISHED'}  # Match Scene Timing
    assert scene.render.fps / scene.render.fps_base == 30.0
    for role in ("original", "reconstruction"):
        action = render.role_object(scene, role).animation_data.action
        assert action[names.FPS_PROPERTY] == 30.0 and key_frames(bridge, action).shape[1] == original.n_frames


@pytest.mark.parametrize("blend_timing", [False, True])
def test_a_retarget_of_the_synthesis_in_a_24_fps_scene_keys_its_seconds_with_its_contacts(
        scene, registered, bridge, monkeypatch, blend_timing, names):
    """Retarget reads the synthesis target's 24 fps Action and takes the model's contacts on the model
    frames its keys play; the live sliders then rewrite the retarget the same way."""
    from test_retarget import add_metarig
    operators = registered.operators
    settings = scene.motion_tensor
    scene.render.fps, scene.render.fps_base = 24, 1.0
    settings.blend_timing = blend_timing
    assert bpy.ops.motion_tensor.synthesize(weights='{"style": [0.8, 0.2]}') == {'FINISHED'}
    rig = add_metarig()
    taken = []

    contacts_of = operators.retarget.transfer.synthesis_contacts

    def recorded(synthesis):
        taken.append(contacts_of(synthesis))
        return taken[-1]

    work = importlib.import_module(operators.__name__ + ".work.retarget")  # imported by Retarget's execute
    for taker in (work, operators.retarget.transfer):  # Retarget, the live path
        monkeypatch.setattr(taker, "synthesis_contacts", recorded)
    model = operators.packed_model.scene_model(scene)
    cells = registered.motion_tensor.cell_contacts(model.tensor)

    def expected_contacts(motion, n_keys):
        rows = [[w.weight for w in settings.weights if w.mode == mode] for mode in model.tensor.natural_modes]
        return registered.motion_tensor.blended_contacts(cells, rows)[
            np.rint(played_model_frames(motion, n_keys)).astype(int)]

    for live in (False, True):
        if live:  # a slider moved: the live path keys the synthesis and follows on the rig
            settings.live = True
            style = [w for w in settings.weights if w.mode == "style"]
            style[0].weight, style[1].weight = 0.3, 0.7
        else:
            assert bpy.ops.motion_tensor.retarget(target=rig.name) == {'FINISHED'}
        _, _, motion = model_motion(registered, scene, blend_timing)
        n_keys = math.floor((motion.n_frames - 1) / 30 * 24) + 1
        assert_plays_at_its_speed(bridge, names, settings.target.animation_data.action, motion, n_keys)
        action = rig.animation_data.action
        assert action.get(operators.names.LIVE_RETARGET_PROPERTY) == (rig.name if live else None)
        assert_plays_at_its_speed(bridge, names, action, motion, n_keys)
        assert taken[-1] is not None and taken[-1].shape == (n_keys, 2)
        np.testing.assert_array_equal(taken[-1], expected_contacts(motion, n_keys))


# --- one truth for frame rates (issue 25 §4): a clip's keys hold every captured frame at its time ---

RANKS = {"frame": 12, "dof": 16}


def built_tensor(registered, scene, mocap_dir, use_clip_frame_rate: bool):
    """The model_clips' 8 clips imported into ``scene`` (24 fps) with or without Use Clip Frame Rate, built:
    the tensor's data and E_total at :data:`RANKS`."""
    for style, files in CLIPS.items():
        assert bpy.ops.motion_tensor.import_clips(
            directory=str(mocap_dir / "hdm05" / "cut_amc" / style), files=[{"name": f} for f in files],
            use_clip_frame_rate=use_clip_frame_rate) == {'FINISHED'}
    assert bpy.ops.motion_tensor.build_model(match_scene_timing=False) == {'FINISHED'}
    model = registered.operators.packed_model.scene_model(scene)
    return model.tensor.data, model.truncate(RANKS).e_total()


def test_a_24_fps_import_builds_the_model_of_a_clip_rate_import(scene_24, registered, mocap_dir):
    at_24, e_24 = built_tensor(registered, scene_24, mocap_dir, use_clip_frame_rate=False)
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = 24, 1.0
    at_clip_rate, e_clip_rate = built_tensor(registered, scene, mocap_dir, use_clip_frame_rate=True)
    assert at_24.shape == at_clip_rate.shape
    apart = np.abs(at_24 - at_clip_rate).max() / np.abs(at_clip_rate).max()
    print(f"E_total at {RANKS}: {e_24:.4f} deg from a 24 fps import, {e_clip_rate:.4f} deg at the clips' rate; "
          f"tensors {apart:.2g} apart (relative)")
    assert apart <= 1e-6
    assert abs(e_24 - e_clip_rate) <= 1e-3 * e_clip_rate


def test_keys_at_their_times_read_as_even_however_late_on_the_timeline(registered):
    """Blender keeps key times in float32: a 14-minute 120 Hz capture on a 24 fps timeline ends past frame
    20,000, where float32 steps by 0.002 frames, and its keys, 0.2 frames apart, still read on their
    times; keys moved off the even spacing are read on the whole frames, as Blender plays them."""
    timing = registered.operators.bridge.timing
    times = (1 + np.arange(100_000) * 24 / 120).astype(np.float32).astype(float)
    assert np.abs(np.diff(times) - 0.2).max() > timing.FRAME_TOLERANCE  # float32's own steps, late on
    frames, step = timing.sample_frames(times)
    assert frames is times and step == pytest.approx(0.2, rel=1e-6)
    edited = times[:50].copy()
    edited[20] += 0.05
    frames, step = timing.sample_frames(edited)
    assert step == 1.0 and (frames == np.arange(1, math.ceil(edited[-1]) + 1)).all()
