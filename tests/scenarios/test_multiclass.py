"""Styles of different motion classes are warped onto references of their own (hop + jog).

A hop (median take 0.78 s) and a jog of four steps (2.02 s) warped onto one hop
reference squeezed the jog into the hop's ~22 frames at 30 Hz: its steps glided and its
cells had ~9x the jerk of its clips.  Grab + deposit (2.10 s, 2.67 s), one class of
reaching motions, stay on one reference.
"""

import io

import numpy as np
import pytest

from motion_tensor import MotionModel, build_tensor, load_many, load_model, motion_quality
from motion_tensor.analysis import classify, prepare_clip
from motion_tensor.errors import MotionTensorError
from motion_tensor.preprocess import resample
from motion_tensor.skeleton import Motion, Skeleton
from tolerances import EPS
from motion_tensor.warping.align import (DURATION_RATIO, align_motions, duration_groups,
                                         group_references, reference_groups)

HOP, JOG = "hopBothLegs1hops", "jogLeftCircle4StepsRstart"


def _duration(motion):
    return (motion.n_frames - 1) / motion.fps


# -- grouping and warping, no data ------------------------------------------------------


def test_duration_groups_split_medians_further_apart_than_the_ratio():
    durations = {"hop": [0.7, 0.78, 1.3], "jog": [1.6, 2.0, 2.5], "grab": [1.4, 2.1, 3.8],
                 "deposit": [2.67], "lie": [5.6]}
    assert duration_groups(durations) == [["hop"], ["jog", "grab", "deposit"], ["lie"]]
    assert duration_groups(durations, ratio=3.0) == [["hop", "jog", "grab"], ["deposit", "lie"]]
    assert duration_groups({"a": [1.0], "b": [1.0 * DURATION_RATIO]}) == [["a", "b"]]
    with pytest.raises(MotionTensorError, match="ratio must be at least 1"):
        duration_groups(durations, ratio=0.5)


def _clip(n_frames, style, name):
    skeleton = Skeleton(names=["root"], parents=[-1], offsets=[[0, 0, 0]])
    return Motion(skeleton, fps=30, root_translation=np.zeros((n_frames, 3)),
                  rotations=np.tile([1.0, 0, 0, 0], (n_frames, 1, 1)), name=name,
                  labels={"style": style})


def test_each_group_is_warped_onto_its_own_reference_and_stretched_onto_the_longest():
    # features: a phase ramp, so a clip aligns evenly onto any reference of its group
    clips = [_clip(n, s, f"{s}{n}") for n, s in ((20, "hop"), (24, "hop"), (30, "hop"),
                                                  (60, "jog"), (66, "jog"), (80, "jog"))]
    features = [np.stack([np.cos(np.linspace(0, np.pi / 2, c.n_frames)),
                          np.sin(np.linspace(0, np.pi / 2, c.n_frames))], axis=1) for c in clips]
    groups = reference_groups(clips)
    assert groups == [0, 0, 0, 1, 1, 1]
    assert reference_groups(clips, references="one") is None
    # the given reference keeps its group; the other takes its take nearest the median duration
    assert group_references(clips, groups, 1) == {0: 1, 1: 4}
    warped = align_motions(clips, reference=1, features=features, group_size=None, groups=groups)
    assert {w.n_frames for w in warped} == {66}
    assert [w.metadata["warping_reference"] for w in warped] == ["hop24"] * 3 + ["jog66"] * 3
    for clip, w in zip(clips, warped):
        times = w.metadata["warping_times"]
        assert times[0] == 0.0 and times[-1] == clip.n_frames - 1 and np.all(np.diff(times) > 0)
    # the reference of the stretched group is spread evenly over the longest reference's frames
    np.testing.assert_allclose(warped[1].metadata["warping_times"], np.linspace(0, 23, 66), atol=1e-9)
    with pytest.raises(MotionTensorError, match="must say its group"):
        align_motions(clips, reference=clips[0], features=features + [features[0]], group_size=None,
                      groups=groups)
    with pytest.raises(MotionTensorError, match="references must be one of"):
        reference_groups(clips, references="each")


# -- real clips ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def hop_jog(mocap_dir):
    folder = mocap_dir / "hdm05" / "cut_amc"
    return [m for style in (HOP, JOG) for m in load_many(folder / style) if m.labels["repetition"] <= 3]


@pytest.mark.parametrize("styles, together", [(("grabHighR", "depositFloorR"), True),
                                               ((HOP, JOG), False), ((HOP, "throwBasketball"), False),
                                               (("squat1Reps", "lieDownFloor"), False)])
def test_the_shared_classes_are_grouped_by_their_typical_durations(mocap_dir, styles, together):
    folder = mocap_dir / "hdm05" / "cut_amc"
    clips = [m for style in styles for m in load_many(folder / style)]
    groups = reference_groups(clips)
    assert (groups is None) == together
    if groups is not None:
        assert all(g == groups[0] for g, m in zip(groups, clips) if m.labels["style"] == styles[0])
        assert len(set(groups)) == 2


