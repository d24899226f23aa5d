"""Capture glitches (issue 21 §2) and quaternion signs and twists that blend (§3)."""

import numpy as np
import pytest

from motion_tensor import (MotionModel, build_report, build_tensor, find_glitches, load, load_many, motion_quality,
                           repair_glitches, repair_report, resample)
from motion_tensor.glitches import HANDOVER_KIND, step_limit
from motion_tensor.rotations import axis_angle_quat, quat_angle, quat_multiply, swing_twist, twist_angle
from motion_tensor.skeleton import Motion, Skeleton


#: The shared HDM05 clips' twist handovers (upper arm -> wrist in 3-4 identical steps of 32-38° at
#: 120 Hz, the elbow near straight): found in no other clip, CMU's and the BVH files' included.
HANDOVERS = {
    "HDM_mm_grabHighR_018_120": [("rhumerus", "rwrist", 327, 330)],
    "HDM_bk_throwBasketball_005_120": [("lhumerus", "lwrist", 403, 406)],
    "HDM_bk_throwBasketball_006_120": [("lhumerus", "lwrist", 386, 388)],
    "HDM_mm_elbowToKnee1RepsLelbowStart_019_120": [("lhumerus", "lwrist", 143, 145)],
}


def _hdm05(mocap_dir):
    return load_many(mocap_dir / "hdm05" / "cut_amc")


@pytest.fixture(scope="module")
def hdm05(mocap_dir):
    return {m.name: m for m in _hdm05(mocap_dir)}


def _steps(motion):
    joints = motion.skeleton.rotating_joints()
    return quat_angle(motion.rotations[1:, joints], motion.rotations[:-1, joints], degrees=True)


def _point_steps(motion):
    points = motion.positions(end_sites=sorted(motion.skeleton.end_sites))
    return np.linalg.norm(np.diff(points, axis=0), axis=-1)


def test_swing_twist_splits_a_rotation_about_an_axis():
    rng = np.random.default_rng(3)
    q = rng.normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    axis = np.array([0.0, 0.6, 0.8])
    swing, twist = swing_twist(q, axis)
    assert np.allclose(quat_multiply(swing, twist), q, atol=1e-12)
    assert np.allclose(swing[:, 1:] @ axis, 0.0, atol=1e-12)           # the swing turns off the axis
    assert np.allclose(twist_angle(axis_angle_quat(axis, 2.5), axis), 2.5)
    assert np.allclose(twist_angle(-q, axis), twist_angle(q, axis))


def _arm(n_frames=60):
    skeleton = Skeleton(names=["root", "upper", "lower"], parents=[-1, 0, 1],
                        offsets=[[0, 0, 0], [0, 0, 0], [0, 0.3, 0]], end_sites={2: [0, 0.25, 0]},
                        channels=[("Xrotation", "Yrotation", "Zrotation")] * 3)
    t = np.linspace(0, 1, n_frames)
    q = np.zeros((n_frames, 3, 4))
    q[:, 0] = (1, 0, 0, 0)
    q[:, 1] = axis_angle_quat(np.array([1.0, 0, 0]), 0.8 * t)
    q[:, 2] = axis_angle_quat(np.array([1.0, 0, 0]), 0.5 + 0.3 * t)     # a bent elbow
    return Motion(skeleton, fps=120, root_translation=np.zeros((n_frames, 3)), rotations=q, name="arm")


def test_a_twist_glitch_compensated_by_the_child_is_found_and_undone_without_moving_the_limb():
    clip = _arm()
    q = clip.rotations.copy()
    flip = axis_angle_quat(np.array([0.0, 1.0, 0.0]), np.pi)            # half a turn about the upper bone
    q[20:31, 1] = quat_multiply(q[20:31, 1], flip)
    q[20:31, 2] = quat_multiply(quat_multiply(flip, q[20:31, 2]), flip)  # the elbow bent the other way
    glitched = clip.copy(rotations=q)
    assert np.allclose(glitched.positions(end_sites=[2]), clip.positions(end_sites=[2]), atol=1e-12)
    assert [(g.joint, g.start, g.stop, g.kind, g.about_bone) for g in find_glitches(glitched)] == \
        [("upper", 20, 31, "flip", True)]
    repaired = repair_glitches(glitched)
    assert find_glitches(repaired) == []
    assert _steps(repaired).max() < 2.0
    assert np.allclose(repaired.positions(end_sites=[2]), clip.positions(end_sites=[2]), atol=1e-9)
    assert repaired.metadata["glitches_repaired"][0]["joint"] == "upper"


