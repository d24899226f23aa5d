"""Batch Retarget (issue 26 §2): a folder written by our own code from ../shared/mocap clips, onto
Rigify's metarig, one Action and one FBX per good file, the bad ones skipped and named."""

import bpy
import numpy as np
import pytest
from test_retarget import add_metarig


@pytest.fixture
def folder(registered, mocap_dir, tmp_path):
    """Two good takes (a CMU walk, an HDM05 grab), a file cut off in its hierarchy, a rig without legs."""
    core = registered.motion_tensor
    root = tmp_path / "library"
    (root / "walks").mkdir(parents=True)
    core.save_bvh(core.load(mocap_dir / "cmu_asfamc/02/02_01.amc")[:240], root / "walks" / "02_01.bvh")
    core.save_bvh(core.load(mocap_dir / "hdm05/cut_amc/grabHighR/HDM_bd_grabHighR_001_120.amc")[:120],
                  root / "HDM_bd_grabHighR_001_120.bvh")
    text = (root / "walks" / "02_01.bvh").read_text()
    (root / "walks" / "cut_off.bvh").write_text(text[:text.index("MOTION") // 2])
    arms = core.Skeleton(["Chest", "LeftArm", "RightArm"], [-1, 0, 0], [[0, 1.4, 0], [0.2, 0, 0], [-0.2, 0, 0]])
    core.save_bvh(core.Motion(arms, 30, np.tile([0, 1.4, 0], (4, 1)), np.tile([1.0, 0, 0, 0], (4, 3, 1)),
                              name="arms"), root / "arms_only.bvh")
    return root


def test_a_folder_onto_the_metarig_one_action_and_fbx_per_good_file(clean_scene, folder, tmp_path, capfd):
    rig = add_metarig()
    clean_scene.render.fps = 30
    frames = (clean_scene.frame_start, clean_scene.frame_end)
    actions = set(bpy.data.actions)
    out = tmp_path / "fbx"
    assert bpy.ops.motion_tensor.batch_retarget(directory=str(folder), target=rig.name,
                                                output=str(out)) == {'FINISHED'}
    made = {a.name: a for a in set(bpy.data.actions) - actions}
    assert sorted(made) == ["02_01 -> metarig", "HDM_bd_grabHighR_001_120 -> metarig"]
    report = capfd.readouterr().out
    summary = next(line for line in report.splitlines() if "Retargeted 2 of 4 files onto metarig" in line)
    assert "skipped 2: arms_only.bvh" in summary and "cut_off.bvh" in summary
    # 240 frames at 120 Hz (the BVH's) keyed at the scene's 30 fps; the grab's 120 frames alike
    assert [f for f in made["02_01 -> metarig"].frame_range] == [1, 60]
    assert sorted(p.name for p in out.iterdir()) == ["02_01.fbx", "HDM_bd_grabHighR_001_120.fbx"]
    assert rig.animation_data.action is None                   # the rig plays what it played before
    assert (clean_scene.frame_start, clean_scene.frame_end) == frames   # the user's range, as it was
    # the FBX holds the rig alone, baked over the Action's frames
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.context.scene.render.fps = 30
    assert bpy.ops.import_scene.fbx(filepath=str(out / "02_01.fbx")) == {'FINISHED'}
    imported = [o for o in bpy.context.scene.objects]
    assert [o.type for o in imported] == ['ARMATURE']
    first, last = imported[0].animation_data.action.frame_range
    assert last - first + 1 == 60


def test_root_motion_on_the_object_and_nothing_left_when_no_file_fits(clean_scene, folder):
    rig = add_metarig()
    actions = set(bpy.data.actions)
    with pytest.raises(RuntimeError, match="none of the 2 files could be retargeted"):
        bpy.ops.motion_tensor.batch_retarget(directory=str(folder), files=[{"name": "arms_only.bvh"},
                                                                           {"name": "walks/cut_off.bvh"}],
                                             target=rig.name)
    assert set(bpy.data.actions) == actions
    assert bpy.ops.motion_tensor.batch_retarget(directory=str(folder), files=[{"name": "walks/02_01.bvh"}],
                                                target=rig.name, root_motion='OBJECT') == {'FINISHED'}
    action = bpy.data.actions["02_01 -> metarig"]
    rig.animation_data.action = action
    if bpy.app.version >= (4, 4, 0):
        rig.animation_data.action_slot = action.slots[0]
    start, end = (int(f) for f in action.frame_range)
    bpy.context.scene.frame_set(start)
    begin = np.array(rig.matrix_world.translation)
    bpy.context.scene.frame_set(end)
    travel = np.linalg.norm(np.array(rig.matrix_world.translation)[:2] - begin[:2])
    print(f"the object travels {travel:.3f} m over the walk's {end - start + 1} frames")
    assert travel > 0.5
