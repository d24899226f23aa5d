"""Orientation filter, root normalisation, resampling and their chain.

Tolerances are rounding bounds derived from the operations and the data's
scale (float64 eps), so they hold on any CPU and BLAS.
"""

from __future__ import annotations

import numpy as np
import pytest

from motion_tensor import load_many
from motion_tensor.errors import MotionTensorError
from motion_tensor.physics.facing import facing_direction, rest_forward
from motion_tensor.preprocess import (_filter_coefficients, normalize_root, orientation_filter,
                                      preprocess, resample)
from motion_tensor.rotations import (quat_angle, quat_apply, quat_conjugate, quat_exp, quat_log,
                                     quat_multiply, quat_normalize)
from motion_tensor.skeleton import Motion, Skeleton


EPS = np.finfo(float).eps
# A quaternion product, log, exp or normalisation rounds each component of a unit quaternion by
# a few 4-term sums, within 8 EPS; a chain of k of them stays within 8 k EPS.
QUATERNION_STEP = 8 * EPS


def quaternion_difference(a, b) -> float:
    """Largest component difference of two unit-quaternion arrays, each pair's sign aligned.

    Accurate near 0, where ``quat_angle``'s arccos resolves nothing below sqrt(eps).
    """
    a, b = np.asarray(a), np.asarray(b)
    return float(np.max(np.minimum(np.abs(a - b).max(axis=-1), np.abs(a + b).max(axis=-1))))


def rigid_tolerance(*arrays) -> float:
    """Bound on a rotation and translation's rounding of points: a few eps of their scale."""
    return 16 * EPS * max(float(np.abs(x).max()) for x in arrays)


def chain_skeleton(up_axis="y", left="lfemur", right="rfemur", left_x=0.1) -> Skeleton:
    return Skeleton(names=["root", left, right, "spine"], parents=[-1, 0, 0, 0],
                    offsets=[[0, 1, 0], [left_x, 0, 0], [-left_x, 0, 0], [0, 0.5, 0]],
                    up_axis=up_axis)


def random_unit(rng, shape):
    return quat_normalize(rng.standard_normal(shape + (4,)))


def constant_velocity_motion(rng, frames=60) -> Motion:
    skel = chain_skeleton()
    start = random_unit(rng, (skel.n_joints,))
    omega = 0.05 * rng.standard_normal((skel.n_joints, 3))
    steps = np.arange(frames)[:, None, None] * omega
    rotations = quat_multiply(start, quat_exp(steps))
    return Motion(skel, fps=120, root_translation=rng.standard_normal((frames, 3)),
                  rotations=rotations)


def test_coefficients_follow_lee_and_shin():
    a = np.array([1, 4, 6, 4, 1]) / 16
    b = _filter_coefficients((1, 4, 6, 4, 1))
    expected = [-a[0], -(a[0] + a[1]), a[3] + a[4], a[4]]          # m = -2, -1, 0, 1
    # five partial sums of the normalised mask, each term at most 1
    assert b == pytest.approx(expected, abs=5 * EPS)
    assert b.sum() == pytest.approx(0.0, abs=5 * EPS)


def test_filter_keeps_constant_angular_velocity_exactly():
    rng = np.random.default_rng(0)
    motion = constant_velocity_motion(rng)
    for mask in [(1, 4, 6, 4, 1), (1, 2, 1), (1, 1, 1, 1, 1, 1, 1)]:
        filtered = orientation_filter(motion, mask)
        # The displacements (a product and a log of rounded rotations) are equal up to 3 steps
        # of rounding; the taps sum them with weights of total |b|, which is applied back by an
        # exp, a product and a normalisation.
        b = _filter_coefficients(mask)
        bound = (3 * np.abs(b).sum() + 3) * QUATERNION_STEP
        assert np.max(np.abs(filtered.rotations - motion.rotations)) <= bound
        assert np.array_equal(filtered.root_translation, motion.root_translation)