def test_clean_motion_has_no_glitch_and_is_returned_as_it_is():
    clip = _arm()
    assert find_glitches(clip) == []
    assert repair_glitches(clip) is clip


def test_the_shared_hdm05_glitches_are_found_and_clean_clips_give_none(hdm05):
    found = {name: find_glitches(m) for name, m in hdm05.items()}
    glitched = sorted(name for name, g in found.items() if any(x.kind != HANDOVER_KIND for x in g))
    assert len(glitched) == 23     # issue 21's count of flips and jumps
    handovers = {name: [(x.joint, x.partner, x.start, x.stop) for x in g if x.kind == HANDOVER_KIND]
                 for name, g in found.items()}
    assert {name: h for name, h in handovers.items() if h} == HANDOVERS
    clean = [name for name in found if _steps(hdm05[name]).max() < 30.0]
    assert len(clean) > 100            # most of the 144 shared clips
    for name in clean:
        assert found[name] == [], name
        assert repair_glitches(hdm05[name]) is hdm05[name], name
    def spans(name):
        return {(g.joint, g.start, g.stop) for g in found[name]}
    assert spans("HDM_bk_depositFloorR_007_120") == {("rfemur", 138, 206)}   # rtibia's 54° follows
    assert spans("HDM_tr_depositFloorR_028_120") == {("rhand", 272, 278)}
    assert {j for j, _, _ in spans("HDM_dg_squat1Reps_026_120")} == {"rfemur", "lfemur"}
    assert {j for j, _, _ in spans("HDM_tr_rotateArmsBothBackward1Reps_014_120")} == {"rhumerus"}
    assert all(g.joint in ("rhand", "rthumb", "rhumerus")
               for name in glitched if "throwBasketball" in name for g in found[name] if g.kind != HANDOVER_KIND)


def test_repair_leaves_no_glitch_and_keeps_every_other_frame(hdm05):
    repaired_count = 0
    for name, clip in hdm05.items():
        glitches = find_glitches(clip)
        if not glitches:
            continue
        repaired = repair_glitches(clip)
        assert repaired.n_frames == clip.n_frames
        assert find_glitches(repaired) == [], name
        before, after = clip.positions(end_sites=sorted(clip.skeleton.end_sites)), \
            repaired.positions(end_sites=sorted(clip.skeleton.end_sites))
        near = np.zeros(clip.n_frames, bool)
        for g in glitches + [type(glitches[0])(**d) for d in repaired.metadata["glitches_repaired"]]:
            near[max(g.start - 10, 0):g.stop + 10] = True
        assert np.abs(after - before)[~near].max(initial=0.0) <= 1e-6, name
        # no joint or end site steps more than twice the clip's 99th-percentile step (§2)
        bound = _clip_point_bound(clip, glitches)
        fast = np.argwhere(_point_steps(repaired) > bound + 1e-9)
        assert not len(fast), (name, fast)
        assert _steps(repaired).max() <= 180.0
        repaired_count += 1
    assert repaired_count == 23 + len(HANDOVERS)


def _clip_point_bound(clip, glitches):
    """Per joint origin and end site, twice the 99th percentile of its steps in the captured clip,
    the steps into, inside and out of a glitch above it left out (they are the glitch, not the
    clip's motion: dg's squat take 26's femur flips put 4x the clip's p99 into its toes)."""
    from motion_tensor.joint_dofs import subtree
    skeleton = clip.skeleton
    ends = sorted(skeleton.end_sites)
    steps = _point_steps(clip)
    glitched = np.zeros(steps.shape, bool)
    for g in glitches:
        below = subtree(skeleton, skeleton.index(g.joint))
        columns = below[1:] + [skeleton.n_joints + k for k, j in enumerate(ends) if j in below]
        glitched[max(g.start - 1, 0):g.stop, columns] = True
    return 2 * np.array([np.percentile(steps[~glitched[:, c], c], 99) for c in range(steps.shape[1])])


