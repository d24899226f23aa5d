"""Warping motions onto a reference, and aligning real clips."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from motion_tensor.errors import MotionTensorError
from motion_tensor.rotations import make_continuous, quat_angle, quat_slerp
from motion_tensor.skeleton import Motion, Skeleton
from motion_tensor.tensor.metrics import rotation_errors
from motion_tensor.warping import align_motions, dtw_path, multiscale_dtw_path, warp_to_reference
from motion_tensor.warping.align import SLOWEST_RATE, TIME_MAP_SMOOTHING, time_map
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


def test_a_path_that_holds_and_merges_frames_is_followed_smoothly():
    """Replaces the frame-by-frame warp's pins (merged frames averaged, held frames interpolated):
    the path now gives a smooth time map, which the motion is sampled along."""
    motion = tiny_motion()
    #   reference: 0     1      2      3      4            5
    path = np.array([[0, 0], [1, 1], [1, 2], [1, 3], [2, 4], [3, 4], [4, 5], [5, 5]])
    warped = warp_to_reference(motion, path, 6, fps=60)
    assert warped.n_frames == 6 and warped.fps == 60
    times = warped.metadata["warping_times"]
    assert times[0] == 0.0 and times[-1] == 5.0 and np.all(np.diff(times) > 0)
    assert np.array_equal(warped.metadata["warping_path"], path)
    assert warped.root_translation[:, 0] == pytest.approx(times)   # x is the frame number
    q = make_continuous(motion.rotations)
    k = np.minimum(np.floor(times).astype(int), 4)
    expected = quat_slerp(q[k], q[k + 1], (times - k)[:, None])
    assert angle_difference(warped.rotations, expected) <= angle_tolerance(INTERPOLATION_ROUNDING)
    # sign-consistent: flipping the sign of a frame changes nothing
    flipped = motion.copy(rotations=np.where(np.arange(6)[:, None, None] == 3, -q, q))
    again = warp_to_reference(flipped, path, 6, fps=60)
    assert angle_difference(again.rotations, warped.rotations) <= angle_tolerance(INTERPOLATION_ROUNDING)


def staircase_path(times: np.ndarray) -> np.ndarray:
    """A DTW-like path through the frames nearest a warp ``times`` (reference frame -> source
    frame): whole-frame steps, with held and skipped frames where the warp is slow or fast."""
    target = np.round(times).astype(int)
    path = [(0, 0)]
    for ref, src in enumerate(target[1:], start=1):
        a = path[-1][0]
        while a < src - 1:        # skipped source frames pair with the previous reference frame
            a += 1
            path.append((a, ref - 1))
        path.append((min(src, a + 1) if src > a else a, ref))
    return np.array(path)


def test_the_time_map_follows_a_smooth_warp_through_its_whole_frame_path():
    n_ref, fps = 240, 120.0
    s = np.linspace(0.0, 1.0, n_ref)
    truth = 299 * (s + 0.08 * np.sin(2 * np.pi * s))     # source speed 0.5x .. 1.5x of its mean
    path = staircase_path(truth)
    times = time_map(path, 300, n_ref, fps)
    assert times[0] == 0.0 and times[-1] == 299.0 and np.all(np.diff(times) > 0)
    # The smoothing damps a speed change of period T by 1 - exp(-2 (pi sigma / T)^2): 4.8 % of
    # this one's 24-frame swing for T = 2 s, within 2 frames (17 ms) of the truth.
    damping = 1.0 - np.exp(-2.0 * (np.pi * TIME_MAP_SMOOTHING / 2.0) ** 2)
    assert np.abs(times - truth).max() < damping * 0.08 * 299 + 0.5 < 2.0
    # its steps are smooth: the staircase's jumps between steps of 0, 1 and 2 frames are gone
    assert np.abs(np.diff(times, 2)).max() < 0.1
    # a straight path stays straight, and a hold longer than the smoothing still advances
    identity = np.stack([np.arange(50), np.arange(50)], axis=1)
    assert time_map(identity, 50, 50, fps) == pytest.approx(np.arange(50.0), abs=1e-9)
    held = np.array([(min(k, 20) if k < 80 else k - 60, k) for k in range(100)])
    held_times = time_map(held, 40, 100, fps)
    assert np.all(np.diff(held_times) >= 0.99 * SLOWEST_RATE * 39 / 99)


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
    # The held frame 19 is spread over the smoothing as a brief slow-down (the frame-by-frame warp
    # averaged it away exactly): the arm's angle, 0.2 rad per frame, says which frame each shows.
    shown = np.unwrap(2 * np.arctan2(aligned[1].rotations[:, 1, 3], aligned[1].rotations[:, 1, 0])) / 0.2
    assert shown[[0, -1]] == pytest.approx([0, 39], abs=1e-9)
    assert np.abs(shown - np.arange(40)).max() < 1.0 and np.all(np.diff(shown) > 0)
    lookup = {id(motion): features, id(other): other_features}
    again = align_motions([other], reference=motion, features=lambda m: lookup[id(m)], group_size=None)
    assert again[0].root_translation[:, 0] == pytest.approx(aligned[1].root_translation[:, 0])
    assert np.abs(again[0].root_translation[:, 0] - np.arange(40)).max() < 1.0   # x is the frame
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


def test_warped_clips_are_as_smooth_as_their_clips(mocap_dir):
    """Issue 21 §4: sampled frame by frame along their DTW paths, warped depositFloorR takes had
    8-20x the jerk of the same takes at 30 Hz unwarped (median 20x); along the smooth time map
    1-3x (median 1.4x)."""
    from motion_tensor import load_many, motion_quality
    from motion_tensor.preprocess import resample
    files = hdm05_classes(mocap_dir)["depositFloorR"]
    clips = load_many([files[0], files[3], files[6], files[9]])      # actors bd, bk, dg, mm
    aligned = align_motions(clips)
    ratios = [motion_quality(resample(warped, fps=30)).mean_jerk
              / motion_quality(resample(clip, fps=30)).mean_jerk
              for clip, warped in zip(clips[1:], aligned[1:])]
    assert np.median(ratios) <= 2.0, ratios
    for clip, warped in zip(clips, aligned):
        times = warped.metadata["warping_times"]
        assert times[0] == 0 and times[-1] == clip.n_frames - 1 and np.all(np.diff(times) > 0)


def test_clips_sampled_at_a_lower_rates_frames_are_the_warped_clips_resampled(mocap_dir):
    """Issue 21's build time: at 30 Hz of a 120 Hz reference, align_motions(fps=30) samples the
    time map at every fourth frame only; resample keeps those frames (slerp by 0), so the same
    frames within the two normalisations resample applies (each NORMALISATION_ROUNDING) and one
    sign per neighbouring kept frames (continuity taken at 30 Hz)."""
    from motion_tensor import load_many
    from motion_tensor.preprocess import resample
    files = hdm05_classes(mocap_dir)["hopBothLegs1hops"]
    clips = load_many([files[0], files[4], files[8]])
    warped = align_motions(clips)
    sampled = align_motions(clips, fps=30)
    assert {m.fps for m in warped} == {120.0} and {m.fps for m in sampled} == {30.0}
    for full, kept in zip(warped, sampled):
        expected = resample(full, fps=30)
        assert kept.n_frames == expected.n_frames
        assert np.array_equal(kept.root_translation, expected.root_translation)
        assert np.array_equal(kept.metadata["warping_times"], full.metadata["warping_times"])
        difference = make_continuous(kept.rotations) - make_continuous(expected.rotations)
        assert np.abs(difference).max() <= 2 * NORMALISATION_ROUNDING
    # 120 Hz is no whole multiple of 50: the clips stay at the reference's rate, as without fps
    for full, other in zip(warped, align_motions(clips, fps=50)):
        assert other.fps == 120.0 and np.array_equal(other.rotations, full.rotations)
