"""Build as a new user meets it (issue 17): uneven takes, deleted clips, the clips a model uses."""

import bpy
import pytest

from model_clips import CLIPS, import_clips, run_headless_script


def test_readme_headless_script_runs_on_a_plain_hdm05_class_folder(registered, mocap_dir, tmp_path,
                                                                   monkeypatch, capsys):
    """grabHighR: 29 clips, 5 actors with 4-7 takes each (issue 17 #1), the script as it stands."""
    out = tmp_path / "out"
    run_headless_script(mocap_dir / "hdm05" / "cut_amc" / "grabHighR", out, monkeypatch)
    printed = capsys.readouterr().out
    assert "kept 4 of 4–7 takes per actor (common); 9 clips unused" in printed
    settings = bpy.context.scene.motion_tensor
    assert len(settings.clips) == 29
    assert settings.tensor_shape.endswith("actor 5 x style 1 x repetition 4")
    assert "E_mot" in printed and (out / "compare.png").stat().st_size > 1000


@pytest.fixture
def uneven_scene(registered, mocap_dir):
    """The 8 model clips without bk's second grabHighR take: bk has 1 take there, the others 2."""
    bpy.ops.wm.read_homefile(use_empty=True)
    clips = {style: [f for f in files if f != "HDM_bk_grabHighR_006_120.amc"] for style, files in CLIPS.items()}
    import_clips(mocap_dir, clips)
    return bpy.context.scene


def test_common_repetitions_keep_the_first_takes_of_every_cell(uneven_scene, capsys):
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    assert "kept 1 of 1–2 takes per actor and style (common); 3 clips unused" in capsys.readouterr().out
    assert uneven_scene.motion_tensor.tensor_shape.endswith("actor 2 x style 2 x repetition 1")


def test_all_takes_imputed_or_strict(uneven_scene):
    settings = uneven_scene.motion_tensor
    settings.repetitions = 'strict'
    with pytest.raises(RuntimeError, match=r"1 of 8 grid cells have no clip \(actor bk, style grabHighR, "
                                           r"repetition 2\); set Repetitions to Common or All, Imputed, or "
                                           r"include the missing takes$"):
        bpy.ops.motion_tensor.build_model()
    assert not settings.model_hash
    settings.repetitions = 'impute'
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    assert settings.tensor_shape.endswith("actor 2 x style 2 x repetition 2")


def test_a_style_an_actor_lacks_is_advised_on_by_what_would_build_it(registered, mocap_dir):
    """Issue 23 #7: with Repetitions already Common, advise Missing Cells or the takes, not Common."""
    bpy.ops.wm.read_homefile(use_empty=True)
    import_clips(mocap_dir, {"grabHighR": CLIPS["grabHighR"],
                             "depositFloorR": [f for f in CLIPS["depositFloorR"] if "_bk_" not in f]})
    settings = bpy.context.scene.motion_tensor
    assert settings.repetitions == 'common' and settings.fill == 'none'
    cells = "actor bk, style depositFloorR, repetition 1; actor bk, style depositFloorR, repetition 2"
    include = "include takes of bk in depositFloorR (import them, or tick Include)"
    with pytest.raises(RuntimeError) as refused:
        bpy.ops.motion_tensor.build_model()
    assert str(refused.value).strip().endswith(f"2 of 8 grid cells have no clip ({cells}); set Missing Cells "
                                               f"to Impute, or {include}")
    settings.repetitions = 'strict'  # Common would not fill a pair without takes: not advised
    with pytest.raises(RuntimeError) as refused:
        bpy.ops.motion_tensor.build_model()
    assert str(refused.value).strip().endswith(f"set Repetitions to All, Imputed, or {include}")
    assert not settings.model_hash
    settings.repetitions, settings.fill = 'common', 'impute'  # the advice, followed
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    assert settings.tensor_shape.endswith("actor 2 x style 2 x repetition 2")


def test_build_names_clips_whose_armature_or_action_was_deleted(scene):
    settings = scene.motion_tensor
    digest = settings.model_hash
    bk = [c.name for c in settings.clips if c.actor == "bk"]
    bpy.data.actions.remove(settings.clips[0].action)
    with pytest.raises(RuntimeError, match=rf"1 clip\(s\) cannot be read: {settings.clips[0].name} "
                                           r"\(its Action was deleted\); re-import them"):
        bpy.ops.motion_tensor.build_model()
    bpy.data.objects.remove(settings.clips[-1].armature)
    with pytest.raises(RuntimeError) as refused:
        bpy.ops.motion_tensor.build_model()
    assert "5 clip(s) cannot be read" in str(refused.value)
    assert all(f"{name} (its armature was deleted)" in str(refused.value) for name in bk)
    assert settings.model_hash == digest


def test_selecting_clips_for_labels_does_not_choose_the_build_clips(scene):
    settings = scene.motion_tensor
    clips = settings.clips
    for group in ((0, 1), (4, 5)):  # label two groups one after the other, through selection
        for k, clip in enumerate(clips):
            clip.select = k in group
        assert bpy.ops.motion_tensor.set_labels(actor="bd") == {'FINISHED'}
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    assert settings.tensor_shape.endswith("actor 2 x style 2 x repetition 2")  # all 8 clips
    for clip in clips:
        clip.include = clip.style == "grabHighR"
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    assert settings.tensor_shape.endswith("actor 2 x style 1 x repetition 2")
    for clip in clips:
        clip.include = False
    with pytest.raises(RuntimeError, match="tick Include"):
        bpy.ops.motion_tensor.build_model()