def test_the_elbow_of_mm_throwBasketball_010_steps_no_more_than_the_clip_does(hdm05):
    # the swing at its rhumerus flip's entry put the elbow 6.4 cm on in one frame (bound 6.2 cm, the
    # clip's steps 3.1 cm around it): the repair spreads the swing over the frames next to it
    clip = hdm05["HDM_mm_throwBasketball_010_120"]
    glitches = find_glitches(clip)
    elbow = clip.skeleton.index("rradius")
    assert _point_steps(clip)[185, elbow] > _clip_point_bound(clip, glitches)[elbow]
    assert _point_steps(repair_glitches(clip))[180:192, elbow].max() <= _clip_point_bound(clip, glitches)[elbow]


def test_the_rfemur_flip_of_bk_depositFloorR_007_is_repaired_with_the_knee_bent_forwards(hdm05):
    clip = hdm05["HDM_bk_depositFloorR_007_120"]
    repaired = repair_glitches(clip)
    joint = clip.skeleton.index
    steps = quat_angle(repaired.rotations[1:], repaired.rotations[:-1], degrees=True)
    assert steps[130:215, [joint("rfemur"), joint("rtibia")]].max() < 10.0     # 180° and 54° before
    before, after = _point_steps(clip)[:, joint("rtoes")], _point_steps(repaired)[:, joint("rtoes")]
    assert before[137] > 0.04 and before[205] > 0.04                            # the toes jumped 4 cm
    assert after[137] < 0.6 * before[137] and after[205] < 0.6 * before[205]


def test_load_many_repairs_on_request_and_reports_per_clip(mocap_dir, hdm05):
    folder = mocap_dir / "hdm05" / "cut_amc" / "depositFloorR"
    paths = [folder / f"HDM_bk_depositFloorR_{take:03d}_120.amc" for take in (7, 8)]
    as_read = load_many(paths)
    assert repair_report(as_read) == []                      # by default, the clips as their files have them
    np.testing.assert_array_equal(as_read[0].rotations, hdm05["HDM_bk_depositFloorR_007_120"].rotations)
    repaired = load_many(paths, repair_glitches=True)
    assert repair_report(repaired) == ["HDM_bk_depositFloorR_007_120: rfemur flip, frames 138–206, repaired"]
    assert find_glitches(repaired[0]) == []
    np.testing.assert_array_equal(repaired[1].rotations, as_read[1].rotations)   # a clean take is untouched
    assert [m.labels for m in repaired] == [m.labels for m in as_read]
    # build_tensor finds nothing left to repair and still names what was repaired
    tensor = build_tensor(repaired + load_many([folder / "HDM_bd_depositFloorR_001_120.amc",
                                                folder / "HDM_bd_depositFloorR_002_120.amc"]), align=None,
                          n_frames=30)
    assert tensor.reference["repairs"] == {"HDM_bk_depositFloorR_007_120": repaired[0].metadata["glitches_repaired"]}


def _classes(mocap_dir, *classes):
    return [m for c in classes for m in load_many(mocap_dir / "hdm05" / "cut_amc" / c)
            if m.labels["repetition"] <= 3]


def _source_bounds(clips, fps):
    from motion_tensor import motion_quality, resample
    qualities = [motion_quality(resample(repair_glitches(m), fps=fps)) for m in clips]
    return max(q.max_pop for q in qualities), max(q.p99_pop for q in qualities)


@pytest.mark.parametrize("classes", [("hopBothLegs1hops", "throwBasketball"), ("grabHighR", "depositFloorR")])
def test_blends_turn_no_joint_faster_than_the_source_clips(mocap_dir, classes):
    from motion_tensor import motion_quality
    clips = _classes(mocap_dir, *classes)
    tensor = build_tensor(clips, fill="impute")
    model = MotionModel(tensor)
    fastest, worst_p99 = _source_bounds(clips, tensor.fps)
    labels = tensor.labels
    weights = [{}] + [{"style": {s: 1.0}} for s in labels["style"]]
    weights += [{"actor": {a: 0.5, b: 0.5}} for i, a in enumerate(labels["actor"]) for b in labels["actor"][i + 1:]]
    weights += [{"style": {a: 0.5, b: 0.5}} for i, a in enumerate(labels["style"]) for b in labels["style"][i + 1:]]
    for w in weights:
        quality = motion_quality(model.synthesize(w))
        assert quality.max_pop <= 1.2 * fastest, (w, quality.max_pop, fastest)
        assert quality.p99_pop <= worst_p99, (w, quality.p99_pop, worst_p99)