@pytest.fixture(scope="module")
def tensor(hop_jog):
    return build_tensor(hop_jog, fill="impute")


def test_a_hop_and_a_jog_get_references_of_their_own(hop_jog, tensor):
    groups = tensor.reference["references"]["groups"]
    assert tensor.preparation.references == "auto"
    assert [g["styles"] for g in groups] == [[HOP], [JOG]]
    assert groups[0]["name"] == hop_jog[0].name           # the given reference (the first clip)
    jogs = [m for m in hop_jog if m.labels["style"] == JOG]
    median = np.median([_duration(m) for m in jogs])
    assert groups[1]["name"] == min(jogs, key=lambda m: abs(np.log(_duration(m) / median))).name
    # the tensor holds the longer reference's frames: the jog's four steps are not squeezed
    jog_reference = next(m for m in jogs if m.name == groups[1]["name"])
    assert tensor.n_frames == resample(jog_reference, fps=30.0).n_frames


def test_the_longer_styles_cells_are_as_smooth_as_their_clips(hop_jog, tensor):
    # One hop reference gave the jog's cells 9x the jerk of its clips (2237 against 242 m/s^3).
    cells = [c for c in tensor.cells() if tensor.observed[c] and tensor.cell_labels(c)["style"] == JOG]
    names = {tensor.names[c] for c in cells}
    clips = np.median([motion_quality(resample(m, fps=30.0)).mean_jerk for m in hop_jog if m.name in names])
    warped = np.median([motion_quality(tensor.motion(c)).mean_jerk for c in cells])
    assert warped <= 2.0 * clips


def test_every_style_plays_at_its_own_duration(hop_jog, tensor):
    model = MotionModel(tensor)
    for style in (HOP, JOG):
        durations = [_duration(m) for m in hop_jog if m.labels["style"] == style]
        played = model.synthesize({"style": {style: 1.0}}, timing=True)
        assert (played.n_frames - 1) / played.fps == pytest.approx(np.mean(durations), rel=0.1)
    # an imputed cell takes its own style's reference's timing, not the hop's
    missing = [c for c in tensor.cells() if not tensor.observed[c]]
    for cell in missing:
        style = tensor.cell_labels(cell)["style"]
        durations = [_duration(m) for m in hop_jog if m.labels["style"] == style]
        last = tensor.warp_times[(-1,) + cell]
        assert min(durations) <= last <= max(durations)


def test_new_clips_are_warped_onto_their_styles_reference_also_after_loading(hop_jog, tensor):
    model = MotionModel(tensor)
    buffer = io.BytesIO()
    model.save(buffer)
    buffer.seek(0)
    loaded = load_model(buffer)
    assert sorted(loaded.tensor.group_references) == sorted(tensor.group_references)
    for clip in (next(m for m in hop_jog if m.labels["style"] == s and m.labels["actor"] == "dg")
                 for s in (HOP, JOG)):
        cell = {m: clip.labels[m] for m in tensor.natural_modes}
        stored = tensor.cell_data(cell)
        # the signs' mean comes from the stored (decoded) cells: rounding of the data's size
        tolerance = 4 * EPS * np.abs(stored).max()
        for prepared in (tensor, loaded.tensor):
            data, times = prepare_clip(prepared, clip)
            np.testing.assert_allclose(data, stored, rtol=0, atol=tolerance)
            np.testing.assert_array_equal(times, tensor.warp_times[(slice(None),) + tensor.cell_index(cell)])
        # without its style label, the clip goes onto the group nearest its duration
        unlabelled = clip.copy(labels={})
        np.testing.assert_allclose(prepare_clip(loaded.tensor, unlabelled)[0], stored, rtol=0, atol=tolerance)
        assert classify(loaded, unlabelled)["style"] == clip.labels["style"]


def test_reaching_motions_of_one_class_stay_on_one_reference(mocap_dir):
    folder = mocap_dir / "hdm05" / "cut_amc"
    clips = [m for style in ("grabHighR", "depositFloorR") for m in load_many(folder / style)
             if m.labels["repetition"] <= 2 and m.labels["actor"] in ("bd", "dg")]
    auto = build_tensor(clips)
    assert "references" not in auto.reference and auto.preparation.references == "one"
    np.testing.assert_array_equal(auto.data, build_tensor(clips, references="one").data)
    split = build_tensor(clips, references="per_style")
    assert [g["styles"] for g in split.reference["references"]["groups"]] == [["grabHighR"], ["depositFloorR"]]


def test_build_says_which_styles_got_references_of_their_own(tensor):
    from motion_tensor.tensor import build_report
    line = next(line for line in build_report(tensor) if "reference of its own" in line)
    assert line.startswith(f"{HOP} (0.") and f"{JOG} (2." in line and "more than 2x apart" in line
