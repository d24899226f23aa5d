"""Procedural rigs shared by the tests: humanoids in common naming conventions, Rigify's
metarig layout, smooth random motions and limb-direction checks."""

from __future__ import annotations

import numpy as np

from motion_tensor.physics.landmarks import find_landmarks
from motion_tensor.rotations import euler_to_quat, quat_apply
from motion_tensor.skeleton import Motion, Skeleton

# role: (parent role, rest offset in metres, y up, +x the body's left, +z forward)
BODY = {
    "pelvis": (None, (0.0, 0.95, 0.0)),
    "spine": ("pelvis", (0.0, 0.10, 0.0)),
    "chest": ("spine", (0.0, 0.25, 0.0)),
    "neck": ("chest", (0.0, 0.18, 0.0)),
    "head": ("neck", (0.0, 0.10, 0.0)),
}
SIDE = {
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

# The BVH-style names of Mixamo's and many exporters' rigs; "{s}" is the side as a convention spells it.
_GENERIC = {
    "pelvis": "Hips", "spine": "Spine", "chest": "Chest", "neck": "Neck", "head": "Head",
    "thigh": "{s}UpLeg", "shin": "{s}Leg", "foot": "{s}Foot", "toe": "{s}ToeBase",
    "clavicle": "{s}Shoulder", "upper_arm": "{s}Arm", "forearm": "{s}ForeArm",
    "hand": "{s}Hand", "middle1": "{s}HandMiddle1"}

# Names per convention: the side spellings and the name of each role.
CONVENTIONS = {
    # Mixamo's are the generic names behind its prefix, its upper chest being Spine2
    "mixamo": ({"L": "Left", "R": "Right"},
               {role: "mixamorig:" + name for role, name in {**_GENERIC, "chest": "Spine2"}.items()}),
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
    "generic": ({"L": "Left", "R": "Right"}, _GENERIC),
    "asf": ({"L": "l", "R": "r"}, {
        "pelvis": "root", "spine": "lowerback", "chest": "thorax", "neck": "lowerneck",
        "head": "head", "thigh": "{s}femur", "shin": "{s}tibia", "foot": "{s}foot",
        "toe": "{s}toes", "clavicle": "{s}clavicle", "upper_arm": "{s}humerus",
        "forearm": "{s}radius", "hand": "{s}hand", "middle1": "{s}fingers"}),
}


def humanoid(convention: str, arm_drop_deg: float = 0.0, twist_bones: bool = False) -> Skeleton:
    """A humanoid in ``convention``'s names; arms lowered by ``arm_drop_deg`` (A-pose);
    ``twist_bones`` puts an unmapped joint halfway along each thigh and upper arm."""
    sides, names = CONVENTIONS[convention]
    drop = np.radians(arm_drop_deg)
    rows: list[tuple[str, str | None, np.ndarray, str]] = []  # name, parent name, offset, role
    for role, (parent, offset) in BODY.items():
        rows.append((names[role], names[parent] if parent else None, np.array(offset), role))
    for side, sign in (("L", 1.0), ("R", -1.0)):
        spelled = sides[side]
        for role, (parent, offset) in SIDE.items():
            offset = np.array(offset) * [sign, 1.0, 1.0]
            if role in ("forearm", "hand", "middle1", "upper_arm") and drop:
                offset = np.array([offset[0] * np.cos(drop), -abs(offset[0]) * np.sin(drop), 0.0])
            parent_name = (names[parent] if parent in BODY else names[parent].format(s=spelled))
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


def roles_of(skeleton: Skeleton) -> dict[str, str]:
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


LIMBS = {"thigh": ("hip", "knee"), "shank": ("knee", "ankle"),
          "upper_arm": ("shoulder", "elbow"), "forearm": ("elbow", "wrist")}


def limb_directions(motion: Motion) -> dict[str, np.ndarray]:
    """Unit world directions ``(F, 3)`` of thighs, shanks, upper arms and forearms, per side."""
    joints = find_landmarks(motion.skeleton).joints()
    positions = motion.positions()
    out = {}
    for side in ("left", "right"):
        for limb, (a, b) in LIMBS.items():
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
