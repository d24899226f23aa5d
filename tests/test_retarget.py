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
from motion_tensor.rotations import euler_to_quat, quat_apply, quat_multiply
from motion_tensor.skeleton import Motion, Skeleton

# ------------------------------------------------------------------ procedural rigs

# role: (parent role, rest offset in metres, y up, +x the body's left, +z forward)
_BODY = {
    "pelvis": (None, (0.0, 0.95, 0.0)),
    "spine": ("pelvis", (0.0, 0.10, 0.0)),
    "chest": ("spine", (0.0, 0.25, 0.0)),
    "neck": ("chest", (0.0, 0.18, 0.0)),
    "head": ("neck", (0.0, 0.10, 0.0)),
}
_SIDE = {
    "thigh": ("pelvis", (0.09, -0.07, 0.0)),
    "shin": ("thigh", (0.0, -0.42, 0.0)),
    "foot": ("shin", (0.0, -0.40, 0.0)),
    "toe": ("foot", (0.0, -0.06, 0.12)),
    "clavicle": ("chest", (0.04, 0.15, 0.0)),
    "upper_arm": ("clavicle", (0.14, 0.0, 0.0)),
    "forearm": ("upper_arm", (0.28, 0.0, 0.0)),
    "hand": ("forearm", (0.25, 0.0, 0.0)),
    "middle1": ("hand", (0.09, 0.0, 0.0)),
}

# Names per convention; "{s}" is the side as the convention spells it.
_CONVENTIONS = {
    "mixamo": ({"L": "Left", "R": "Right"}, {
        "pelvis": "mixamorig:Hips", "spine": "mixamorig:Spine", "chest": "mixamorig:Spine2",
        "neck": "mixamorig:Neck", "head": "mixamorig:Head", "thigh": "mixamorig:{s}UpLeg",
        "shin": "mixamorig:{s}Leg", "foot": "mixamorig:{s}Foot", "toe": "mixamorig:{s}ToeBase",
        "clavicle": "mixamorig:{s}Shoulder", "upper_arm": "mixamorig:{s}Arm",
        "forearm": "mixamorig:{s}ForeArm", "hand": "mixamorig:{s}Hand",
        "middle1": "mixamorig:{s}HandMiddle1"}),
    "unreal": ({"L": "l", "R": "r"}, {
        "pelvis": "pelvis", "spine": "spine_01", "chest": "spine_03", "neck": "neck_01",
        "head": "head", "thigh": "thigh_{s}", "shin": "calf_{s}", "foot": "foot_{s}",
        "toe": "ball_{s}", "clavicle": "clavicle_{s}", "upper_arm": "upperarm_{s}",
        "forearm": "lowerarm_{s}", "hand": "hand_{s}", "middle1": "middle_01_{s}"}),
    "character_creator": ({"L": "L", "R": "R"}, {
        "pelvis": "CC_Base_Hip", "spine": "CC_Base_Waist", "chest": "CC_Base_Spine02",
        "neck": "CC_Base_NeckTwist01", "head": "CC_Base_Head", "thigh": "CC_Base_{s}_Thigh",
        "shin": "CC_Base_{s}_Calf", "foot": "CC_Base_{s}_Foot", "toe": "CC_Base_{s}_ToeBase",
        "clavicle": "CC_Base_{s}_Clavicle", "upper_arm": "CC_Base_{s}_Upperarm",
        "forearm": "CC_Base_{s}_Forearm", "hand": "CC_Base_{s}_Hand",
        "middle1": "CC_Base_{s}_Mid1"}),
    "rigify_def": ({"L": "L", "R": "R"}, {
        "pelvis": "DEF-spine", "spine": "DEF-spine.001", "chest": "DEF-spine.003",
        "neck": "DEF-neck", "head": "DEF-head", "thigh": "DEF-thigh.{s}",
        "shin": "DEF-shin.{s}", "foot": "DEF-foot.{s}", "toe": "DEF-toe.{s}",
        "clavicle": "DEF-shoulder.{s}", "upper_arm": "DEF-upper_arm.{s}",
        "forearm": "DEF-forearm.{s}", "hand": "DEF-hand.{s}", "middle1": "DEF-f_middle.01.{s}"}),
    "generic": ({"L": "Left", "R": "Right"}, {
        "pelvis": "Hips", "spine": "Spine", "chest": "Chest", "neck": "Neck", "head": "Head",
        "thigh": "{s}UpLeg", "shin": "{s}Leg", "foot": "{s}Foot", "toe": "{s}ToeBase",
        "clavicle": "{s}Shoulder", "upper_arm": "{s}Arm", "forearm": "{s}ForeArm",
        "hand": "{s}Hand", "middle1": "{s}HandMiddle1"}),
    "asf": ({"L": "l", "R": "r"}, {
        "pelvis": "root", "spine": "lowerback", "chest": "thorax", "neck": "lowerneck",
        "head": "head", "thigh": "{s}femur", "shin": "{s}tibia", "foot": "{s}foot",
        "toe": "{s}toes", "clavicle": "{s}clavicle", "upper_arm": "{s}humerus",
        "forearm": "{s}radius", "hand": "{s}hand", "middle1": "{s}fingers"}),
}