def test_a_rebuild_clears_the_comparison_of_the_previous_model(scene, render, tmp_path):
    settings = scene.motion_tensor
    assert bpy.ops.motion_tensor.compare(clip_index=0, ranks="dof=8") == {'FINISHED'}
    n_actions = len(bpy.data.actions)
    settings.representation = 'euler'
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    assert render.role_object(scene, "original") is None and render.role_object(scene, "reconstruction") is None
    assert len(bpy.data.actions) == n_actions - 2
    assert (settings.compare_clip, settings.compare_ranks, settings.compare_e_mot) == ("", "", 0.0)
    assert not bpy.ops.motion_tensor.rate_comparison.poll()
    with pytest.raises(RuntimeError, match="Compare first"):
        bpy.ops.motion_tensor.render_comparison(filepath=str(tmp_path / "x.png"))


def scene_timing(scene):
    return scene.render.fps, scene.render.fps_base, scene.frame_start, scene.frame_end


def test_build_says_when_it_changes_the_scene_timing_and_can_leave_it(scene, capsys):
    settings = scene.motion_tensor
    scene.render.fps, scene.render.fps_base, scene.frame_end = 120, 1.0, 500
    before = scene_timing(scene)
    settings.n_frames = 40
    assert bpy.ops.motion_tensor.build_model(match_scene_timing=False) == {'FINISHED'}
    assert scene_timing(scene) == before and "Scene timing" not in capsys.readouterr().out
    assert bpy.ops.motion_tensor.compare(clip_index=0, match_scene_timing=False) == {'FINISHED'}
    assert scene_timing(scene) == before
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    rate = scene.render.fps / scene.render.fps_base
    shown = int(round(settings.target.animation_data.action.frame_range[1]))  # the mean's blended timing
    assert f"Scene timing set to {rate:.4g} fps, frames 1-{shown} (was 120 fps, frames 1-500); untick Match " \
           "Scene Timing to keep it" in capsys.readouterr().out
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}  # nothing changes: nothing said
    assert "Scene timing" not in capsys.readouterr().out


def test_clips_on_another_skeleton_are_retargeted_onto_the_reference_clips(registered, mocap_dir, capsys):
    """A CMU walk as ASF/AMC and one on iClone's 100-joint BVH rig build one model (issue 14 §4)."""
    bpy.ops.wm.read_homefile(use_empty=True)
    assert bpy.ops.motion_tensor.import_clips(
        filepath=str(mocap_dir / "cmu_asfamc" / "02" / "02_01.amc")) == {'FINISHED'}
    assert bpy.ops.motion_tensor.import_clips(
        filepath=str(mocap_dir / "cmu_bvh_iclone" / "007_02.bvh")) == {'FINISHED'}
    settings = bpy.context.scene.motion_tensor
    asf, iclone = settings.clips
    for clip, actor in ((asf, "cmu_asf"), (iclone, "cmu_iclone")):
        clip.actor, clip.style, clip.repetition = actor, "walk", "1"
    settings.reference_clip = asf.name
    assert bpy.ops.motion_tensor.build_model(match_scene_timing=False) == {'FINISHED'}
    assert f"; retargeted onto {asf.name}'s skeleton: {iclone.name} in " in capsys.readouterr().out
    assert settings.tensor_shape.endswith("actor 2 x style 1 x repetition 1")
    assert 0.0 < settings.e_total < 90.0


def test_export_adds_the_extension_and_reports_the_target(clean_scene, mocap_dir, tmp_path, capsys):
    import_clips(mocap_dir, {"grabHighR": CLIPS["grabHighR"][:1]})
    bpy.context.view_layer.objects.active = bpy.context.scene.motion_tensor.clips[0].armature
    assert bpy.ops.motion_tensor.export_bvh(filepath=str(tmp_path / "take")) == {'FINISHED'}
    assert (tmp_path / "take.bvh").read_text().startswith("HIERARCHY")
    assert f"to {tmp_path / 'take.bvh'}" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["take.bvh"]


def test_build_reports_the_capture_glitches_it_repaired(scene, capsys):
    """Issue 21 §2, §5: HDM_bk_depositFloorR_007 turns its right thigh round at frame 138 and back at 206."""
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    printed = capsys.readouterr().out
    assert "HDM_bk_depositFloorR_007_120: rfemur flip, frames 138–206, repaired" in printed
    built = next(line for line in printed.splitlines() if "Built a " in line)
    assert "; 1 capture glitch repaired in 1 clip (listed in the Info log); " in built
    assert "aligned" not in printed  # these actors' joints agree


def test_build_reports_the_joints_it_aligned(registered, mocap_dir, capsys):
    """Issue 21 §3, §5: bd's left wrist sits ~150° about the forearm from dg's in hopBothLegs1hops."""
    bpy.ops.wm.read_homefile(use_empty=True)
    import_clips(mocap_dir, {"hopBothLegs1hops": ["HDM_bd_hopBothLegs1hops_001_120.amc",
                                                  "HDM_bd_hopBothLegs1hops_002_120.amc",
                                                  "HDM_dg_hopBothLegs1hops_022_120.amc",
                                                  "HDM_dg_hopBothLegs1hops_023_120.amc"]})
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    printed = capsys.readouterr().out
    aligned = [line for line in printed.splitlines() if "about the bone" in line]
    assert len(aligned) == 1 and aligned[0].startswith("Info: HDM_bd_hopBothLegs1hops_*: lwrist turned ~")
    assert aligned[0].endswith("° about the bone against the other clips; aligned")
    built = next(line for line in printed.splitlines() if "Built a " in line)
    assert "; 1 joint aligned (lwrist) in 2 clips (listed in the Info log); " in built
    assert "repaired" not in printed