def test_filter_output_is_unit_and_matches_the_formula_inside():
    rng = np.random.default_rng(1)
    skel = chain_skeleton()
    rotations = quat_multiply(random_unit(rng, (skel.n_joints,)),
                              quat_exp(np.cumsum(0.1 * rng.standard_normal((40, 4, 3)), axis=0)))
    motion = Motion(skel, fps=60, root_translation=np.zeros((40, 3)), rotations=rotations)
    filtered = orientation_filter(motion).rotations
    assert np.linalg.norm(filtered, axis=-1) == pytest.approx(1.0, abs=QUATERNION_STEP)
    # frame 10, joint 2, written out term by term
    q = rotations[:, 2]
    omega = [quat_log(quat_multiply(quat_conjugate(q[j]), q[j + 1])) for j in range(39)]
    b = _filter_coefficients((1, 4, 6, 4, 1))
    correction = sum(b[m + 2] * omega[10 + m] for m in range(-2, 2))
    expected = quat_multiply(q[10], quat_exp(correction))
    # the same steps in another order: log, the taps (total |b| = 0.75), exp, product, norm
    assert quaternion_difference(filtered[10, 2], expected) <= 6 * QUATERNION_STEP
    assert quat_angle(filtered[10, 2], q[10]) > 1e-6


def test_filter_rejects_bad_masks():
    motion = constant_velocity_motion(np.random.default_rng(2), frames=5)
    for mask in [(1, 2), (1,), (0, 0, 0), (1, np.nan, 1)]:
        with pytest.raises(MotionTensorError, match="mask"):
            orientation_filter(motion, mask)


def angular_jitter(motion: Motion) -> float:
    """Mean change of the frame-to-frame angular displacement (rad), over joints and frames."""
    q = motion.rotations
    omega = 2 * quat_log(quat_multiply(quat_conjugate(q[:-1]), q[1:]))
    return float(np.linalg.norm(np.diff(omega, axis=0), axis=-1).mean())


def test_filter_reduces_jitter_of_every_real_clip(mocap_dir):
    from motion_tensor import load_many
    clips = [clip for clip in load_many(mocap_dir) if clip.n_frames >= 4]
    assert len(clips) >= 150
    ratios, moved = {}, {}
    for clip in clips:
        filtered = orientation_filter(clip)
        ratios[clip.source] = angular_jitter(filtered) / angular_jitter(clip)
        # smoothing, not reshaping: on average a joint stays well within a degree of its track
        moved[clip.source] = np.degrees(quat_angle(filtered.rotations, clip.rotations)).mean()
    assert max(ratios.values()) < 0.9, max(ratios.items(), key=lambda item: item[1])
    assert np.median(list(ratios.values())) < 0.8
    assert max(moved.values()) < 1.0, max(moved.items(), key=lambda item: item[1])


def walking_motion(direction_angle: float, up_axis="y", frames=50) -> Motion:
    skel = chain_skeleton(up_axis)
    up = {"y": 1, "z": 2}[up_axis]
    plane = [k for k in range(3) if k != up]
    path = np.zeros((frames, 3))
    path[:, plane[0]] = 3.0 + np.cos(direction_angle) * np.linspace(0, 2, frames)
    path[:, plane[1]] = -1.0 + np.sin(direction_angle) * np.linspace(0, 2, frames)
    path[:, up] = 0.9 + 0.02 * np.sin(np.linspace(0, 12, frames))
    rng = np.random.default_rng(3)
    rotations = random_unit(rng, (frames, skel.n_joints))
    return Motion(skel, fps=30, root_translation=path, rotations=rotations)


