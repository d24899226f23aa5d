"""The public load API on the real clips: every manifest file, HDM05 geometry, labels."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import motion_tensor as mt
from motion_tensor import MocapFormatError, MotionTensorError
from motion_tensor.formats.naming import clip_labels, parse_clip_name
from conftest import REPO_ROOT

EPS = np.finfo(float).eps  # norms of unit directions times lengths: a few roundings
HDM05_METRES_PER_UNIT = 0.0254 / 0.45  # :units length 0.45: a unit is 1/0.45 inch


@pytest.fixture(scope="module")
def all_clips(mocap_dir):
    return mt.load_many(mocap_dir)


def listed_frames(row: dict) -> int | None:
    """The manifest's frame count: a leading number, possibly followed by notes."""
    match = re.match(r"\s*(\d+)", row["frames"])
    return int(match.group(1)) if match else None


def test_every_manifest_file_loads_with_its_frame_count(mocap_dir, manifest):
    problems = []
    for row in manifest:
        motion = mt.load(mocap_dir / row["path"])
        expected = listed_frames(row)
        if row["format"] == "ASF":
            expected = 1  # a skeleton loads as its rest pose
        if motion.n_frames != expected:
            problems.append(f"{row['path']}: {motion.n_frames} frames, manifest says {row['frames']}")
        if not np.isfinite(motion.positions()).all():
            problems.append(f"{row['path']}: non-finite positions")
    assert problems == []
    assert {row["format"] for row in manifest} == {"AMC", "ASF", "BVH"}


def test_load_many_of_the_folder_reads_every_clip(mocap_dir, manifest, all_clips):
    clips = {row["path"] for row in manifest if row["format"] != "ASF"}
    assert {str(Path(m.source).relative_to(mocap_dir)) for m in all_clips} == clips


def hdm05_clips(clips):
    return [m for m in clips if m.labels.get("dataset") == "HDM05"]


def test_hdm05_bone_lengths_are_asf_lengths_in_metres(mocap_dir):
    for asf in sorted((mocap_dir / "hdm05/cut_amc/asf").glob("HDM_*.asf")):
        skeleton = mt.read_asf(asf)
        text = asf.read_text(encoding="latin-1")
        lengths = dict(re.findall(r"name\s+(\S+)\s+direction[^\n]*\n\s*length\s+(\S+)", text))
        assert len(lengths) == 30
        for joint in range(1, skeleton.n_joints):
            parent = skeleton.parents[joint]
            if parent > 0:  # joint sits at the end of its parent bone
                np.testing.assert_allclose(
                    np.linalg.norm(skeleton.offsets[joint]),
                    float(lengths[skeleton.names[parent]]) * HDM05_METRES_PER_UNIT, rtol=8 * EPS)
        for joint, tip in skeleton.end_sites.items():
            np.testing.assert_allclose(np.linalg.norm(tip),
                                       float(lengths[skeleton.names[joint]]) * HDM05_METRES_PER_UNIT,
                                       rtol=8 * EPS)


def test_hdm05_first_frames_stand_on_the_floor(all_clips):
    clips = hdm05_clips(all_clips)
    assert len(clips) == 144
    for motion in clips:
        heights = motion[0].positions()[0, :, 1]
        assert 1.25 <= heights.max() - heights.min() <= 1.80, motion.name
        assert abs(heights.min()) <= 0.07, motion.name
        # Upright: head well above the root, the root above both ankles.
        skeleton = motion.skeleton
        root, head = heights[0], heights[skeleton.index("head")]
        assert head - root > 0.4, motion.name
        assert root > max(heights[skeleton.index("lfoot")], heights[skeleton.index("rfoot")]), \
            motion.name


def test_hdm05_labels_and_repetition_ranks(all_clips, manifest):
    actor_and_class = {row["path"].rsplit("/", 1)[-1][:-4]: (row["actor"], row["class"])
                       for row in manifest if row["path"].startswith("hdm05/")}
    for motion in hdm05_clips(all_clips):
        assert (motion.labels["actor"], motion.labels["style"]) == actor_and_class[motion.name]
        assert motion.labels["take"] == int(motion.name.split("_")[-2])
    groups = {}
    for motion in hdm05_clips(all_clips):
        key = (motion.labels["actor"], motion.labels["style"])
        groups.setdefault(key, []).append((motion.labels["take"], motion.labels["repetition"]))
    for members in groups.values():
        members.sort()
        assert [rank for _, rank in members] == list(range(1, len(members) + 1))
    by_name = {m.name: m for m in all_clips}
    assert by_name["HDM_bk_depositFloorR_008_120"].labels["repetition"] == 2


def test_repetition_is_ranked_within_the_given_files(mocap_dir):
    folder = mocap_dir / "hdm05/cut_amc/depositFloorR"
    chosen = [folder / "HDM_bk_depositFloorR_009_120.amc", folder / "HDM_bk_depositFloorR_008_120.amc"]
    motions = mt.load_many(chosen)
    assert [m.labels["repetition"] for m in motions] == [2, 1]
    assert [m.labels["take"] for m in motions] == [9, 8]
    assert motions[0].skeleton is motions[1].skeleton
    assert mt.load(chosen[0]).labels["repetition"] == 1


def test_cmu_labels_and_rate(all_clips):
    cmu = {m.name: m for m in all_clips if m.labels.get("dataset") == "CMU" and m.source.endswith(".amc")}
    assert sorted(cmu) == ["02_01", "02_02", "02_03", "02_04", "03_01", "03_02"]
    assert cmu["02_03"].labels == {"dataset": "CMU", "actor": "02", "style": None, "take": 3,
                                   "repetition": 3}
    assert all(m.fps == 120 and m.metadata["fps_source"] == "default" for m in cmu.values())
    assert mt.load(cmu["02_03"].source, fps=60).fps == 60


