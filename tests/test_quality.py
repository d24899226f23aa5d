"""motion_quality: values known by construction on small rigs, and sane values on real clips."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import motion_tensor as mt
from motion_tensor.preprocess import resample
from motion_tensor.rotations import euler_to_quat, quat_conjugate, quat_multiply
from motion_tensor.skeleton import Motion, Skeleton

EPS = np.finfo(float).eps
ROOT_CHANNELS = ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
BALL = ("Zrotation", "Xrotation", "Yrotation")


def legs(knee_channels=BALL, toes=True) -> Skeleton:
    """Hips 0.9 m above the floor, legs straight down, feet pointing +z (forwards); y up, left +x.
    With ``toes``, each foot has a toe joint 5 cm below and 10 cm ahead of the ankle, with an end
    site another 5 cm ahead, so the toe tip rests exactly on the floor; without, the legs end at
    the ankles (no end site either, which would be taken for the toe)."""
    names, parents, offsets, channels, ends = ["Hips"], [-1], [(0.0, 0.9, 0.0)], [ROOT_CHANNELS], {}
    for side, x in (("Left", 0.1), ("Right", -0.1)):
        for part, parent, offset, chans in (
                ("UpLeg", "Hips", (x, 0.0, 0.0), BALL), ("Leg", "UpLeg", (0.0, -0.4, 0.0), knee_channels),
                ("Foot", "Leg", (0.0, -0.45, 0.0), BALL), ("ToeBase", "Foot", (0.0, -0.05, 0.1), BALL)):
            if part == "ToeBase" and not toes:
                continue
            names.append(side + part)
            parents.append(names.index(parent if parent == "Hips" else side + parent))
            offsets.append(offset)
            channels.append(chans)
        if toes:
            ends[len(names) - 1] = (0.0, 0.0, 0.05)
    return Skeleton(names, parents, offsets, channels=channels, end_sites=ends)


def still(skel: Skeleton, n_frames: int, fps: float = 30.0) -> Motion:
    rotations = np.tile([1.0, 0.0, 0.0, 0.0], (n_frames, skel.n_joints, 1))
    return Motion(skel, fps, np.tile(skel.offsets[0], (n_frames, 1)), rotations, name="synthetic")


def test_fields_are_the_issues():
    assert [f.name for f in dataclasses.fields(mt.MotionQuality)] == [
        "max_pop", "p99_pop", "mean_jerk", "min_toe_height", "below_floor_share", "toe_speed_low",
        "skate_ratio", "hinge_off_axis", "min_hinge_flexion", "bone_length_error"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        mt.motion_quality(still(legs(), 5)).max_pop = 0.0


def test_a_joint_turning_ten_degrees_a_frame_pops_ten():
    skel = legs()
    motion = still(skel, 40)
    angles = np.zeros((40, 3))
    angles[:, 1] = 10.0 * np.arange(40)   # about x, the Euler sequence's second axis
    motion.rotations[:, skel.index("LeftUpLeg")] = euler_to_quat(angles, "zxy", degrees=True)
    motion = motion.copy()
    quality = mt.motion_quality(motion)
    assert quality.max_pop == pytest.approx(10.0, abs=1e-9)
    assert quality.p99_pop == pytest.approx(10.0, abs=1e-9)


def test_rigid_translation_along_a_cubic_has_its_jerk():
    motion = still(legs(), 30, fps=30.0)
    t = np.arange(30) / 30.0
    motion.root_translation[:, 0] += t ** 3          # d3x/dt3 = 6 m/s^3 at every joint
    quality = mt.motion_quality(motion)
    assert quality.mean_jerk == pytest.approx(6.0, rel=1e-6)
    assert quality.bone_length_error < 1e3 * EPS


def test_a_toe_sliding_on_the_floor_at_one_metre_a_second_skates():
    motion = still(legs(), 30, fps=30.0)
    motion.root_translation[:, 2] += np.arange(30) / 30.0      # 1 m/s forwards, feet on the floor
    quality = mt.motion_quality(motion)
    assert quality.min_toe_height == pytest.approx(0.0, abs=1e-12)
    assert quality.toe_speed_low == pytest.approx(1.0, rel=1e-9)
    assert quality.skate_ratio == 1.0
    # Standing still on the same feet is no skating; lowering the body sinks the toes.
    standing = mt.motion_quality(still(legs(), 30))
    assert standing.toe_speed_low == pytest.approx(0.0, abs=1e-12) and standing.skate_ratio == 0.0
    assert standing.below_floor_share == 0.0
    sunk = still(legs(), 30)
    sunk.root_translation[10:, 1] -= 0.02
    sunk_quality = mt.motion_quality(sunk)
    assert sunk_quality.min_toe_height == pytest.approx(-0.02, abs=1e-12)
    assert sunk_quality.below_floor_share == pytest.approx(20 / 30)
    assert mt.motion_quality(sunk, floor=-0.05).min_toe_height == pytest.approx(0.03, abs=1e-12)


def test_a_foot_lifted_above_contact_height_does_not_skate():
    motion = still(legs(), 30, fps=30.0)
    motion.root_translation[:, 2] += np.arange(30) / 30.0
    motion.root_translation[:, 1] += 0.06
    quality = mt.motion_quality(motion)
    assert quality.skate_ratio == 0.0 and quality.toe_speed_low is None
    assert quality.min_toe_height == pytest.approx(0.06, abs=1e-12)


def test_a_knee_bent_backwards_has_negative_flexion():
    skel = legs(knee_channels=("Xrotation",))
    motion = still(skel, 20)
    knee = skel.index("LeftLeg")
    # About +x the shin swings backwards (-z): flexion.  -20 deg is 20 deg of hyperextension.
    bend = np.linspace(30.0, -20.0, 20)
    motion.rotations[:, knee] = euler_to_quat(np.stack([bend, 0 * bend, 0 * bend], -1), "xyz",
                                              degrees=True)
    quality = mt.motion_quality(motion.copy())
    assert quality.min_hinge_flexion == pytest.approx(-20.0, abs=1e-9)
    assert quality.hinge_off_axis == pytest.approx(0.0, abs=1e-6)
    flexed = still(skel, 3)
    flexed.rotations[:, knee] = euler_to_quat(np.array([[40.0, 0, 0]] * 3), "xyz", degrees=True)
    assert mt.motion_quality(flexed.copy()).min_hinge_flexion == pytest.approx(0.0, abs=1e-9)  # right knee


def test_a_hinge_turned_off_its_axis_is_measured():
    skel = legs(knee_channels=("Xrotation",))
    motion = still(skel, 5)
    motion.rotations[:, skel.index("RightLeg")] = euler_to_quat(np.array([[30.0, 7.0, 0.0]] * 5),
                                                               "xyz", degrees=True)
    assert mt.motion_quality(motion.copy()).hinge_off_axis == pytest.approx(7.0, abs=1e-9)


def test_a_rig_without_toes_or_hinges_says_not_available():
    quality = mt.motion_quality(still(legs(toes=False), 10))
    assert quality.min_toe_height is None and quality.skate_ratio is None
    assert quality.toe_speed_low is None and quality.below_floor_share is None
    assert quality.hinge_off_axis is None and quality.min_hinge_flexion is None
    assert quality.max_pop == 0.0
    assert "n/a" in str(quality) and quality.formatted()["skate_ratio"] == "n/a"


def test_a_bone_stretched_in_one_frame_is_measured():
    skel = legs()
    motion = still(skel, 10)
    offsets = np.tile(skel.offsets, (10, 1, 1))
    offsets[5, skel.index("LeftLeg")] *= 1.1
    assert mt.motion_quality(motion).bone_length_error < 1e3 * EPS
    assert mt.motion_quality(motion.copy(offsets=offsets)).bone_length_error == pytest.approx(0.1)


def _hdm05(mocap_dir, style, index=0):
    return mt.load(sorted((mocap_dir / "hdm05" / "cut_amc" / style).glob("*.amc"))[index])


def test_real_hdm05_squat_bends_its_knees_forwards(mocap_dir):
    squat = _hdm05(mocap_dir, "squat1Reps")
    quality = mt.motion_quality(squat)
    assert 0.0 < quality.min_hinge_flexion < 45.0
    assert quality.hinge_off_axis < 1e-5         # AMC files give one angle: on the axis up to rounding
    assert quality.bone_length_error < 1e4 * EPS
    assert 0.0 < quality.min_toe_height < 0.05   # HDM05's floor is y = 0; toes rest a little above
    assert quality.max_pop < 20.0                # at 120 Hz
    # The same knees turned the other way (the AMC angle negated) are hyperextended.
    backwards = squat.copy()
    for joint in ("ltibia", "rtibia"):
        j = squat.skeleton.index(joint)
        backwards.rotations[:, j] = quat_conjugate(squat.rotations[:, j])
    bent_back = mt.motion_quality(backwards.copy())
    assert bent_back.min_hinge_flexion < -90.0


def test_real_hdm05_clips_walking_and_jogging_flex_their_knees(mocap_dir):
    jog = resample(_hdm05(mocap_dir, "jogLeftCircle4StepsRstart"), 30)
    quality = mt.motion_quality(jog)
    assert quality.min_hinge_flexion > -1e-9     # straight knees (the AMC angle 0) at the least
    assert 0.0 < quality.toe_speed_low < 0.5 and quality.skate_ratio < 0.2
    # Jerk grows with the rate (finite differences of capture noise): compare at one rate.
    assert 10.0 < quality.mean_jerk < 1000.0


def test_real_cmu_bvh_has_toes_but_no_hinges(mocap_dir):
    walk = mt.load(mocap_dir / "bvh_fixtures" / "pymo" / "AV_8Walk_Meredith_HVHA_Rep1.bvh")
    quality = mt.motion_quality(walk)
    assert quality.hinge_off_axis is None and quality.min_hinge_flexion is None
    assert -0.02 < quality.min_toe_height < 0.03
    assert 0.0 < quality.skate_ratio < 0.5
    assert quality.bone_length_error < 1e4 * EPS
    iclone = mt.motion_quality(mt.load(mocap_dir / "cmu_bvh_iclone" / "007_01.bvh"))
    assert iclone.min_toe_height is not None and iclone.min_hinge_flexion is None


def test_a_blend_that_spins_a_joint_pops(mocap_dir):
    """A sign flip in the middle of a track (what the quaternion blends of issue 21 suffered):
    turning half a turn within one frame shows as a pop of that size."""
    clip = resample(_hdm05(mocap_dir, "squat1Reps"), 30)
    base = mt.motion_quality(clip).max_pop
    spun = clip.copy()
    j = clip.skeleton.index("lwrist")
    half_turn = np.array([np.cos(np.radians(85)), 0.0, np.sin(np.radians(85)), 0.0])
    spun.rotations[20:, j] = quat_multiply(clip.rotations[20:, j], half_turn)
    assert mt.motion_quality(spun.copy()).max_pop > max(base, 160.0)


def test_quality_command_prints_one_table_per_model(mocap_dir, capsys):
    from motion_tensor.__main__ import QUALITY_GROUPS, main
    assert main(["quality", "--data", str(mocap_dir / "hdm05"), "--model",
                 "hopBothLegs1hops+throwBasketball", "--repetitions", "1"]) == 0
    out = capsys.readouterr().out
    assert "hopBothLegs1hops + throwBasketball: 10 clips" in out
    for group in QUALITY_GROUPS:
        assert sum(line.startswith(group) for line in out.splitlines()) == 1
    assert main(["quality", "--data", str(mocap_dir / "hdm05"), "--model", "cartwheel+squat1Reps"]) == 2
    assert "no clips of class cartwheel" in capsys.readouterr().err
