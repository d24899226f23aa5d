"""Root motion (issue 26 §3): the travel kept, removed (in place) or moved onto the object."""

from __future__ import annotations

import numpy as np
import pytest

import motion_tensor as mt
from motion_tensor.errors import MotionTensorError
from motion_tensor.physics.landmarks import find_landmarks
from motion_tensor.rotations import quat_apply

from rigs import rigify_metarig

EPS = np.finfo(float).eps


def mid_hip(motion: mt.Motion) -> np.ndarray:
    """The hips' centre per frame ``(F, 3)``: the pelvis an animator sees, whatever the root is."""
    joints = find_landmarks(motion.skeleton).joints()
    positions = motion.positions()
    return 0.5 * (positions[:, joints["left_hip"]] + positions[:, joints["right_hip"]])


def floor(motion: mt.Motion) -> list[int]:
    up = "xyz".index(motion.skeleton.up_axis)
    return [k for k in range(3) if k != up]


@pytest.fixture(scope="module")
def walks(mocap_dir):
    """The CMU 02_01 walk as captured and on Rigify's metarig bone layout (y up)."""
    walk = mt.load(mocap_dir / "cmu_asfamc" / "02" / "02_01.amc")
    return {"cmu": walk, "metarig": mt.retarget(walk, rigify_metarig())}


@pytest.mark.parametrize("rig", ["cmu", "metarig"])
def test_in_place_keeps_the_hips_within_5_cm_and_the_vertical_and_heading(walks, rig):
    walk = walks[rig]
    plane = floor(walk)
    travel = np.linalg.norm(np.ptp(mid_hip(walk)[:, plane], axis=0))
    assert travel > 3.0                                     # the walk covers ground: work to do
    split = mt.root_motion(walk, "IN_PLACE")
    hips = mid_hip(split.motion)[:, plane]
    assert np.linalg.norm(hips - hips.mean(axis=0), axis=1).max() < 0.05
    up = "xyz".index(walk.skeleton.up_axis)
    assert np.array_equal(split.motion.root_translation[:, up], walk.root_translation[:, up])
    assert np.abs(split.motion.rotations - walk.rotations).max() <= 4 * EPS     # heading kept
    assert np.array_equal(split.object_translation, np.zeros((walk.n_frames, 3)))
    assert split.motion.metadata["root_motion"] == "IN_PLACE"


@pytest.mark.parametrize("rig", ["cmu", "metarig"])
def test_object_carries_the_travel_and_gives_the_world_pose_back(walks, rig):
    walk = walks[rig]
    plane = floor(walk)
    split = mt.root_motion(walk, "OBJECT")
    keep = walk.positions()
    scale = np.abs(keep).max()
    # object ∘ motion is the KEEP world pose, up to the rounding of one rotation and one sum.
    assert np.abs(split.in_world().positions() - keep).max() <= 64 * EPS * scale
    kept_travel = np.linalg.norm(mid_hip(walk)[-1, plane] - mid_hip(walk)[0, plane])
    moved = np.linalg.norm(split.object_translation[-1] - split.object_translation[0])
    assert moved >= 0.8 * kept_travel
    up = "xyz".index(walk.skeleton.up_axis)
    assert np.all(split.object_translation[:, up] == 0.0)          # it slides on the floor
    axis = np.zeros(3)
    axis[up] = 1.0
    assert np.allclose(quat_apply(split.object_rotation, axis), axis, atol=1e-12)  # turns about up
    # The root stays over the object: within the pelvis' sway, never a step away.
    hips = mid_hip(split.motion)[:, plane]
    assert np.linalg.norm(hips, axis=1).max() < 0.1
    # The object glides and turns smoothly: no frame-to-frame jump beyond its mean speed.
    speed = np.linalg.norm(np.diff(split.object_translation, axis=0), axis=1) * walk.fps
    assert speed.max() < 1.2 * moved / walk.duration
    turn = np.degrees(2 * np.arccos(np.clip(np.abs(np.sum(
        split.object_rotation[1:] * split.object_rotation[:-1], axis=1)), 0, 1)))
    assert turn.max() < 0.5


def test_in_the_object_frame_the_body_faces_the_rigs_rest_forward(walks):
    from motion_tensor.physics.facing import facing_directions, rest_forward, up_rotation
    from motion_tensor.rotations import quat_multiply
    captured = walks["cmu"]
    turn = up_rotation(np.radians(70.0), captured.skeleton.up_axis)
    rotations = captured.rotations.copy()
    rotations[:, 0] = quat_multiply(turn, rotations[:, 0])
    walk = captured.copy(rotations=rotations,
                         root_translation=quat_apply(turn, captured.root_translation))
    split = mt.root_motion(walk, "OBJECT")

    def mean_angle(motion):  # degrees from the rest forward to the mean facing over the clip
        mean = facing_directions(motion).mean(axis=0)
        return np.degrees(np.arccos(mean @ rest_forward(walk) / np.linalg.norm(mean)))

    assert mean_angle(walk) > 30.0          # the walk heads elsewhere: the object takes the turn
    assert mean_angle(split.motion) < 1.0


def test_keep_is_the_motion_with_an_identity_object(walks):
    walk = walks["cmu"]
    split = mt.root_motion(walk, "KEEP")
    scale = np.abs(walk.positions()).max()
    for motion in (split.motion, split.in_world()):
        assert np.abs(motion.positions() - walk.positions()).max() <= 64 * EPS * scale


def test_retarget_splits_the_root_after_fixing_the_feet(mocap_dir, walks):
    walk = walks["cmu"]
    metarig = rigify_metarig()
    fixed = mt.retarget(walk, metarig, fix_feet=True)
    split = mt.retarget(walk, metarig, fix_feet=True, root_motion="OBJECT")
    assert isinstance(split, mt.RootMotion) and split.mode == "OBJECT"
    scale = np.abs(fixed.positions()).max()
    assert np.abs(split.in_world().positions() - fixed.positions()).max() <= 64 * EPS * scale
    assert isinstance(mt.retarget(walk, metarig), mt.Motion)          # no mode: a Motion, as before


@pytest.mark.parametrize("mode", ["in_place", "", None, "OBJECTS"])
def test_unknown_modes_are_refused_naming_the_clip(walks, mode):
    with pytest.raises(MotionTensorError, match=r"02_01.*'KEEP', 'IN_PLACE', 'OBJECT'"):
        mt.root_motion(walks["cmu"], mode)
    if mode is not None:
        with pytest.raises(MotionTensorError, match=r"retarget '02_01'.*'KEEP'"):
            mt.retarget(walks["cmu"], rigify_metarig(), root_motion=mode)


def test_a_one_frame_clip_splits_too(walks):
    pose = walks["cmu"][:1]
    for mode in mt.ROOT_MOTION_MODES:
        split = mt.root_motion(pose, mode)
        assert split.object_translation.shape == (1, 3) and split.object_rotation.shape == (1, 4)
