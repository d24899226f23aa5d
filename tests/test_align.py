"""Warping motions onto a reference, and aligning real clips."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from motion_tensor.errors import MotionTensorError
from motion_tensor.rotations import quat_angle, quat_slerp
from motion_tensor.skeleton import Motion, Skeleton
from motion_tensor.tensor.metrics import rotation_errors
from motion_tensor.warping import align_motions, dtw_path, multiscale_dtw_path, warp_to_reference
from tolerances import EPS, angle_tolerance

# q / |q| of a unit quaternion: |q| is 1 within 3u (four squares summed, square root), the
# division adds u: components move by at most 4u = 2 EPS.
NORMALISATION_ROUNDING = 2 * EPS
# slerp (sines of a few ulp, two scaled unit quaternions summed) and a quaternion mean
# (sum, normalisation) each round components by a few EPS: 8 EPS between two of them.
INTERPOLATION_ROUNDING = 8 * EPS


def angle_difference(a, b):
    """Largest rotation angle between quaternion arrays ``(..., J, 4)``, in degrees, accurate near 0.

    ``quat_angle``'s arccos resolves no angle below sqrt(EPS); E_mot's form does.
    """
    return float(np.max(rotation_errors(np.asarray(a)[None], np.asarray(b)[None])))


def tiny_motion(frames=6) -> Motion:
    skel = Skeleton(names=["root", "arm"], parents=[-1, 0], offsets=[[0, 0, 0], [0.3, 0, 0]])
    angles = 0.2 * np.arange(frames)
    rotations = np.zeros((frames, 2, 4))
    rotations[..., 0] = np.cos(angles / 2)[:, None]
    rotations[:, :, 3] = np.sin(angles / 2)[:, None]
    translation = np.stack([np.arange(frames, dtype=float), np.zeros(frames), np.zeros(frames)], 1)
    return Motion(skel, fps=30, root_translation=translation, rotations=rotations, name="tiny")


def test_identity_path_returns_the_motion():
    motion = tiny_motion()
    path = np.stack([np.arange(6), np.arange(6)], axis=1)
    warped = warp_to_reference(motion, path, 6)
    assert warped.rotations == pytest.approx(motion.rotations, rel=0, abs=NORMALISATION_ROUNDING)
    assert warped.root_translation == pytest.approx(motion.root_translation)


def test_merged_frames_are_averaged_and_held_frames_interpolated():
    motion = tiny_motion()
    #   reference: 0     1      2      3      4            5
    path = np.array([[0, 0], [1, 1], [1, 2], [1, 3], [2, 4], [3, 4], [4, 5], [5, 5]])
    warped = warp_to_reference(motion, path, 6, fps=60)
    assert warped.n_frames == 6 and warped.fps == 60
    x = warped.root_translation[:, 0]
    assert x == pytest.approx([0, 1, 1 + 1 / 3, 1 + 2 / 3, 2.5, 4.5])
    q = motion.rotations
    tolerance = angle_tolerance(INTERPOLATION_ROUNDING)
    assert angle_difference(warped.rotations[2], quat_slerp(q[1], q[2], 1 / 3)) <= tolerance
    # the quaternion mean of two rotations about one axis is the half-way rotation
    assert angle_difference(warped.rotations[4], quat_slerp(q[2], q[3], 0.5)) <= tolerance
    # sign-consistent: flipping the sign of a frame changes nothing
    flipped = motion.copy(rotations=np.where(np.arange(6)[:, None, None] == 3, -q, q))
    again = warp_to_reference(flipped, path, 6)
    assert angle_difference(again.rotations, warped.rotations) <= tolerance


def test_a_frame_closing_an_average_starts_its_run_later():
    motion = tiny_motion()
    path = np.array([[0, 0], [1, 0], [1, 1], [2, 2], [3, 3], [4, 4], [5, 5]])
    x = warp_to_reference(motion, path, 6).root_translation[:, 0]
    assert x == pytest.approx([0.5, 1.5, 2, 3, 4, 5])


def test_bad_paths_are_rejected():
    motion = tiny_motion()
    for path in ([[0, 0], [5, 4]], [[0, 0], [1, 1], [1, 0], [2, 1], [3, 2], [4, 3], [5, 4]],
                 np.zeros((3, 3), dtype=int), [[0.0, 0.0]]):
        with pytest.raises(MotionTensorError, match="path"):
            warp_to_reference(motion, np.asarray(path), 5)


def test_align_motions_accepts_arrays_and_callables():
    motion = tiny_motion(40)
    t = np.linspace(0, 4 * np.pi, 40)
    features = np.stack([np.cos(t), np.sin(t)], axis=1)
    other = motion[np.r_[0:20, 19, 19, 20:40]]
    other_features = features[np.r_[0:20, 19, 19, 20:40]]
    with pytest.raises(MotionTensorError, match="group_size=None"):   # 2 columns: no 3-vectors
        align_motions([motion, other], reference=0, features=[features, other_features])
    aligned = align_motions([motion, other], reference=0, features=[features, other_features],
                            group_size=None)
    assert [m.n_frames for m in aligned] == [40, 40]
    assert aligned[1].rotations == pytest.approx(motion.rotations, rel=0, abs=INTERPOLATION_ROUNDING)
    lookup = {id(motion): features, id(other): other_features}
    again = align_motions([other], reference=motion, features=lambda m: lookup[id(m)], group_size=None)
    assert again[0].root_translation == pytest.approx(motion.root_translation)
    with pytest.raises(MotionTensorError, match="fps"):
        align_motions([motion, other.copy(fps=60)], features=[features, other_features], group_size=None)
    with pytest.raises(MotionTensorError, match="shape"):
        align_motions([motion, other], features=[features, features[:5]], group_size=None)


def warped_copy(motion: Motion, times: np.ndarray) -> Motion:
    """The clip sampled at fractional frame positions ``times`` (slerp, linear translation)."""
    k = np.minimum(np.floor(times).astype(int), motion.n_frames - 2)
    frac = times - k
    rotations = quat_slerp(motion.rotations[k], motion.rotations[k + 1], frac[:, None])
    translation = motion.root_translation[k] + frac[:, None] * (
        motion.root_translation[k + 1] - motion.root_translation[k])
    return motion.copy(rotations=rotations, root_translation=translation)


def hdm05_classes(mocap_dir):
    root = mocap_dir / "hdm05" / "cut_amc"
    return {d.name: sorted(d.glob("*.amc")) for d in sorted(root.iterdir()) if d.name != "asf"}


@pytest.mark.parametrize("motion_class", ["throwBasketball", "squat1Reps", "hopBothLegs1hops",
                                          "lieDownFloor"])
def test_a_known_time_warp_of_a_real_clip_is_recovered(mocap_dir, motion_class):
    from motion_tensor import load
    clip = load(hdm05_classes(mocap_dir)[motion_class][0])
    n = clip.n_frames
    # 20 % longer overall, local speed between 0.6x and 1.4x of the original's
    s = np.linspace(0.0, 1.0, int(n * 1.2))
    times = (n - 1) * (s + 0.06 * np.sin(2 * np.pi * s) + 0.01 * np.sin(6 * np.pi * s))
    assert np.all(np.diff(times) > 0)
    warped = warped_copy(clip, times)
    realigned = align_motions([warped], reference=clip, features="full")[0]
    path = realigned.metadata["warping_path"]
    error = np.abs(path[:, 1] - times[path[:, 0]])
    assert error.mean() <= 1.0
    assert realigned.n_frames == n
    assert np.degrees(quat_angle(realigned.rotations, clip.rotations)).mean() < 1.0


def test_multiscale_cost_is_near_optimal_on_all_same_class_pairs(mocap_dir):
    from motion_tensor import load_many
    from motion_tensor.physics import motion_features
    ratios, worst, n_pairs = [], (0.0, ""), 0
    for name, files in hdm05_classes(mocap_dir).items():
        n_pairs += len(files) * (len(files) - 1) // 2
        clips = load_many(files)   # every take, grabHighR's too
        assert {c.fps for c in clips} == {120.0}, name
        features = [motion_features(c, "full") for c in clips]
        for (a, fa), (b, fb) in itertools.combinations(zip(clips, features), 2):
            exact = dtw_path(fa, fb)[1]
            ratio = multiscale_dtw_path(fa, fb, fps=a.fps)[1] / exact
            ratios.append(ratio)
            worst = max(worst, (ratio, f"{a.name} vs {b.name}"))
    ratios = np.array(ratios)
    assert len(ratios) == n_pairs >= 1000
    assert np.mean(ratios <= 1.01) >= 0.95, f"only {np.mean(ratios <= 1.01):.1%} within 1 %"
    assert worst[0] <= 1.05, worst


def test_auto_features_are_the_class_preset_unit_scaled_or_with_the_papers_raw_cosine(mocap_dir):
    from motion_tensor import load_many
    clips = load_many(sorted(hdm05_classes(mocap_dir)["grabHighR"])[:3])
    aligned = align_motions(clips)                                      # the default: unit-scaled
    assert [m.metadata["warping_features"] for m in aligned] == ["grabbing"] * 3
    assert [m.metadata["warping_group_size"] for m in aligned] == [3] * 3
    auto = align_motions(clips, group_size="auto")                      # the paper's cost for its preset
    assert [m.metadata["warping_group_size"] for m in auto] == [None] * 3
    raw = align_motions(clips, features="grabbing", group_size=None)   # the paper's cosine
    unit = align_motions(clips, features="grabbing", group_size=3)
    for same, other in ((aligned, unit), (auto, raw)):
        assert all(np.array_equal(a.metadata["warping_path"], r.metadata["warping_path"])
                   and a.metadata["warping_cost"] == r.metadata["warping_cost"] for a, r in zip(same, other))
    assert [m.metadata["warping_group_size"] for m in unit] == [3] * 3
    assert any(u.metadata["warping_cost"] != r.metadata["warping_cost"] for u, r in zip(unit, raw))
    # "full" keeps its unit-scaled 3-vectors by default
    full = align_motions(clips, features="full")
    assert [m.metadata["warping_group_size"] for m in full] == [3] * 3
