"""Calibration twists aligned without taking 1-DOF joints off their axes (issue 21 §3, real clips)."""

import itertools

import numpy as np
import pytest

from motion_tensor import MotionModel, build_tensor, load_many, motion_quality, repair_glitches, resample
from motion_tensor.signs import POINT_TOLERANCE, consistent_quaternions

#: Degrees a cell or a blend may leave a hinge: the source clips are on theirs to 1e-6°, the
#: alignment's own tolerance (signs.DOF_TOLERANCE) is half of it.
HINGE_LIMIT = 1.0


def _classes(mocap_dir, *classes):
    return [m for c in classes for m in load_many(mocap_dir / "hdm05" / "cut_amc" / c)
            if m.labels["repetition"] <= 3]


@pytest.mark.parametrize("classes", [("grabHighR", "depositFloorR"), ("hopBothLegs1hops", "throwBasketball")])
def test_cells_and_blends_keep_the_1dof_joints_on_their_hinges(mocap_dir, classes):
    clips = _classes(mocap_dir, *classes)
    assert max(motion_quality(m).hinge_off_axis for m in clips) < 1e-3
    tensor = build_tensor(clips, fill="impute")
    model = MotionModel(tensor)
    labels = tensor.labels
    weights = [{mode: {label: 1.0} for mode, label in zip(labels, cell)}
               for cell in itertools.product(*labels.values())]
    weights += [{mode: {a: 0.5, b: 0.5}} for mode in ("actor", "style")
                for a, b in itertools.combinations(labels[mode], 2)]
    off = {str(w): motion_quality(model.synthesize(w)).hinge_off_axis for w in weights}
    worst = max(off, key=off.get)
    # main had tr's depositFloorR cells 23-26° and tr's hopBothLegs1hops cells 62° off, then
    # HDM_mm_throwBasketball_011's 20.8° (its rhumerus flip repaired off the elbow's hinge)
    assert off[worst] <= HINGE_LIMIT, (worst, off[worst])


def test_a_humerus_half_a_turn_from_the_others_above_a_bent_elbow_is_motion_and_stays(mocap_dir):
    # tr's rhumerus in depositFloorR sits half a turn about the bone from the other actors', with his
    # elbow bent forwards (median 19-33°) as theirs: turned back, the elbow keeps its hinge only negated
    # (main: tr's cells -36° hyperextended, HDM_tr_depositFloorR_028 -36.1°), so it is not a calibration
    folder = mocap_dir / "hdm05" / "cut_amc" / "depositFloorR"
    clips = [resample(m, n_frames=80) for m in load_many(sorted(folder.glob("HDM_*_depositFloorR_0*_120.amc")))
             if m.labels["repetition"] <= 2]
    rotations, turned, _ = consistent_quaternions(np.stack([m.rotations for m in clips]),
                                                  [m.skeleton for m in clips])
    for clip, q, turns in zip(clips, rotations, turned):
        after = clip.copy(rotations=q)
        assert turns == [], (clip.name, turns)
        assert motion_quality(after).hinge_off_axis <= HINGE_LIMIT, clip.name
        assert motion_quality(after).min_hinge_flexion >= motion_quality(clip).min_hinge_flexion - HINGE_LIMIT
        ends = sorted(clip.skeleton.end_sites)
        moved = np.linalg.norm(after.positions(end_sites=ends) - clip.positions(end_sites=ends), axis=-1)
        assert moved.max() <= POINT_TOLERANCE, (clip.name, moved.max())


def test_no_cell_bends_a_knee_or_an_elbow_further_back_than_its_clip(mocap_dir):
    clips = _classes(mocap_dir, "grabHighR", "depositFloorR")
    tensor = build_tensor(clips, fill="impute")
    # each cell against its clip with the glitches repaired (bk's depositFloorR takes 7 and 9 bend a
    # knee -155° back in their rfemur flips as captured); main had tr's cells at -36°
    clip_flexion = {m.name: motion_quality(repair_glitches(m)).min_hinge_flexion for m in clips}
    margin = {tensor.names[c]: motion_quality(tensor.motion(c)).min_hinge_flexion - clip_flexion[tensor.names[c]]
              for c in tensor.cells()}
    worst = min(margin, key=margin.get)
    assert margin[worst] >= -HINGE_LIMIT, (worst, margin[worst])