def test_a_joint_on_another_calibration_is_aligned_and_reported(mocap_dir):
    clips = _classes(mocap_dir, "hopBothLegs1hops", "throwBasketball")
    tensor = build_tensor(clips, fill="impute")
    twists = tensor.reference["aligned_twists"]
    assert any(n.startswith("HDM_bd_hopBothLegs1hops") and j == "lwrist" for n in twists for j, _ in twists[n])
    assert any(n.startswith("HDM_tr_hopBothLegs1hops") and j == "rwrist" for n in twists for j, _ in twists[n])
    lines = build_report(tensor)
    assert any(line.startswith("HDM_bd_hopBothLegs1hops_*: lwrist turned ~") and line.endswith("; aligned")
               for line in lines), lines
    assert "HDM_mm_throwBasketball_010_120: rhumerus flip, frames 186–361, repaired" in lines
    # one sign per joint and cell: each cell's track continuous, every cell near the joint's mean
    rotations = tensor.all_rotations()[tensor.observed]
    dots = np.einsum("nfjc,nfjc->nfj", rotations[:, 1:], rotations[:, :-1])
    assert dots.min() >= -1e-9


def test_the_bd_dg_wrist_no_longer_spins_in_a_blend(mocap_dir):
    clips = _classes(mocap_dir, "hopBothLegs1hops", "throwBasketball")
    model = MotionModel(build_tensor(clips, fill="impute"))
    blend = model.synthesize({"actor": {"bd": 0.5, "dg": 0.5}})
    wrist = blend.skeleton.index("lwrist")
    steps = quat_angle(blend.rotations[1:, wrist], blend.rotations[:-1, wrist], degrees=True)
    assert steps.max() < 60.0, steps.max()       # 179° per 30 Hz frame before (issue 21)
    assert step_limit(30.0) == 150.0


def test_a_flipped_upper_arm_is_repaired_with_the_elbow_on_its_hinge_and_bent_forwards(hdm05):
    from motion_tensor import motion_quality
    # main left rradius 9-20° off its hinge (the source is on it to 1e-6°) or bent backwards: mm_011
    # 20.8° off and -77.9°, mm_010 -74.3°, tr's rotateArms 15 and 16 -34° (their captures: >= -3.2°)
    for name in ("HDM_mm_throwBasketball_010_120", "HDM_mm_throwBasketball_011_120",
                 "HDM_tr_rotateArmsBothBackward1Reps_014_120", "HDM_tr_rotateArmsBothBackward1Reps_015_120",
                 "HDM_tr_rotateArmsBothBackward1Reps_016_120", "HDM_bk_depositFloorR_007_120"):
        clip = hdm05[name]
        assert motion_quality(clip).hinge_off_axis < 1e-3
        repaired = motion_quality(repair_glitches(clip))
        assert repaired.hinge_off_axis <= 1.0, name
        if "depositFloorR" not in name:    # bk's knee is bent -153° back inside its rfemur flip as captured
            assert repaired.min_hinge_flexion >= min(motion_quality(clip).min_hinge_flexion, 0.0) - 1.0, name


def test_a_twist_handed_between_upper_arm_and_forearm_at_a_straight_elbow_is_spread_not_undone(hdm05):
    # mm_011's capture straightens the elbow at 350 and moves 168° of twist from the forearm to the upper
    # arm in two frames, to the clip's end: undone, the elbow keeps the hand only bent backwards
    clip = hdm05["HDM_mm_throwBasketball_011_120"]
    from motion_tensor.joint_dofs import hinge_angle
    elbow = clip.skeleton.index("rradius")
    repaired = repair_glitches(clip)
    assert find_glitches(repaired) == []
    assert _continuous_steps(repaired)[340:365].max() <= step_limit(clip.fps) / 2
    assert np.all(hinge_angle(clip.skeleton, elbow, repaired.rotations[344:362, elbow]) > 10.0)   # raw: -1° at 350
    np.testing.assert_allclose(repaired.rotations[362:], clip.rotations[362:], atol=1e-12)


def _outside_glitch_bound(clip, glitches, reach=10):
    """Per joint, twice the 99th-percentile local rotation step (degrees) more than ``reach`` frames
    from every glitch, and the frames (steps) within reach."""
    near = np.zeros(clip.n_frames - 1, bool)
    for g in glitches:
        near[max(g.start - reach, 0):g.stop + reach - 1] = True
    steps = _continuous_steps(clip)
    return 2 * np.percentile(steps[~near], 99, axis=0), near


