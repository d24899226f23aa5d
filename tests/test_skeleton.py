"""Forward kinematics of Skeleton/Motion against a per-joint scipy reference."""

import numpy as np
import pytest

from motion_tensor import Motion, MotionTensorError, Skeleton
from motion_tensor import rotations as rot


def random_motion(seed=0, n_frames=40, n_joints=12, animated_offsets=False):
    rng = np.random.default_rng(seed)
    parents = [-1] + [int(rng.integers(max(0, j - 1 - seed), j)) for j in range(1, n_joints)]
    skel = Skeleton(names=[f"j{i}" for i in range(n_joints)], parents=parents,
                    offsets=rng.normal(size=(n_joints, 3)), end_sites={n_joints - 1: [0, 0.1, 0]})
    offsets = rng.normal(size=(n_frames, n_joints, 3)) if animated_offsets else None
    return Motion(skel, 30, rng.normal(size=(n_frames, 3)),
                  rot.quat_normalize(rng.normal(size=(n_frames, n_joints, 4))), offsets=offsets)


def fk_tolerance(motion):
    """Float64 rounding of two kinematics passes (ours, the scipy reference), from the data:
    per tree level a rotation composed and an offset rotated and added, each a few operations
    off by eps relative to the figure's size; 16 eps per level and pass bounds them."""
    levels = np.zeros(motion.skeleton.n_joints, dtype=int)
    for joint in range(1, motion.skeleton.n_joints):
        levels[joint] = levels[motion.skeleton.parents[joint]] + 1
    size = max(1.0, float(np.abs(motion.positions()).max()))
    return 2 * 16 * (levels.max() + 1) * np.finfo(float).eps * size


def reference_fk(motion, frame):
    skel = motion.skeleton
    offsets = motion.local_offsets()[frame]
    world, pos = [None] * skel.n_joints, np.zeros((skel.n_joints, 3))
    for j, parent in enumerate(skel.parents):
        local = rot.to_scipy(motion.rotations[frame, j])
        if parent < 0:
            world[j], pos[j] = local, motion.root_translation[frame]
        else:
            world[j] = world[parent] * local
            pos[j] = pos[parent] + world[parent].apply(offsets[j])
    return world, pos


@pytest.mark.parametrize("animated", [False, True])
@pytest.mark.parametrize("seed, n_joints", [(0, 12), (1, 1), (2, 2), (3, 31), (12, 31)])
def test_positions_and_world_rotations_match_reference(animated, seed, n_joints):
    # Seed s draws each parent among the s + 1 joints before it: chains, forks and bushes.
    motion = random_motion(seed=seed, n_joints=n_joints, animated_offsets=animated)
    positions, world_q = motion.positions(), motion.world_rotations()
    assert positions.shape == (40, n_joints, 3) and world_q.shape == (40, n_joints, 4)
    for frame in (0, 17, 39):
        world, pos = reference_fk(motion, frame)
        assert np.allclose(positions[frame], pos, rtol=0, atol=fk_tolerance(motion))
        expected = np.stack([rot.from_scipy(w)[0] for w in world])
        # Unit quaternions: the same bound with size 1.
        assert np.allclose(rot.align_signs(world_q[frame], expected), expected, rtol=0,
                           atol=fk_tolerance(motion) / max(1.0, np.abs(positions).max()))
    last = n_joints - 1
    tip = motion.end_site_positions()[last]
    assert np.allclose(tip[5], positions[5, last] + rot.quat_apply(world_q[5, last], [0, 0.1, 0]))
    with_tip = motion.positions(end_sites=[last])
    assert np.array_equal(with_tip[:, :n_joints], positions) and np.allclose(with_tip[:, -1], tip)


def test_rest_pose_and_slicing():
    motion = random_motion()
    identity = motion.copy(rotations=np.tile(rot.IDENTITY, (40, 12, 1)),
                           root_translation=np.tile(motion.skeleton.offsets[0], (40, 1)))
    assert np.allclose(identity.positions()[3], motion.skeleton.rest_positions())
    part = motion[10:20:2]
    assert part.n_frames == 5 and part.fps == 15
    assert np.allclose(part.positions(), motion.positions()[10:20:2])


def test_inconsistent_shapes_are_rejected():
    motion = random_motion()
    with pytest.raises(MotionTensorError, match="rotations"):
        Motion(motion.skeleton, 30, np.zeros((3, 3)), np.zeros((3, 5, 4)))
    with pytest.raises(MotionTensorError, match="root"):
        Skeleton(names=["a", "b"], parents=[1, -1], offsets=np.zeros((2, 3)))
    with pytest.raises(ValueError):
        Skeleton(names=["a", "a"], parents=[-1, 0], offsets=np.zeros((2, 3)))


