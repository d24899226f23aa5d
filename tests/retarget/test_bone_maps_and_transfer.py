"""Bone maps and retargeting: rig naming conventions, presets, and limb directions on real rigs."""

from __future__ import annotations

import json

import numpy as np
import pytest

from motion_tensor.errors import MotionTensorError
from motion_tensor.formats import load
from motion_tensor.physics.landmarks import find_landmarks
from motion_tensor.retarget import (
    BONE_MAP_FORMAT, bone_map, find_bone_map, leg_length, load_bone_map, retarget, save_bone_map,
)
from motion_tensor.rotations import quat_apply, quat_multiply
from motion_tensor.skeleton import Motion, Skeleton
from rigs import (
    BODY, CONVENTIONS, assert_directions_kept, direction_errors, humanoid, random_motion, rigify_metarig,
    roles_of,
)

# ------------------------------------------------------------------------- bone maps

@pytest.mark.parametrize("source", sorted(CONVENTIONS))
@pytest.mark.parametrize("target", sorted(CONVENTIONS))
def test_bone_map_pairs_every_role_across_naming_conventions(source, target):
    src, tgt = humanoid(source), humanoid(target)
    found = find_bone_map(src, tgt)
    by_role = {role: name for name, role in roles_of(tgt).items()}
    expected = {}
    for name, role in roles_of(src).items():
        side = "" if role in BODY else name  # sides: compare through the limb's landmark side
        expected[name] = (role, side)
    for name, role in roles_of(src).items():
        assert name in found.pairs, f"{source} -> {target}: {name} ({role}) unmapped"
        assert roles_of(tgt)[found.pairs[name]] == role, \
            f"{source} -> {target}: {name} ({role}) -> {found.pairs[name]}"
    for name, image in found.pairs.items():  # left stays left
        src_x = src.rest_positions()[src.index(name)][0]
        tgt_x = tgt.rest_positions()[tgt.index(image)][0]
        assert src_x * tgt_x >= 0, f"{name} -> {image} changes side"
    assert not found.unmapped_source and not found.unmapped_target
    assert not found.unmapped_landmarks
    assert set(by_role) == set(roles_of(src).values())


def test_bone_map_onto_the_rigify_metarig_finds_its_neck_by_shape():
    found = find_bone_map(humanoid("asf"), rigify_metarig())
    for source, image in {"root": "spine", "lfemur": "thigh.L", "rtibia": "shin.R",
                          "lfoot": "foot.L", "lclavicle": "shoulder.L", "lhumerus": "upper_arm.L",
                          "rradius": "forearm.R", "lhand": "hand.L", "lowerneck": "spine.004",
                          "thorax": "spine.003", "head": "spine.006"}.items():
        assert found.pairs[source] == image
    assert {"breast.L", "heel.02.R", "pelvis.L"} <= set(found.unmapped_target)
    motion = random_motion(humanoid("asf"))
    on_metarig = retarget(motion, rigify_metarig(), found.pairs)
    for errors in direction_errors(motion, on_metarig).values():
        assert errors.max() < 1e-9  # degrees: exact up to rounding


def test_unmapped_joints_are_listed_not_guessed():
    src, tgt = humanoid("asf"), humanoid("rigify_def", twist_bones=True)
    found = find_bone_map(src, tgt)
    twists = sorted(n for n, role in roles_of(tgt).items() if role == "twist")
    assert sorted(found.unmapped_target) == twists
    assert not set(twists) & set(found.pairs.values())
    assert found.how["lfemur"] == "landmark" and found.how["root"] == "root"
    assert "unmapped target joints: " + ", ".join(found.unmapped_target) in found.summary()


def test_landmarks_without_a_partner_are_named():
    src = humanoid("asf")
    armless = humanoid("mixamo")
    keep = [j for j, n in enumerate(armless.names)
            if not any(w in n for w in ("LeftArm", "LeftForeArm", "LeftHand"))]
    cut = Skeleton([armless.names[j] for j in keep],
                   [keep.index(armless.parents[j]) if j else -1 for j in keep],
                   armless.offsets[keep], end_sites={keep.index(j): v for j, v in
                                                     armless.end_sites.items()})
    found = find_bone_map(src, cut)
    assert {"left_elbow", "left_wrist"} <= set(found.unmapped_landmarks)
    assert "right_elbow" not in found.unmapped_landmarks
    assert "landmarks without a partner: " in found.summary()