def _continuous_steps(clip):
    from motion_tensor.rotations import make_continuous
    q = make_continuous(clip.rotations, axis=0)
    return quat_angle(q[1:], q[:-1], degrees=True)


def test_the_leg_below_a_repaired_thigh_flip_turns_no_faster_than_twice_its_p99(hdm05):
    # bk's depositFloorR take 7: the right foot spun back by 14.4° per frame inside the rfemur glitch
    # (bound 9.7°), dg's squat take 26 by 39.9°; every joint of a flipped leg now keeps the bound
    from motion_tensor.joint_dofs import subtree
    names = ["HDM_bk_depositFloorR_007_120", "HDM_bk_depositFloorR_009_120", "HDM_dg_lieDownFloor_011_120",
             "HDM_dg_squat1Reps_025_120", "HDM_dg_squat1Reps_026_120", "HDM_dg_squat1Reps_027_120"]
    for name in names:
        clip = hdm05[name]
        glitches = find_glitches(clip)
        bound, near = _outside_glitch_bound(clip, glitches)
        steps = _continuous_steps(repair_glitches(clip))
        skeleton = clip.skeleton
        legs = {j for g in glitches if g.joint.endswith("femur") for j in subtree(skeleton, skeleton.index(g.joint))}
        assert legs, name
        for j in legs:
            assert steps[near, j].max() <= bound[j] + 1e-9, (name, skeleton.names[j], steps[near, j].max(), bound[j])
    foot = hdm05[names[0]].skeleton.index("rfoot")
    assert _continuous_steps(repair_glitches(hdm05[names[0]]))[130:215, foot].max() < 9.7


def test_raw_hdm05_clips_are_on_their_joints_dofs_and_dof_interpolate_stays_there(hdm05):
    from motion_tensor.joint_dofs import constrained_joints, dof_error, dof_interpolate
    # an AMC file holds only its channels' angles: its rotations are on the joints' DOFs, also where a
    # 2-DOF joint's middle turn is beyond ±90° (dg's lieDownFloor take 11 rfoot read as 127° off)
    clip = hdm05["HDM_dg_lieDownFloor_011_120"]
    skeleton = clip.skeleton
    resolution = 10 * np.degrees(np.sqrt(2 * np.finfo(float).eps))     # an angle from arccos near 1
    for j in constrained_joints(skeleton):
        assert dof_error(skeleton, j, clip.rotations[:, j]).max() < resolution, skeleton.names[j]
    foot = skeleton.index("rfoot")
    a, b = clip.rotations[85, foot], clip.rotations[120, foot]
    assert quat_angle(a, b, degrees=True) > 90.0
    bridge = dof_interpolate(skeleton, foot, a, b, np.linspace(0.0, 1.0, 30))
    assert dof_error(skeleton, foot, bridge).max() < resolution
    assert quat_angle(bridge[0], a) < 1e-9 and quat_angle(bridge[-1], b) < 1e-9
    steps = quat_angle(bridge[1:], bridge[:-1], degrees=True)
    assert steps.max() < 3 * quat_angle(a, b, degrees=True) / 29


def test_a_fast_turn_that_does_not_come_back_is_motion_not_a_glitch(hdm05):
    # mm's lieDownFloor take 17: after the lhand flip (94-97) the hand turns 130° in 6 frames
    # (7, 13, 32, 50, 22, 8.5°) and keeps the new orientation to the end of the clip: no way back,
    # and its fast run (two steps over 22.5°) averages 41° per 1/120 s, under the 45° rule
    clip = hdm05["HDM_mm_lieDownFloor_017_120"]
    hand = clip.skeleton.index("lhand")
    steps = _continuous_steps(clip)[:, hand]
    assert 45.0 < steps[103] < 50.0 and steps[98:].argmax() + 98 == 103
    from motion_tensor.rotations import make_continuous
    q = make_continuous(clip.rotations[:, hand], axis=0)
    assert quat_angle(q[100][None], q[106:], degrees=True).min() > 60.0      # never back
    assert quat_angle(q[102], q[104], degrees=True) / 2 < step_limit(clip.fps)
    assert [(g.joint, g.start, g.stop) for g in find_glitches(clip)] == [("lhand", 94, 97)]
    repaired = repair_glitches(clip)
    assert _continuous_steps(repaired)[103, hand] == pytest.approx(steps[103], abs=1e-6)   # left as captured