@pytest.mark.parametrize("up_axis", ["y", "z"])
@pytest.mark.parametrize("angle", [0.3, 2.0, -2.8])
def test_normalize_root_by_travel_moves_to_origin_and_travels_along_x(up_axis, angle):
    motion = walking_motion(angle, up_axis)
    up = {"y": 1, "z": 2}[up_axis]
    result = normalize_root(motion, heading="travel")
    start, end = result.root_translation[0], result.root_translation[-1]
    plane = [k for k in range(3) if k != up]
    tolerance = rigid_tolerance(motion.root_translation)
    assert start[plane] == pytest.approx([0, 0], abs=tolerance)
    assert start[up] == pytest.approx(motion.root_translation[0, up])
    travel = end - start
    assert travel[0] == pytest.approx(2.0, abs=tolerance)
    assert abs(travel[plane[1]]) <= tolerance
    # a rigid motion of the whole clip: joint distances and heights are unchanged
    before, after = motion.positions(), result.positions()
    tolerance = rigid_tolerance(before, after)
    assert after[..., up] == pytest.approx(before[..., up], abs=tolerance)
    d_before = np.linalg.norm(before[:, :, None] - before[:, None], axis=-1)
    d_after = np.linalg.norm(after[:, :, None] - after[:, None], axis=-1)
    assert d_after == pytest.approx(d_before, abs=2 * tolerance)


@pytest.mark.parametrize("left, right", [("lfemur", "rfemur"), ("lhipjoint", "rhipjoint"),
                                         ("mixamorig:LeftUpLeg", "mixamorig:RightUpLeg"),
                                         ("thigh_l", "thigh_r"), ("Bip01 L Thigh", "Bip01 R Thigh")])
@pytest.mark.parametrize("facing", [1.0, -1.0])
def test_normalize_root_turns_a_stationary_clip_to_face_x(left, right, facing):
    # The rig faces +z or -z at rest (its left at +x or -x), which only the sides the joint
    # names give (the landmark recogniser's parser) tell apart.
    skel = chain_skeleton("y", left, right, left_x=0.1 * facing)
    frames = 20
    facing_minus_x = np.array([np.cos(-np.pi / 4), 0, np.sin(-np.pi / 4), 0])  # +z turned to -x
    rotations = np.tile(facing_minus_x, (frames, skel.n_joints, 1))
    translation = np.tile([2.0, 0.9, 5.0], (frames, 1)) + 0.005 * np.arange(frames)[:, None]
    result = normalize_root(Motion(skel, fps=30, root_translation=translation, rotations=rotations))
    forward = quat_apply(result.rotations[0, 0], [0.0, 0.0, facing])  # rest forward of this rig
    assert forward == pytest.approx([1.0, 0.0, 0.0], abs=4 * QUATERNION_STEP)


def test_normalize_root_on_a_real_jog(mocap_dir):
    from motion_tensor import load
    clip = load(sorted((mocap_dir / "hdm05" / "cut_amc" / "jogLeftCircle4StepsRstart")
                       .glob("*.amc"))[0])
    result = normalize_root(clip, heading="travel")
    travel = result.root_translation[-1] - result.root_translation[0]
    tolerance = rigid_tolerance(clip.root_translation)
    assert result.root_translation[0, [0, 2]] == pytest.approx([0, 0], abs=tolerance)
    assert travel[0] > 0.25 and abs(travel[2]) <= 2 * tolerance
    with pytest.raises(MotionTensorError, match="heading must be"):
        normalize_root(clip, heading="north")


def test_normalize_root_turns_every_clip_of_a_class_to_face_x(mocap_dir):
    # Clips of one class start at headings all round the circle; a travel-based heading left
    # jogLeftCircle clips facing -56 to -9 degrees and HDM_dg_grabHighR_013 (a step backwards)
    # facing 175 degrees away.  Checked by the root's forward axis, independent of the hips.
    folder = mocap_dir / "hdm05" / "cut_amc"
    for cls in ("jogLeftCircle4StepsRstart", "grabHighR", "hopBothLegs1hops"):
        paths = sorted((folder / cls).glob("*.amc"))
        assert len(paths) >= 10
        for clip in load_many(paths):
            result = normalize_root(clip)
            hips = facing_direction(result)
            assert hips == pytest.approx([1.0, 0.0, 0.0], abs=4 * QUATERNION_STEP), clip.name
            root = quat_apply(result.rotations[0, 0], rest_forward(result))
            assert np.degrees(np.arctan2(abs(root[2]), root[0])) < 10.0, clip.name
    assert (folder / "grabHighR" / "HDM_dg_grabHighR_013_120.amc").is_file()