def humanoid(convention: str, arm_drop_deg: float = 0.0, twist_bones: bool = False) -> Skeleton:
    """A humanoid in ``convention``'s names; arms lowered by ``arm_drop_deg`` (A-pose);
    ``twist_bones`` puts an unmapped joint halfway along each thigh and upper arm."""
    sides, names = _CONVENTIONS[convention]
    drop = np.radians(arm_drop_deg)
    rows: list[tuple[str, str | None, np.ndarray, str]] = []  # name, parent name, offset, role
    for role, (parent, offset) in _BODY.items():
        rows.append((names[role], names[parent] if parent else None, np.array(offset), role))
    for side, sign in (("L", 1.0), ("R", -1.0)):
        spelled = sides[side]
        for role, (parent, offset) in _SIDE.items():
            offset = np.array(offset) * [sign, 1.0, 1.0]
            if role in ("forearm", "hand", "middle1", "upper_arm") and drop:
                offset = np.array([offset[0] * np.cos(drop), -abs(offset[0]) * np.sin(drop), 0.0])
            parent_name = (names[parent] if parent in _BODY else names[parent].format(s=spelled))
            name = names[role].format(s=spelled)
            if twist_bones and role in ("shin", "forearm"):
                twist = f"{parent_name}_twist"
                rows.append((twist, parent_name, offset / 2, "twist"))
                rows.append((name, twist, offset / 2, role))
            else:
                rows.append((name, parent_name, offset, role))
    order = [r[0] for r in rows]
    parents = [-1 if r[1] is None else order.index(r[1]) for r in rows]
    end_sites = {order.index(names["head"]): np.array([0.0, 0.2, 0.0])}
    return Skeleton(order, parents, [r[2] for r in rows], end_sites=end_sites,
                    metadata={"roles": {r[0]: r[3] for r in rows}})


def _roles(skeleton: Skeleton) -> dict[str, str]:
    return skeleton.metadata["roles"]


