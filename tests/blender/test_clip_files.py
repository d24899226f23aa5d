"""Clip files a new user meets (issue 23): a BVH without frames, a truncated one, Clear after Build."""

import bpy
import pytest

WALK = "cmu_bvh_iclone/007_01.bvh"  # 157 frames


def state():
    """What a refused operator must leave as it was."""
    return (sorted(o.name for o in bpy.data.objects), sorted(a.name for a in bpy.data.actions),
            [c.name for c in bpy.context.scene.motion_tensor.clips])


def frame_lines(path):
    """The text up to and including 'Frame Time:', and the frame lines after it."""
    lines = path.read_text().splitlines(keepends=True)
    first = next(i for i, line in enumerate(lines) if line.startswith("Frame Time")) + 1
    return "".join(lines[:first]), lines[first:]


def test_a_bvh_without_frames_is_refused_by_name(clean_scene, mocap_dir, tmp_path):
    head, _ = frame_lines(mocap_dir / WALK)
    empty = tmp_path / "no_frames.bvh"
    empty.write_text(head.replace("Frames: 157", "Frames: 0"))
    assert bpy.ops.motion_tensor.import_clips(filepath=str(mocap_dir / WALK)) == {'FINISHED'}
    before = state()
    with pytest.raises(RuntimeError, match=r"no_frames\.bvh.*the file has no frames") as refused:
        bpy.ops.motion_tensor.import_clips(filepath=str(empty))
    assert "Traceback" not in str(refused.value)
    assert state() == before


@pytest.fixture
def truncated(mocap_dir, tmp_path):
    """007_01.bvh cut off in its 101st frame line: 100 of its 157 frames are whole."""
    head, frames = frame_lines(mocap_dir / WALK)
    path = tmp_path / "007_01.bvh"
    path.write_text(head + "".join(frames[:100]) + frames[100][:len(frames[100]) // 2])
    return path


def test_a_truncated_bvh_warns_on_import_and_on_build(clean_scene, mocap_dir, truncated, capsys):
    warning = "007_01.bvh: truncated, kept 100 of 157 frames"
    assert bpy.ops.motion_tensor.import_clips(filepath=str(truncated), use_clip_frame_rate=True) == {'FINISHED'}
    printed = capsys.readouterr().out
    assert f"Warning: 1 clip file(s) were not read whole: {warning}" in printed
    assert clean_scene.motion_tensor.clips[0].frames == 100
    whole = ["007_02.bvh", "007_03.bvh"]
    assert bpy.ops.motion_tensor.import_clips(directory=str(mocap_dir / "cmu_bvh_iclone"),
                                              files=[{"name": n} for n in whole],
                                              use_clip_frame_rate=True) == {'FINISHED'}
    assert "truncated" not in capsys.readouterr().out  # the other files are whole
    clips = clean_scene.motion_tensor.clips
    for repetition, clip in enumerate(clips, 1):
        clip.actor, clip.style, clip.repetition = "07", "walk", str(repetition)
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    built = capsys.readouterr().out
    assert f"Warning: 1 clip file(s) were not read whole: {warning}" in built
    clips[0].include = False  # Build no longer reads it: nothing to repeat
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    assert "truncated" not in capsys.readouterr().out


def test_a_complete_reimport_drops_the_warning(clean_scene, registered, mocap_dir, truncated):
    stored = registered.operators.names.IMPORT_WARNING  # what Build repeats
    assert bpy.ops.motion_tensor.import_clips(filepath=str(truncated)) == {'FINISHED'}
    clip = clean_scene.motion_tensor.clips[0]
    assert clip[stored] == "truncated, kept 100 of 157 frames"
    truncated.write_text((mocap_dir / WALK).read_text())
    assert bpy.ops.motion_tensor.import_clips(filepath=str(truncated)) == {'FINISHED'}
    assert clip.frames == 157 and stored not in clip


def test_clear_after_build_and_compare_removes_every_clip(scene):
    settings = scene.motion_tensor
    assert bpy.ops.motion_tensor.compare(clip_index=0, ranks="frame=20 dof=26") == {'FINISHED'}
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    clips = [(c.action.name, c.armature.name) for c in settings.clips]
    assert bpy.ops.motion_tensor.clear_clips() == {'FINISHED'}
    assert len(settings.clips) == 0
    assert not any(action in bpy.data.actions or armature in bpy.data.objects for action, armature in clips)
    assert settings.target is not None and settings.target.name in bpy.data.objects  # the model's, kept