def test_bone_map_on_real_rigs(mocap_dir):
    hdm = load(mocap_dir / "hdm05/cut_amc/asf/HDM_bd.asf")
    mixamo = load(mocap_dir / "bvh_fixtures/bvh-python/test_freebvh.bvh").skeleton
    iclone = load(sorted((mocap_dir / "cmu_bvh_iclone").glob("*.bvh"))[0]).skeleton
    skeleton = hdm.skeleton if isinstance(hdm, Motion) else hdm
    to_mixamo = bone_map(skeleton, mixamo)
    for source, image in {"root": "Hips", "lfemur": "LeftUpLeg", "rtibia": "RightLeg",
                          "lfoot": "LeftFoot", "lclavicle": "LeftShoulder", "lhumerus": "LeftArm",
                          "rradius": "RightForeArm", "lhand": "LeftHand", "thorax": "Spine2",
                          "lowerneck": "Neck"}.items():
        assert to_mixamo[source] == "mixamorig:" + image
    to_cc = find_bone_map(skeleton, iclone)
    assert to_cc.pairs["lfemur"] == "CC_Base_L_Thigh" and to_cc.pairs["root"] == "CC_Base_Hip"
    assert to_cc.pairs["rhumerus"] == "CC_Base_R_Upperarm"
    assert "CC_Base_L_ThighTwist01" in to_cc.unmapped_target


# --------------------------------------------------------------------------- presets

def test_preset_round_trip_and_edit(tmp_path):
    src, tgt = humanoid("asf"), humanoid("mixamo")
    mapping = bone_map(src, tgt)
    mapping.pop("lfingers")  # an edit: leave the fingers out
    path = tmp_path / "asf_to_mixamo.json"
    save_bone_map(mapping, path, source=src, target=tgt)
    document = json.loads(path.read_text(encoding="utf-8"))
    assert document["format"] == BONE_MAP_FORMAT and document["target_root"] == "mixamorig:Hips"
    assert load_bone_map(path, source=src, target=tgt) == mapping


@pytest.mark.parametrize("content, message", [
    ("{not json", "not JSON"),
    ('{"format": "something else", "version": 1, "pairs": {}}', "not a bone map"),
    (json.dumps({"format": BONE_MAP_FORMAT, "version": 99, "pairs": {}}), "version 99"),
    (json.dumps({"format": BONE_MAP_FORMAT, "version": 1, "pairs": ["root"]}), "mapping of names"),
    (json.dumps({"format": BONE_MAP_FORMAT, "version": 1, "pairs": {"nojoint": "mixamorig:Hips"}}),
     "source joints the source skeleton"),
    (json.dumps({"format": BONE_MAP_FORMAT, "version": 1,
                 "pairs": {"lfemur": "mixamorig:Hips", "root": "mixamorig:Hips"}}),
     "more than one source joint: mixamorig:Hips"),
])
def test_bad_presets_are_refused_naming_the_file(tmp_path, content, message):
    path = tmp_path / "preset.json"
    path.write_text(content, encoding="utf-8")
    with pytest.raises(MotionTensorError, match=message) as error:
        load_bone_map(path, source=humanoid("asf"), target=humanoid("mixamo"))
    assert str(path) in str(error.value)


def test_saving_a_bad_map_writes_nothing(tmp_path):
    path = tmp_path / "preset.json"
    with pytest.raises(MotionTensorError, match="target joints the target skeleton"):
        save_bone_map({"root": "Pelvis"}, path, target=humanoid("mixamo"))
    assert not path.exists()


# ----------------------------------------------------------------------- retargeting

def test_retarget_keeps_limb_directions_across_rest_poses_and_extra_joints():
    source = random_motion(humanoid("asf"))
    target = humanoid("rigify_def", arm_drop_deg=45.0, twist_bones=True)
    result = retarget(source, target)
    assert result.skeleton is target and result.n_frames == source.n_frames
    # Exact up to rounding: a few dozen float64 rotations compose each direction.
    exact = 1e-9
    for limb, errors in direction_errors(source, result).items():
        assert errors.max() < exact, limb
    # The twist joints share their chain's rotation: the chain bends only at its mapped joints.
    world = result.world_rotations()
    for name, role in roles_of(target).items():
        if role == "twist":
            j = target.index(name)
            assert np.allclose(np.abs(np.sum(world[:, j] * world[:, target.parents[j]], -1)), 1.0)