def test_the_repair_makes_no_joint_or_end_site_of_rotateArms_016_step_faster_than_the_capture(hdm05):
    # The repair of its rhumerus flip turned the right fingers, which the capture never turns, by
    # 14.3° in one frame and the forearm by 11.8° where the capture turned it 8.4°. Bound per step:
    # twice the 99th percentile more than 10 frames from the glitches, or the capture's own step there.
    clip = hdm05["HDM_tr_rotateArmsBothBackward1Reps_016_120"]
    glitches = find_glitches(clip)
    assert glitches
    repaired = repair_glitches(clip)
    _, near = _outside_glitch_bound(clip, glitches)
    for steps_of in (_continuous_steps, _point_steps):
        raw, after = steps_of(clip), steps_of(repaired)
        bound = np.maximum(2 * np.percentile(raw[~near], 99, axis=0), raw)
        assert np.all(after <= bound + 1e-9), np.argwhere(after > bound + 1e-9)


def test_a_twist_handed_from_upper_arm_to_wrist_is_reported_and_spread(hdm05):
    # mm's grabHighR take 18: rhumerus twists 130° about the upper arm in four identical 32.4° steps at
    # 120 Hz while rwrist twists back as much, the elbow at 7-14°: the hand stays, resampled to 30 Hz
    # the arm spins 92° per frame (the fastest source clip of grab+deposit, 4x its warped cell's pops)
    clip = hdm05["HDM_mm_grabHighR_018_120"]
    found = find_glitches(clip)
    assert [(g.joint, g.partner, g.kind, g.start, g.stop) for g in found] == \
        [("rhumerus", "rwrist", HANDOVER_KIND, 327, 330)]
    assert found[0].size > 90.0
    assert found[0].describe() == "rhumerus twist handover to rwrist, frames 327–330"
    repaired = repair_glitches(clip)
    assert find_glitches(repaired) == []
    assert repair_report([repaired]) == [
        "HDM_mm_grabHighR_018_120: rhumerus twist handover to rwrist, frames 327–330, repaired"]
    # within the frames the repair may change, no joint turns faster than twice the clip's 99th
    # percentile step (per frame, the fastest joint) more than 10 frames away from the handover
    steps = _continuous_steps(clip)[:, clip.skeleton.rotating_joints()].max(axis=1)
    near = np.zeros(len(steps), bool)
    near[327 - 11:330 + 10] = True
    assert _continuous_steps(repaired)[near].max() <= 2 * np.percentile(steps[~near], 99)
    quality = [motion_quality(resample(m, fps=30)) for m in (clip, repaired)]
    assert quality[1].max_pop < quality[0].max_pop / 2
    assert quality[1].hinge_off_axis <= quality[0].hinge_off_axis + 1e-6   # the wrist stays on its channel


def test_no_twist_handover_in_the_cmu_and_bvh_clips(mocap_dir):
    paths = sorted((mocap_dir / "cmu_asfamc").glob("*/*.amc")) + sorted(mocap_dir.glob("*bvh*/**/*.bvh"))
    assert len(paths) >= 16
    for path in paths:
        assert not [g for g in find_glitches(load(path)) if g.kind == HANDOVER_KIND], path


def test_continuity_restored_over_changed_frames_matches_the_whole_clips():
    """The repair's sign fix-up over the frames it changed gives make_continuous's signs bit for bit,
    a sign flip inside the changed frames carried on to every frame after them."""
    from motion_tensor.glitches.tracks import _continuous_between
    from motion_tensor.rotations import make_continuous, quat_normalize
    rng = np.random.default_rng(5)
    q = make_continuous(quat_normalize(np.cumsum(rng.normal(size=(60, 5, 4)) * 0.1, axis=0) + [4, 0, 0, 0]))
    changed = q.copy()
    changed[20:27] = quat_normalize(rng.normal(size=(7, 5, 4)))
    changed[20:27, 2] *= -1.0
    whole = make_continuous(changed, axis=0)
    assert (whole[27:] != changed[27:]).any()   # a flip carried past the changed frames
    assert np.array_equal(_continuous_between(changed, 20, 26), whole)
    assert np.array_equal(_continuous_between(q, 0, 59), q)