def random_motion(skeleton: Skeleton, n_frames: int = 40, seed: int = 0) -> Motion:
    """Smooth random joint rotations within +-40 degrees, a walking root."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, n_frames)[:, None, None]
    phase, amplitude = rng.uniform(0, 2 * np.pi, (1, skeleton.n_joints, 3)), rng.uniform(
        0, 40, (1, skeleton.n_joints, 3))
    angles = amplitude * np.sin(2 * np.pi * t + phase)
    root = np.column_stack([np.zeros(n_frames), np.full(n_frames, 0.95),
                            np.linspace(0, 1.2, n_frames)])
    return Motion(skeleton, 60.0, root, euler_to_quat(angles, "xyz", degrees=True), name="random")


_LIMBS = {"thigh": ("hip", "knee"), "shank": ("knee", "ankle"),
          "upper_arm": ("shoulder", "elbow"), "forearm": ("elbow", "wrist")}


def limb_directions(motion: Motion) -> dict[str, np.ndarray]:
    """Unit world directions ``(F, 3)`` of thighs, shanks, upper arms and forearms, per side."""
    joints = find_landmarks(motion.skeleton).joints()
    positions = motion.positions()
    out = {}
    for side in ("left", "right"):
        for limb, (a, b) in _LIMBS.items():
            v = positions[:, joints[f"{side}_{b}"]] - positions[:, joints[f"{side}_{a}"]]
            out[f"{side}_{limb}"] = v / np.linalg.norm(v, axis=-1, keepdims=True)
    return out


def direction_errors(a: Motion, b: Motion, up=None) -> dict[str, np.ndarray]:
    """Per limb, per frame angle in degrees between the limb directions of two motions."""
    da, db = limb_directions(a), limb_directions(b)
    out = {}
    for limb in da:
        va = da[limb] if up is None else quat_apply(up, da[limb])
        # atan2 keeps the precision arccos loses near zero: exact transfers score ~1e-14 degrees.
        out[limb] = np.degrees(np.arctan2(np.linalg.norm(np.cross(va, db[limb]), axis=-1),
                                          np.sum(va * db[limb], axis=-1)))
    return out


def assert_directions_kept(a: Motion, b: Motion, up=None) -> None:
    for limb, errors in direction_errors(a, b, up).items():
        assert np.median(errors) <= 5.0 and np.percentile(errors, 95) <= 12.0, \
            f"{limb}: median {np.median(errors):.2f}, p95 {np.percentile(errors, 95):.2f} degrees"


# ------------------------------------------------------------------------- bone maps

@pytest.mark.parametrize("source", sorted(_CONVENTIONS))
@pytest.mark.parametrize("target", sorted(_CONVENTIONS))
def test_bone_map_pairs_every_role_across_naming_conventions(source, target):
    src, tgt = humanoid(source), humanoid(target)
    found = find_bone_map(src, tgt)
    by_role = {role: name for name, role in _roles(tgt).items()}
    expected = {}
    for name, role in _roles(src).items():
        side = "" if role in _BODY else name  # sides: compare through the limb's landmark side
        expected[name] = (role, side)
    for name, role in _roles(src).items():
        assert name in found.pairs, f"{source} -> {target}: {name} ({role}) unmapped"
        assert _roles(tgt)[found.pairs[name]] == role, \
            f"{source} -> {target}: {name} ({role}) -> {found.pairs[name]}"
    for name, image in found.pairs.items():  # left stays left
        src_x = src.rest_positions()[src.index(name)][0]
        tgt_x = tgt.rest_positions()[tgt.index(image)][0]
        assert src_x * tgt_x >= 0, f"{name} -> {image} changes side"
    assert not found.unmapped_source and not found.unmapped_target
    assert not found.unmapped_landmarks
    assert set(by_role) == set(_roles(src).values())


def rigify_metarig() -> Skeleton:
    """The bone layout of Rigify's human metarig (heads as joints, Blender 4.x names): spine
    bones ``spine`` .. ``spine.006`` without a neck or head name, extra pelvis, breast,
    heel and palm bones."""
    rows = [("spine", None, (0, 1.0, 0.03)), ("spine.001", "spine", (0, 0.13, 0)),
            ("spine.002", "spine.001", (0, 0.12, 0)), ("spine.003", "spine.002", (0, 0.12, 0)),
            ("spine.004", "spine.003", (0, 0.2, 0)), ("spine.005", "spine.004", (0, 0.05, 0.01)),
            ("spine.006", "spine.005", (0, 0.05, 0.01))]
    for s, x in (("L", 1), ("R", -1)):
        rows += [(f"pelvis.{s}", "spine", (0, 0, 0)), (f"thigh.{s}", "spine", (0.1 * x, 0, 0)),
                 (f"shin.{s}", f"thigh.{s}", (0, -0.45, 0.01)),
                 (f"foot.{s}", f"shin.{s}", (0, -0.42, -0.02)),
                 (f"toe.{s}", f"foot.{s}", (0, -0.05, 0.12)),
                 (f"heel.02.{s}", f"shin.{s}", (0.04 * x, -0.47, -0.05)),
                 (f"breast.{s}", "spine.003", (0.1 * x, 0.05, 0.1)),
                 (f"shoulder.{s}", "spine.003", (0.02 * x, 0.15, 0.05)),
                 (f"upper_arm.{s}", f"shoulder.{s}", (0.17 * x, 0, -0.05)),
                 (f"forearm.{s}", f"upper_arm.{s}", (0.28 * x, -0.02, 0)),
                 (f"hand.{s}", f"forearm.{s}", (0.26 * x, -0.02, 0)),
                 (f"palm.02.{s}", f"hand.{s}", (0.02 * x, 0, 0)),
                 (f"f_middle.01.{s}", f"palm.02.{s}", (0.08 * x, 0, 0)),
                 (f"thumb.01.{s}", f"hand.{s}", (0.02 * x, -0.01, 0.03))]
    names = [r[0] for r in rows]
    return Skeleton(names, [-1 if r[1] is None else names.index(r[1]) for r in rows],
                    [r[2] for r in rows],
                    end_sites={names.index("spine.006"): np.array([0, 0.2, 0])})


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
    twists = sorted(n for n, role in _roles(tgt).items() if role == "twist")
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
    for name, role in _roles(target).items():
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