def test_retarget_onto_its_own_skeleton_gives_the_motion_back():
    source = random_motion(humanoid("mixamo", twist_bones=True))
    same = retarget(source, source.skeleton)
    scale = np.abs(source.positions()).max()
    assert np.abs(same.positions() - source.positions()).max() < 1e3 * np.finfo(float).eps * scale


def test_retarget_onto_a_z_up_rig_turns_the_world_with_it():
    source = random_motion(humanoid("generic"))
    y_up = humanoid("unreal")
    to_z = np.array([np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0])  # +90 degrees about x: y -> z
    z_up = Skeleton(y_up.names, y_up.parents, quat_apply(to_z, y_up.offsets), up_axis="z",
                    end_sites={j: quat_apply(to_z, v) for j, v in y_up.end_sites.items()})
    on_y, on_z = retarget(source, y_up), retarget(source, z_up)
    assert np.allclose(quat_apply(to_z, on_y.positions()), on_z.positions(), atol=1e-9)
    for errors in direction_errors(source, on_z, up=to_z).values():
        assert errors.max() < 1e-9  # degrees: exact up to rounding


def test_a_rig_whose_rest_is_not_its_bind_pose_is_aligned_in_a_given_pose():
    source = random_motion(humanoid("asf"))
    bind = humanoid("character_creator")
    # The same rig stored with its legs folded up at rest (as the iClone BVH files are),
    # and the pose that unfolds them: half a turn about the forward axis at each thigh.
    half_turn = np.array([0.0, 0.0, 0.0, 1.0])
    thighs = [bind.index(f"CC_Base_{s}_Thigh") for s in "LR"]
    below = [j for j in range(bind.n_joints) if any(
        j != t and t in _ancestors(bind, j) for t in thighs)]
    offsets = bind.offsets.copy()
    offsets[below] = quat_apply(half_turn, offsets[below])
    folded = Skeleton(bind.names, bind.parents, offsets, end_sites=bind.end_sites)
    unfold = np.tile([1.0, 0.0, 0.0, 0.0], (1, bind.n_joints, 1))
    unfold[0, thighs] = half_turn
    pose = Motion(folded, 30.0, bind.offsets[:1], unfold)
    assert np.allclose(pose.positions()[0], bind.rest_positions(), atol=1e-12)

    on_bind = retarget(source, bind)
    on_folded = retarget(source, folded, target_pose=pose)
    assert np.allclose(on_folded.positions(), on_bind.positions(), atol=1e-9)
    expected = quat_multiply(on_bind.world_rotations(), pose.world_rotations()[0])
    assert np.allclose(np.abs(np.sum(on_folded.world_rotations() * expected, -1)), 1.0,
                       atol=1e-9)
    # Back again, aligned in the same pose: the source's mapped joints as they were.
    back = retarget(on_folded, source.skeleton, source_pose=pose)
    mapped = [source.skeleton.index(n) for n in bone_map(source.skeleton, bind)]
    assert np.allclose(np.abs(np.sum(back.world_rotations()[:, mapped]
                                     * source.world_rotations()[:, mapped], -1)), 1.0, atol=1e-9)
    with pytest.raises(MotionTensorError, match="target_pose must be a Motion"):
        retarget(source, folded, target_pose=source)


def _ancestors(skeleton: Skeleton, joint: int) -> list[int]:
    out = []
    while joint > 0:
        joint = int(skeleton.parents[joint])
        out.append(joint)
    return out


def test_root_follows_the_hips_scaled_by_leg_length():
    source = random_motion(humanoid("asf"))
    small = humanoid("mixamo")
    small = Skeleton(small.names, small.parents, small.offsets * 0.8, end_sites=small.end_sites)
    result = retarget(source, small)
    ratio = leg_length(small) / leg_length(source.skeleton)
    assert ratio == pytest.approx(0.8)
    assert result.metadata["leg_length_ratio"] == pytest.approx(ratio)

    def mid_hip(motion):
        joints = find_landmarks(motion.skeleton).joints()
        return motion.positions()[:, [joints["left_hip"], joints["right_hip"]]].mean(axis=1)

    assert np.allclose(mid_hip(result), ratio * mid_hip(source), atol=1e-9)


def test_retarget_refuses_bad_maps_and_rigs_without_legs():
    source = random_motion(humanoid("asf"), n_frames=4)
    target = humanoid("mixamo")
    with pytest.raises(MotionTensorError, match="target joints the target skeleton"):
        retarget(source, target, {"lfemur": "mixamorig:NoSuchBone"})
    with pytest.raises(MotionTensorError, match="must be a Skeleton"):
        retarget(source, source)
    arms_only = Skeleton(["Hips", "Spine", "Neck"], [-1, 0, 1], [[0, 1, 0], [0, .3, 0], [0, .3, 0]])
    with pytest.raises(MotionTensorError, match="legs|left_hip"):
        retarget(source, arms_only, {"root": "Hips"})