def test_resample_interpolates_and_keeps_the_span():
    rng = np.random.default_rng(4)
    motion = constant_velocity_motion(rng, frames=31)            # 0.25 s at 120 Hz
    half = resample(motion, fps=60)
    assert half.n_frames == 16 and half.fps == 60
    # slerp at fraction 0 of normalised rotations
    assert quaternion_difference(half.rotations, motion.rotations[::2]) <= 2 * QUATERNION_STEP
    double = resample(motion, fps=240)
    assert double.n_frames == 61
    # constant angular velocity: slerp midpoints lie exactly on the track
    mid = quat_multiply(motion.rotations[0], quat_exp(0.5 * quat_log(
        quat_multiply(quat_conjugate(motion.rotations[0]), motion.rotations[1]))))
    assert quaternion_difference(double.rotations[1], mid) <= 8 * QUATERNION_STEP
    assert double.root_translation[1] == pytest.approx(motion.root_translation[:2].mean(axis=0))
    counted = resample(motion, n_frames=7)
    assert counted.n_frames == 7
    assert counted.fps == pytest.approx(6 / (30 / 120))
    # slerp at fraction 1: a product, log, exp and product away from the last frame
    assert quaternion_difference(counted.rotations[-1], motion.rotations[-1]) <= 6 * QUATERNION_STEP
    with pytest.raises(MotionTensorError, match="exactly one"):
        resample(motion)
    with pytest.raises(MotionTensorError, match="positive"):
        resample(motion, fps=-3)


def test_preprocess_chains_in_the_papers_order():
    motion = walking_motion(1.0)
    motion = motion.copy(fps=120)
    chained = preprocess(motion, fps=30)
    by_hand = resample(normalize_root(orientation_filter(motion)), fps=30)
    assert chained.n_frames == by_hand.n_frames == 13
    # the same steps: equal up to what reordering their arithmetic could change
    assert quaternion_difference(chained.rotations, by_hand.rotations) <= 16 * QUATERNION_STEP
    assert chained.root_translation == pytest.approx(
        by_hand.root_translation, abs=rigid_tolerance(motion.root_translation))


def test_preprocess_with_a_reference_warps_before_normalising(mocap_dir):
    from motion_tensor import load_many
    clips = load_many(sorted((mocap_dir / "hdm05" / "cut_amc" / "squat1Reps").glob("*.amc"))[:2])
    result = preprocess(clips[1], reference=clips[0], fps=30)
    assert result.n_frames == resample(clips[0], fps=30).n_frames
    assert result.root_translation[0, [0, 2]] == pytest.approx(
        [0, 0], abs=rigid_tolerance(clips[1].root_translation))
    assert "warping_path" in result.metadata and "orientation_filter" in result.metadata


def test_one_rate_rule_keeps_clips_whose_rate_is_the_same_and_resamples_the_others():
    """same_rate: within a relative 1e-6, where no frame of a clip of 500,000 frames moves by half a
    frame; at_rate leaves such a clip as it is (no blur) and resamples any other."""
    from motion_tensor.preprocess import at_rate
    from motion_tensor.rates import RATE_TOLERANCE, same_rate
    assert 500_000 * RATE_TOLERANCE <= 0.5
    assert same_rate(30.0, 30.0 * (1 + RATE_TOLERANCE)) and same_rate(30.0 * (1 + RATE_TOLERANCE), 30.0)
    assert not same_rate(30.0, 30.0 * (1 + 2 * RATE_TOLERANCE))
    assert not same_rate(30.0, 1 / 0.033333)  # a Frame Time written to 6 digits: 30.0003 fps
    skel = Skeleton(names=["root"], parents=[-1], offsets=[[0, 0, 0]])
    clip = Motion(skel, fps=120.0, root_translation=np.zeros((121, 3)),
                  rotations=np.tile([1.0, 0, 0, 0], (121, 1, 1)))
    assert at_rate(clip, 120.0 * (1 + 1e-7)) is clip
    assert at_rate(clip, 30.0).n_frames == 31 and at_rate(clip, 30.0).fps == 30.0
