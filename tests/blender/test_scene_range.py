"""The scene's frame range holds what Synthesize and Retarget key (issue 23 #4): extended and said so with
Match Scene Timing on, a warning with it off; never changed without a word."""

import json

import bpy



def add_metarig():
    import addon_utils
    addon_utils.enable("rigify", default_set=True)
    assert bpy.ops.object.armature_human_metarig_add() == {'FINISHED'}
    return bpy.context.object


def last_key(obj) -> int:
    return int(round(obj.animation_data.action.frame_range[1]))


def test_build_sets_the_range_of_the_motion_it_shows(scene, capsys):
    """The mean motion's blended timing is longer than the model's 40 frames: Build's range holds it."""
    scene.motion_tensor.n_frames = 40
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    end = last_key(scene.motion_tensor.target)
    assert end > 40 and (scene.frame_start, scene.frame_end) == (1, end)
    assert capsys.readouterr().out.count("Scene timing set to") == 1  # said once
    scene.frame_end = 10
    assert bpy.ops.motion_tensor.build_model(match_scene_timing=False) == {'FINISHED'}
    assert scene.frame_end == 10 and f"has frames 1-{end}, the scene plays frames 1-10" in capsys.readouterr().out


def test_synthesize_extends_a_shorter_range_and_says_so(scene, capsys):
    longest = {"style": {"depositFloorR": 0.5, "grabHighR": 0.5}}
    scene.frame_start, scene.frame_end = 1, 10  # shorter than any synthesis of this model
    capsys.readouterr()
    assert bpy.ops.motion_tensor.synthesize(weights=json.dumps(longest), match_scene_timing=False) == {'FINISHED'}
    printed = capsys.readouterr().out
    end = last_key(scene.motion_tensor.target)
    assert (scene.frame_start, scene.frame_end) == (1, 10) and end > 10
    assert f"has frames 1-{end}, the scene plays frames 1-10: playback and renders cut it; tick Match " \
           "Scene Timing" in printed and "Warning" in printed
    assert bpy.ops.motion_tensor.synthesize(weights=json.dumps(longest)) == {'FINISHED'}
    printed = capsys.readouterr().out
    assert (scene.frame_start, scene.frame_end) == (1, end)
    assert f"Scene frame range extended to 1-{end} for " in printed and "(was frames 1-10)" in printed
    assert bpy.ops.motion_tensor.synthesize(weights=json.dumps(longest)) == {'FINISHED'}
    assert "Scene frame range" not in capsys.readouterr().out  # it holds the result: nothing to say
    scene.frame_end = end + 40  # a longer range is the user's: kept
    assert bpy.ops.motion_tensor.synthesize(weights=json.dumps(longest)) == {'FINISHED'}
    assert scene.frame_end == end + 40


def test_retarget_extends_a_shorter_range_and_says_so(clean_scene, mocap_dir, capsys):
    assert bpy.ops.motion_tensor.import_clips(
        directory=str(mocap_dir / "hdm05" / "cut_amc" / "grabHighR"),
        files=[{"name": "HDM_bd_grabHighR_001_120.amc"}]) == {'FINISHED'}
    source = clean_scene.motion_tensor.clips[0].armature
    rig = add_metarig()
    clean_scene.frame_end = 20
    capsys.readouterr()
    assert bpy.ops.motion_tensor.retarget(source=source.name, target=rig.name,
                                          match_scene_timing=False) == {'FINISHED'}
    end = last_key(rig)
    assert clean_scene.frame_end == 20 < end
    assert f"has frames 1-{end}, the scene plays frames 1-20" in capsys.readouterr().out
    assert bpy.ops.motion_tensor.retarget(source=source.name, target=rig.name) == {'FINISHED'}
    assert clean_scene.frame_end == end
    assert f"Scene frame range extended to 1-{end}" in capsys.readouterr().out