# ----------------------------------------------------------------- real rigs, real clips

@pytest.fixture(scope="module")
def real_rigs(mocap_dir):
    return {
        "hdm05": load(mocap_dir / "hdm05/cut_amc/grabHighR/HDM_bd_grabHighR_001_120.amc"),
        "mixamo": load(mocap_dir / "bvh_fixtures/bvh-python/test_freebvh.bvh"),
        "character_creator": load(sorted((mocap_dir / "cmu_bvh_iclone").glob("*.bvh"))[0]),
        "pymo": load(mocap_dir / "bvh_fixtures/pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh"),
    }


@pytest.mark.parametrize("rig", ["mixamo", "character_creator", "pymo"])
def test_hdm05_onto_real_rigs_and_back(real_rigs, rig):
    clip = real_rigs["hdm05"]
    there = retarget(clip, real_rigs[rig].skeleton)
    assert_directions_kept(clip, there)
    back = retarget(there, clip.skeleton)
    assert_directions_kept(clip, back)
    assert_directions_kept(real_rigs[rig], retarget(real_rigs[rig], clip.skeleton))

    def hip_height(motion):
        joints = find_landmarks(motion.skeleton).joints()
        return np.median(motion.positions()[:, [joints["left_hip"], joints["right_hip"]], 1])

    ratio = leg_length(real_rigs[rig].skeleton) / leg_length(clip.skeleton)
    assert hip_height(there) / hip_height(clip) == pytest.approx(ratio, rel=0.05)


WALKS_AND_HOPS = ("02_01", "02_02", "02_04")   # CMU subject 02: two walks, jumps on the spot


@pytest.mark.parametrize("clip", WALKS_AND_HOPS)
def test_retargeted_walks_and_hops_with_fix_feet_keep_the_sources_contacts(mocap_dir, clip):
    # Issue 22 §2, measured on the source's own floor (subject 02's rises 1.8 cm per metre
    # along the walks and its planted toes sit ~4.5 cm up) and on that floor carried onto
    # the target: contacts as an onlooker sees them (lowest toe < 3 cm up, < 0.5 m/s, both
    # scaled by the rig), never the fix's own.
    from motion_tensor.physics.contacts import find_floor
    from motion_tensor.quality import motion_quality, toe_contacts
    from motion_tensor.retarget import floor_on_target
    walk = load(mocap_dir / "cmu_asfamc" / "02" / f"{clip}.amc")
    floor = find_floor(walk)
    source, source_contacts = motion_quality(walk, floor), toe_contacts(walk, floor)
    assert source_contacts.mean() > 0.3                      # the source stands on its floor
    assert toe_contacts(walk, 0.0).mean() < 0.5 * source_contacts.mean()   # not on height 0
    rigs = {"mixamo": "bvh_fixtures/bvh-python/test_freebvh.bvh",
            "hdm05": "hdm05/cut_amc/grabHighR/HDM_bd_grabHighR_001_120.amc",
            "pymo": "bvh_fixtures/pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh"}
    for name, path in rigs.items():
        rig = load(mocap_dir / path).skeleton
        plain, fixed = retarget(walk, rig), retarget(walk, rig, fix_feet=True)
        ratio = fixed.metadata["leg_length_ratio"]
        on_target = floor_on_target(floor, walk, fixed)
        contacts = toe_contacts(fixed, on_target, scale=ratio)
        overlap = (contacts & source_contacts).sum() / (contacts | source_contacts).sum()
        assert overlap >= 0.8, name
        before, after = motion_quality(plain, on_target), motion_quality(fixed, on_target)
        assert before.min_toe_height < -0.01 * ratio, name     # toes sank into the floor
        assert after.min_toe_height >= -0.01 * ratio, name     # no longer, scaled by the rig
        assert after.toe_speed_low <= 1.2 * source.toe_speed_low * ratio, name
        assert after.p99_pop <= before.p99_pop + 2.0, name     # no knee flipping over
        # The body keeps its path across the floor.
        up = "xyz".index(rig.up_axis)
        across = [k for k in range(3) if k != up]
        assert np.allclose(fixed.root_translation[:, across], plain.root_translation[:, across])