def assert_same_skeleton(a, b):
    assert a.names == b.names and a.channels == b.channels and a.up_axis == b.up_axis
    for attribute in ("parents", "offsets", "axis_rotations"):
        assert np.array_equal(getattr(a, attribute), getattr(b, attribute)), attribute
    assert a.end_sites.keys() == b.end_sites.keys()
    assert all(np.array_equal(a.end_sites[j], b.end_sites[j]) for j in a.end_sites)


def real_skeletons(mocap_dir):
    import motion_tensor as mt
    yield mt.read_asf(mocap_dir / "hdm05/cut_amc/asf/HDM_bd.asf")
    yield mt.read_asf(mocap_dir / "cmu_asfamc/02/02.asf")
    yield mt.read_bvh(sorted((mocap_dir / "cmu_bvh_iclone").glob("*.bvh"))[0]).skeleton
    yield mt.read_bvh(sorted((mocap_dir / "bvh_fixtures").rglob("*.bvh"))[0]).skeleton


def test_to_dict_round_trips_real_skeletons_exactly_through_json(mocap_dir):
    import json
    for skeleton in real_skeletons(mocap_dir):
        data = skeleton.to_dict()
        text = json.dumps(data)
        again = Skeleton.from_dict(json.loads(text))
        assert_same_skeleton(again, skeleton)
        assert again.to_dict() == json.loads(text)
        assert json.loads(json.dumps(again.metadata)) == again.metadata
        assert again.metadata["format"] == skeleton.metadata["format"]


def test_to_dict_makes_metadata_json_safe():
    import json
    from pathlib import Path
    skeleton = Skeleton(names=["root"], parents=[-1], offsets=[[0, 1, 0]], metadata={
        "limits": {"knee": [(-np.inf, 170.0)]}, "scale": np.float32(0.5), "source": Path("/a/b.bvh"),
        "counts": np.arange(3), 7: "seven"})
    metadata = json.loads(json.dumps(skeleton.to_dict()))["metadata"]
    assert metadata == {"limits": {"knee": [[-np.inf, 170.0]]}, "scale": 0.5, "source": "/a/b.bvh",
                        "counts": [0, 1, 2], "7": "seven"}


@pytest.mark.parametrize("data, message", [
    ([1, 2], "must be a dict"),
    ({"names": ["a"], "parents": [-1]}, "lacks offsets"),
    ({"names": ["a"], "parents": [-1], "offsets": [[0, 0, 0]], "version": 99}, "version 99"),
    ({"names": ["a"], "parents": [-1], "offsets": "abc"}, "malformed"),
    ({"names": ["a"], "parents": [-1], "offsets": [[0, 0, 0]], "end_sites": {"x": [0, 0, 0]}},
     "end_sites keys"),
    ({"names": ["a", "b"], "parents": [-1, -1], "offsets": [[0, 0, 0]] * 2}, "one root"),
])
def test_from_dict_refuses_bad_descriptions(data, message):
    with pytest.raises(MotionTensorError, match=message):
        Skeleton.from_dict(data)


def test_layout_differences_name_every_mismatch():
    base = dict(names=["root", "a", "b"], parents=[-1, 0, 1], offsets=np.zeros((3, 3)))
    plain = Skeleton(**base, channels=[("Xrotation",), ("Xrotation",), ()])
    assert plain.layout_differences(Skeleton(**base, channels=[("Xrotation",), ("Yrotation", "Zrotation"), ()])) == []
    three = Skeleton(**base, channels=[("Xrotation",), ("Zrotation", "Xrotation", "Yrotation"),
                                       ("Xrotation",)])
    assert plain.layout_differences(three) == ["joint 'b' rotates in one skeleton only"]
    assert plain.layout_differences(three, channels=True) == [
        "joint 'b' rotates in one skeleton only",
        "joint 'a' has rotation channels Xrotation in one skeleton, "
        "Zrotation Xrotation Yrotation in the other",
        "joint 'b' has rotation channels (none) in one skeleton, Xrotation in the other"]
    forked = Skeleton(names=["root", "a", "b"], parents=[-1, 0, 0], offsets=np.zeros((3, 3)),
                      channels=plain.channels)
    assert plain.layout_differences(forked) == [
        "joint 'b' has parent 'a' in one skeleton, 'root' in the other"]
    renamed = Skeleton(names=["root", "a", "c"], parents=[-1, 0, 1], offsets=np.zeros((3, 3)))
    assert plain.layout_differences(renamed) == ["joints only in one skeleton: b",
                                                 "joints only in the other skeleton: c"]
    reordered = Skeleton(names=["root", "b", "a"], parents=[-1, 0, 1], offsets=np.zeros((3, 3)))
    assert plain.layout_differences(reordered) == ["the same joints in a different order"]
    # an armature's clip (Blender's Z up) and a file's (Y up): the same rotation is another turn
    z_up = Skeleton(**base, channels=plain.channels, up_axis="z")
    assert plain.layout_differences(z_up) == ["up axis 'y' in one skeleton, 'z' in the other"]
