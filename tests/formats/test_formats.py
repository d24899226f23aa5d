"""The format table, skeleton lookup and cache, and load_many's per-file errors and progress."""

from __future__ import annotations

import shutil

import pytest

import motion_tensor as mt
from motion_tensor import MocapFormatError, MotionTensorError
from motion_tensor.formats import CLIP_SUFFIXES, FORMATS, SkeletonCache, clip_paths, format_of


def test_one_row_per_format_and_filters_from_the_table():
    assert [f.name for f in FORMATS] == ["AMC", "BVH", "ASF"]
    suffixes = [s for f in FORMATS for s in f.suffixes]
    assert len(suffixes) == len(set(suffixes))
    assert all(f.kind in ("clip", "skeleton") for f in FORMATS)
    assert mt.clip_file_filter() == "*.amc;*.bvh"
    assert mt.skeleton_file_filter() == "*.asf"
    assert CLIP_SUFFIXES == (".amc", ".bvh")
    assert format_of("a/b/Walk.BvH").read is mt.read_bvh
    assert format_of("x.amc").needs_skeleton and not format_of("x.bvh").needs_skeleton
    with pytest.raises(MocapFormatError, match="unsupported file type '.c3d': expected .amc, .bvh, .asf"):
        format_of("take.c3d")


def test_options_a_format_does_not_take_are_refused(mocap_dir):
    bvh = sorted((mocap_dir / "cmu_bvh_iclone").glob("*.bvh"))[0]
    asf = mocap_dir / "cmu_asfamc/02/02.asf"
    with pytest.raises(MotionTensorError, match="skeleton= applies to AMC files, not to BVH"):
        mt.load(bvh, skeleton=mt.read_asf(asf))
    with pytest.raises(MotionTensorError, match="scale= applies to BVH files, not to ASF"):
        mt.load(asf, scale=0.01)


def test_skeleton_cache_reads_each_file_once(mocap_dir):
    cache = SkeletonCache()
    clips = sorted((mocap_dir / "cmu_asfamc/02").glob("*.amc"))
    first = cache.for_clip(clips[0])   # each read makes a new Skeleton: one object means one read
    assert first.metadata["source"].endswith("02.asf")
    assert all(cache.for_clip(clip) is first for clip in clips)
    assert cache.for_clip("walk.bvh") is None
    explicit = SkeletonCache(skeleton=first)
    assert explicit.for_clip(mocap_dir / "cmu_asfamc/03/03_01.amc") is first
    with pytest.raises(MotionTensorError, match="not both"):
        SkeletonCache(asf=clips[0], skeleton=first)


def test_load_many_shares_skeletons_and_takes_an_asf_override(mocap_dir, tmp_path):
    folder = tmp_path / "takes"
    folder.mkdir()
    for clip in ("02_01.amc", "02_02.amc"):
        shutil.copy(mocap_dir / "cmu_asfamc/02" / clip, folder / f"walk_{clip}")
    with pytest.raises(MocapFormatError, match="no skeleton for this AMC file"):
        mt.load_many(folder)
    motions = mt.load_many(folder, asf=mocap_dir / "cmu_asfamc/02/02.asf")
    assert len(motions) == 2
    assert motions[0].skeleton is motions[1].skeleton
    same = mt.load_many(folder, skeleton=motions[0].skeleton)
    assert same[0].skeleton is motions[0].skeleton


def test_load_many_reports_bad_files_and_loads_the_others(mocap_dir, tmp_path):
    good = sorted((mocap_dir / "cmu_bvh_iclone").glob("*.bvh"))[:2]
    bad = tmp_path / "broken.bvh"
    bad.write_text("HIERARCHY\nROOT x\n{\n")
    missing = tmp_path / "gone.bvh"
    paths = [good[0], bad, missing, good[1]]
    errors, steps = [], []
    motions = mt.load_many(paths, on_error=lambda path, error: errors.append((path, error)),
                           progress=lambda done, total: steps.append((done, total)))
    assert [m.source for m in motions] == [str(good[0]), str(good[1])]
    assert [path for path, _ in errors] == [bad, missing]
    assert all(isinstance(error, MocapFormatError) and str(path) in str(error)
               for path, error in errors)
    assert steps == [(1, 4), (2, 4), (3, 4), (4, 4)]
    with pytest.raises(MocapFormatError, match="broken.bvh"):
        mt.load_many(paths)


def test_on_error_can_stop_the_batch(tmp_path):
    bad = tmp_path / "broken.bvh"
    bad.write_text("nothing")

    def stop(path, error):
        raise RuntimeError(f"stopped at {path.name}")
    with pytest.raises(RuntimeError, match="stopped at broken.bvh"):
        mt.load_many([bad, bad], on_error=stop)


def test_clip_paths_of_a_folder_follow_the_table(tmp_path):
    for name in ("a.BVH", "b.amc", "c.asf", "d.txt"):
        (tmp_path / name).write_text("")
    assert [p.name for p in clip_paths(tmp_path)] == ["a.BVH", "b.amc"]
