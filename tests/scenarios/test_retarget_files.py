"""A folder retargeted in one go (issue 26 §2): retarget_files and ``python -m motion_tensor retarget``."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

import motion_tensor as mt
from motion_tensor.__main__ import main
from motion_tensor.errors import MotionTensorError
from motion_tensor.skeleton import Skeleton

from test_root_motion_modes import floor, mid_hip

# save_bvh writes lengths to 1e-9 m and angles to 1e-8 degrees; a round trip holds 1e-6 m.
ROUND_TRIP = 1e-6


@pytest.fixture(scope="module")
def library(mocap_dir, tmp_path_factory):
    """A user's folder written by our own code from real clips: BVH takes in two subfolders, a
    CMU AMC clip beside its ASF, a file cut off in its hierarchy and a skeleton without legs."""
    root = tmp_path_factory.mktemp("library")
    walk = mt.load(mocap_dir / "cmu_asfamc/02/02_01.amc")[:240]
    grab = mt.load(mocap_dir / "hdm05/cut_amc/grabHighR/HDM_bd_grabHighR_001_120.amc")[:120]
    (root / "walks").mkdir()
    (root / "hdm05").mkdir()
    mt.save_bvh(walk, root / "walks" / "02_01.bvh")
    mt.save_bvh(grab, root / "hdm05" / "HDM_bd_grabHighR_001_120.bvh")
    (root / "cmu").mkdir()
    shutil.copy(mocap_dir / "cmu_asfamc/02/02_02.amc", root / "cmu")
    shutil.copy(mocap_dir / "cmu_asfamc/02/02.asf", root / "cmu")
    text = (root / "walks" / "02_01.bvh").read_text()
    (root / "walks" / "cut_off.bvh").write_text(text[:text.index("MOTION") // 2])
    arms = Skeleton(["Chest", "LeftArm", "RightArm"], [-1, 0, 0], [[0, 1.4, 0], [0.2, 0, 0], [-0.2, 0, 0]])
    mt.save_bvh(mt.Motion(arms, 30, np.tile([0, 1.4, 0], (4, 1)), np.tile([1.0, 0, 0, 0], (4, 3, 1)),
                          name="arms"), root / "arms_only.bvh")
    return root


@pytest.fixture(scope="module")
def rig(mocap_dir):
    """A Mixamo-named rig in centimetres."""
    return mt.load(mocap_dir / "bvh_fixtures/bvh-python/test_freebvh.bvh").skeleton


def test_every_file_gives_a_result_or_a_named_skip_in_order(library, rig):
    items = list(mt.retarget_files(library, rig))
    assert [item.path.relative_to(library).as_posix() for item in items] == [
        "arms_only.bvh", "cmu/02_02.amc", "hdm05/HDM_bd_grabHighR_001_120.bvh", "walks/02_01.bvh",
        "walks/cut_off.bvh"]
    skipped = {item.path.name: item.reason for item in items if item.skipped}
    assert set(skipped) == {"arms_only.bvh", "cut_off.bvh"}
    assert "arms_only.bvh" in skipped["arms_only.bvh"] and "could not find" in skipped["arms_only.bvh"]
    assert "cut_off.bvh" in skipped["cut_off.bvh"]
    for item in items:
        if not item.skipped:                         # the same as one retarget call, feet fixed
            expected = mt.retarget(mt.load(item.path), rig, fix_feet=True)
            assert item.result.mode == "KEEP" and item.result.motion.skeleton is rig
            assert np.array_equal(item.result.motion.root_translation, expected.root_translation)
            # which target joints took the motion: what a caller keys (Blender's Batch Retarget)
            assert item.bone_map == mt.find_bone_map(mt.load(item.path), rig).pairs


def test_a_bone_map_the_file_does_not_fit_skips_it_naming_the_joints(library, rig):
    walk = mt.load(library / "walks" / "02_01.bvh")
    preset = library.parent / "walk_map.json"
    mt.save_bone_map(mt.find_bone_map(walk, rig), preset)
    items = list(mt.retarget_files([library / "walks" / "02_01.bvh", library / "arms_only.bvh"],
                                   rig, preset, fix_feet=False))
    assert not items[0].skipped
    assert items[1].skipped and "arms_only" in items[1].reason and "lacks: head, lclavicle, lfemur" in items[1].reason


@pytest.mark.parametrize("call, message", [
    (dict(root_motion="in place"), "'KEEP', 'IN_PLACE', 'OBJECT'"),
    (dict(target="rig.bvh"), "Skeleton or a Motion"),
])
def test_what_no_file_can_fix_is_refused_before_reading_any(library, rig, call, message):
    arguments = {"target": rig, **call}
    with pytest.raises(MotionTensorError, match=message):
        mt.retarget_files(library, **arguments)


def _run(capsys, *argv):
    status = main(["retarget", *map(str, argv)])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_the_command_writes_one_bvh_per_clip_and_names_the_skipped(library, rig, tmp_path, capsys,
                                                                    mocap_dir):
    out = tmp_path / "out"
    status, printed, errors = _run(capsys, library, "--target",
                                   mocap_dir / "bvh_fixtures/bvh-python/test_freebvh.bvh", "--out", out)
    assert status == 1                                          # some were skipped
    written = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    assert written == ["cmu/02_02.bvh", "hdm05/HDM_bd_grabHighR_001_120.bvh", "walks/02_01.bvh"]
    assert "retargeted 3, skipped 2" in printed
    assert "arms_only.bvh" in printed and "cut_off.bvh" in printed       # named in the summary
    assert "[5/5]" in printed + errors                                   # progress per file
    # The files hold the retargeted clips, in the rig's units (centimetres).
    for item in mt.retarget_files(library, rig):
        if item.skipped:
            continue
        again = mt.load(out / item.path.relative_to(library).with_suffix(".bvh"))
        assert again.metadata["units"] == "cm"
        assert again.skeleton.names == rig.names
        assert np.abs(again.positions() - item.result.motion.positions()).max() < ROUND_TRIP


def test_the_command_removes_the_travel_in_place(library, tmp_path, capsys, mocap_dir):
    out = tmp_path / "out"
    status, printed, _ = _run(capsys, library, "--files", "walks/02_01.bvh", "--target",
                              mocap_dir / "bvh_fixtures/bvh-python/test_freebvh.bvh", "--out", out,
                              "--root-motion", "IN_PLACE", "--no-fix-feet")
    assert status == 0 and "retargeted 1, skipped 0" in printed
    walk = mt.load(out / "walks" / "02_01.bvh")
    hips = mid_hip(walk)[:, floor(walk)]
    assert np.linalg.norm(hips - hips.mean(axis=0), axis=1).max() < 0.05


def test_object_root_motion_is_refused_for_bvh_files_before_any_work(library, tmp_path, capsys,
                                                                     mocap_dir):
    out = tmp_path / "out"
    status, _, errors = _run(capsys, library, "--target",
                             mocap_dir / "bvh_fixtures/bvh-python/test_freebvh.bvh", "--out", out,
                             "--root-motion", "OBJECT")
    assert status == 2 and "a BVH file has none" in errors
    assert not out.exists()


def test_an_output_that_cannot_be_written_is_a_skip_and_leaves_nothing(library, tmp_path, capsys,
                                                                       mocap_dir):
    out = tmp_path / "out"
    (out / "walks").mkdir(parents=True)
    (out / "walks" / "02_01.bvh").mkdir()                 # a folder where the file would go
    status, printed, _ = _run(capsys, library, "--files", "walks/02_01.bvh", "cmu/02_02.amc",
                              "--target", mocap_dir / "bvh_fixtures/bvh-python/test_freebvh.bvh",
                              "--out", out, "--no-fix-feet")
    assert status == 1 and "retargeted 1, skipped 1" in printed and "02_01.bvh" in printed
    assert sorted(p.name for p in out.rglob("*")) == ["02_01.bvh", "02_02.bvh", "cmu", "walks"]
    assert (out / "walks" / "02_01.bvh").is_dir()         # untouched, no temporary file beside it


def test_two_clips_with_one_output_name_write_the_first_and_skip_the_second(library, tmp_path, capsys,
                                                                            mocap_dir):
    folder = tmp_path / "clips"
    folder.mkdir()
    for name in ("02_02.amc", "02.asf"):
        shutil.copy(library / "cmu" / name, folder)
    shutil.copy(library / "walks" / "02_01.bvh", folder / "02_02.bvh")
    out = tmp_path / "out"
    status, printed, _ = _run(capsys, folder, "--target",
                              mocap_dir / "bvh_fixtures/bvh-python/test_freebvh.bvh", "--out", out,
                              "--no-fix-feet")
    assert status == 1 and "retargeted 1, skipped 1" in printed
    assert "02_02.bvh: its output" in printed and "is already 02_02.amc's" in printed
    assert mt.load(out / "02_02.bvh").n_frames == mt.load(folder / "02_02.amc").n_frames