#: Public names the issues list (formats and kinematics, physics, warping and preprocessing);
#: acceptance checks beyond this suite call them from the top level.
ISSUE_NAMES = {
    2: ["load", "load_many", "save_bvh", "Motion", "Skeleton", "MocapFormatError"],
    3: ["segment_map", "center_of_mass", "com_acceleration", "segment_angular_momenta",
        "motion_features", "flight_phases"],
    4: ["cost_matrix", "dtw_path", "multiscale_dtw_path", "warp_to_reference", "align_motions",
        "orientation_filter", "normalize_root", "resample", "preprocess"],
}


@pytest.mark.parametrize("issue", sorted(ISSUE_NAMES))
def test_issue_names_are_public_at_the_top_level(issue):
    missing = [name for name in ISSUE_NAMES[issue]
               if name not in mt.__all__ or not callable(getattr(mt, name, None))]
    assert missing == []
    assert issubclass(mt.MocapFormatError, ValueError)


def test_name_parsing():
    assert parse_clip_name("HDM_tr_elbowToKnee1RepsLelbowStart_013_120") == {
        "dataset": "HDM05", "actor": "tr", "style": "elbowToKnee1RepsLelbowStart", "take": 13,
        "fps": 120.0}
    assert parse_clip_name("HDM_bd_01-01_01_120")["style"] == "01-01"
    assert parse_clip_name("007_12") == {"dataset": "CMU", "actor": "007", "style": None, "take": 12}
    assert parse_clip_name("walk01") == {}
    assert clip_labels(["walk01", "HDM_bd_x_005_120", "HDM_bd_x_002_120", "HDM_mm_x_003_120"]) == [
        {},
        {"dataset": "HDM05", "actor": "bd", "style": "x", "take": 5, "repetition": 2},
        {"dataset": "HDM05", "actor": "bd", "style": "x", "take": 2, "repetition": 1},
        {"dataset": "HDM05", "actor": "mm", "style": "x", "take": 3, "repetition": 1},
    ]


def test_load_dispatch_errors(tmp_path, mocap_dir):
    with pytest.raises(MocapFormatError, match="unsupported file type '.txt'"):
        mt.load(tmp_path / "clip.txt")
    with pytest.raises(MocapFormatError, match="cannot read"):
        mt.load(tmp_path / "missing.bvh")
    amc = mocap_dir / "cmu_asfamc/02/02_01.amc"
    with pytest.raises(MotionTensorError, match="scale= applies to BVH"):
        mt.load(amc, scale=0.01)
    upper = tmp_path / "02_01.AMC"
    upper.write_bytes(amc.read_bytes())
    assert mt.load(upper, skeleton=mt.read_asf(mocap_dir / "cmu_asfamc/02/02.asf")).n_frames == 343


def test_asf_loads_as_rest_pose(mocap_dir):
    motion = mt.load(mocap_dir / "cmu_asfamc/02/02.asf")
    assert motion.n_frames == 1 and motion.metadata["rest_pose"]
    np.testing.assert_allclose(motion.positions()[0], motion.skeleton.rest_positions())


def test_info_table_row_of_every_clip(mocap_dir, manifest, all_clips):
    """Every clip of the manifest gets its row: counts as listed, units detected, a human height.

    Rows of the clips loaded once for this module (the command's own loading is
    run by the next test)."""
    from motion_tensor.__main__ import clip_row
    from motion_tensor.formats.bvh import UNIT_SCALES

    rows = [clip_row(Path(m.source).relative_to(mocap_dir).as_posix(), m) for m in all_clips]
    by_file = {row[0]: row for row in rows}
    clips = [row for row in manifest if row["format"] != "ASF"]
    assert sorted(by_file) == sorted(row["path"] for row in clips)
    wrong = []
    for listed in clips:
        file, fmt, frames, fps, duration, joints, height, units = by_file[listed["path"]]
        rate = float(listed["fps"].split()[0])
        if (fmt, int(frames)) != (listed["format"], listed_frames(listed)) \
                or float(fps) != float(f"{rate:.4g}") \
                or abs(float(duration) - int(frames) / rate) > 0.006:
            wrong.append(by_file[listed["path"]])
        # Unit inference (BVH) and the ASF declaration (AMC) both show in the height.
        if not 1.45 <= float(height) <= 1.90:
            wrong.append(by_file[listed["path"]])
        expected_units = UNIT_SCALES if fmt == "BVH" else ("1/0.45 inch (0.0564444 m), deg",)
        if units not in expected_units:
            wrong.append(by_file[listed["path"]])
    assert wrong == []


def test_info_command_prints_the_table(mocap_dir):
    result = subprocess.run(
        [sys.executable, "-m", "motion_tensor", "info", "--data", str(mocap_dir / "cmu_asfamc")],
        cwd=REPO_ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0].split()[:4] == ["file", "format", "frames", "fps"]
    row = next(line for line in lines if line.startswith("02/02_01.amc")).split()
    assert row[1:6] == ["AMC", "343", "120", "2.86", "31"]
    assert 1.4 < float(row[6]) < 2.0
    assert "6 clips" in result.stdout


def test_info_command_reads_motion_tensor_data_by_default(mocap_dir):
    environment = {**os.environ, "MOTION_TENSOR_DATA": str(mocap_dir / "cmu_asfamc" / "03")}
    result = subprocess.run([sys.executable, "-m", "motion_tensor", "info"], cwd=REPO_ROOT,
                            env=environment, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "2 clips, 797 frames" in result.stdout
