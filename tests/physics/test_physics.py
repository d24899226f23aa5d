"""Physics features: de Leva segment maps, centres of mass, derivatives, momenta, flights.

Synthetic motions built here have known answers (a ballistic flight falls at
exactly -g, a body at rest has none, a rigid spin has a known angular
momentum); the tests on the real clips check the physics of recorded jumps.
Where a synthetic answer is exact, the tolerance is a rounding bound derived
from the motion (float64 eps, the skeleton's depth, the positions' scale, the
differentiator's gain and conditioning), so it holds on any BLAS and CPU.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import motion_tensor as mt
from motion_tensor import Motion, MotionTensorError, Skeleton
from motion_tensor.physics import (
    DE_LEVA_1996, FEATURE_PRESETS, LANDMARK_NAMES, STANDARD_GRAVITY, BodyPoint, feature_labels,
    find_landmarks, foot_heights, smooth_derivative,
)
from motion_tensor.physics.facing import up_rotation
from motion_tensor.physics.features import PAPER_PRESETS, feature_group_size
from motion_tensor.physics.landmarks import side_and_part
from motion_tensor.rotations import euler_to_quat

G = STANDARD_GRAVITY
EPS = np.finfo(float).eps


def position_tolerance(motion: Motion) -> float:
    """Bound on the rounding of a body point of ``motion`` (metres).

    Forward kinematics composes one quaternion product and one rotated
    offset per level of the tree, each a few 4-term sums (within about 5 eps
    of the positions' scale); a body point combines a few joints with weights
    summing to 1.
    """
    parents = motion.skeleton.parents
    depth = [0] * len(parents)
    for j in range(1, len(parents)):        # parents come first
        depth[j] = depth[parents[j]] + 1
    scale = np.abs(motion.positions()).max()
    return 10 * (max(depth) + 2) * EPS * scale


def derivative_tolerance(motion: Motion, order: int) -> float:
    """Bound on the rounding of a smoothed derivative of ``motion``'s body points.

    The differentiator is linear in the samples: built as a matrix from the
    identity, its largest absolute row sum is its gain from the points'
    rounding to the derivative.  Its edge rows come from a least-squares
    polynomial fit over a window, which adds the fit's rounding, the
    Vandermonde matrix's condition number times eps, relative to the samples.
    """
    operator = smooth_derivative(np.eye(motion.n_frames), motion.fps, order)
    gain = np.abs(operator).sum(axis=1).max()
    window = int(np.count_nonzero(operator, axis=1).max())
    fit = np.linalg.cond(np.vander(np.arange(window, dtype=float), min(3, window)))
    scale = np.abs(motion.positions()).max()
    return gain * (position_tolerance(motion) + window * fit * EPS * scale)


def momentum_tolerance(motion: Motion, body_mass: float = 75.0) -> float:
    """Bound on the rounding of an angular momentum ``m (c - p) x v`` of ``motion`` (kg m^2/s).

    The lever is at most twice the positions' scale and carries their
    rounding; the velocity carries the differentiator's.
    """
    scale = np.abs(motion.positions()).max()
    speed = np.abs(smooth_derivative(motion.positions(), motion.fps, 1)).max()
    return body_mass * (2 * scale * derivative_tolerance(motion, 1)
                        + 2 * position_tolerance(motion) * speed + 4 * EPS * 2 * scale * speed)

# HDM05-like ASF skeleton, each bone a joint at its start; Y up, facing +Z, left = +X.
# Bone vectors (metres) approximate HDM_bd.asf.
ASF_BONES = {
    "root": (None, (0, 0, 0)),
    "lhipjoint": ("root", (0.073, -0.101, 0.033)), "lfemur": ("lhipjoint", (0, -0.414, 0)),
    "ltibia": ("lfemur", (0, -0.394, 0)), "lfoot": ("ltibia", (0, -0.05, 0.124)),
    "ltoes": ("lfoot", (0, 0, 0.065)),
    "rhipjoint": ("root", (-0.073, -0.101, 0.033)), "rfemur": ("rhipjoint", (0, -0.414, 0)),
    "rtibia": ("rfemur", (0, -0.394, 0)), "rfoot": ("rtibia", (0, -0.05, 0.124)),
    "rtoes": ("rfoot", (0, 0, 0.065)),
    "lowerback": ("root", (0, 0.125, 0)), "upperback": ("lowerback", (0, 0.124, 0)),
    "thorax": ("upperback", (0, 0.125, 0)), "lowerneck": ("thorax", (0, 0.098, 0)),
    "upperneck": ("lowerneck", (0, 0.099, 0)), "head": ("upperneck", (0, 0.1, 0)),
    "lclavicle": ("thorax", (0.2, 0.05, 0)), "lhumerus": ("lclavicle", (0.273, 0, 0)),
    "lradius": ("lhumerus", (0.17, 0, 0)), "lwrist": ("lradius", (0.085, 0, 0)),
    "lhand": ("lwrist", (0.072, 0, 0)), "lfingers": ("lhand", (0.058, 0, 0)),
    "lthumb": ("lwrist", (0.06, 0, 0.06)),
    "rclavicle": ("thorax", (-0.2, 0.05, 0)), "rhumerus": ("rclavicle", (-0.273, 0, 0)),
    "rradius": ("rhumerus", (-0.17, 0, 0)), "rwrist": ("rradius", (-0.085, 0, 0)),
    "rhand": ("rwrist", (-0.072, 0, 0)), "rfingers": ("rhand", (-0.058, 0, 0)),
    "rthumb": ("rwrist", (-0.06, 0, 0.06)),
}
HIP_HEIGHT = 0.101 + 0.414 + 0.394 + 0.05  # root above the ankle-to-ground line

# The same body under other rigs' names (structure unchanged).
RENAMES = {
    "cmu_bvh": {"root": "Hips", "lhipjoint": "LHipJoint", "lfemur": "LeftUpLeg",
                "ltibia": "LeftLeg", "lfoot": "LeftFoot", "ltoes": "LeftToeBase",
                "lowerback": "LowerBack", "upperback": "Spine", "thorax": "Spine1",
                "lowerneck": "Neck", "upperneck": "Neck1", "head": "Head",
                "lclavicle": "LeftShoulder", "lhumerus": "LeftArm", "lradius": "LeftForeArm",
                "lwrist": "LeftForeArmRoll", "lhand": "LeftHand", "lfingers": "LeftFingerBase",
                "lthumb": "LThumb"},
    "mixamo": {"root": "mixamorig:Hips", "lhipjoint": "mixamorig:LeftHipBone",
               "lfemur": "mixamorig:LeftUpLeg", "ltibia": "mixamorig:LeftLeg",
               "lfoot": "mixamorig:LeftFoot", "ltoes": "mixamorig:LeftToeBase",
               "lowerback": "mixamorig:Spine", "upperback": "mixamorig:Spine1",
               "thorax": "mixamorig:Spine2", "lowerneck": "mixamorig:Neck",
               "upperneck": "mixamorig:Neck1", "head": "mixamorig:Head",
               "lclavicle": "mixamorig:LeftShoulder", "lhumerus": "mixamorig:LeftArm",
               "lradius": "mixamorig:LeftForeArm", "lwrist": "mixamorig:LeftForeArmTwist",
               "lhand": "mixamorig:LeftHand", "lfingers": "mixamorig:LeftHandMiddle1",
               "lthumb": "mixamorig:LeftHandThumb1"},
    "biped": {"root": "Bip01 Pelvis", "lhipjoint": "Bip01 L HipBone", "lfemur": "Bip01 L Thigh",
              "ltibia": "Bip01 L Calf", "lfoot": "Bip01 L Foot", "ltoes": "Bip01 L Toe0",
              "lowerback": "Bip01 Spine", "upperback": "Bip01 Spine1",
              "thorax": "Bip01 Spine2", "lowerneck": "Bip01 Neck", "upperneck": "Bip01 Neck1",
              "head": "Bip01 Head", "lclavicle": "Bip01 L Clavicle",
              "lhumerus": "Bip01 L UpperArm", "lradius": "Bip01 L Forearm",
              "lwrist": "Bip01 L ForeTwist", "lhand": "Bip01 L Hand",
              "lfingers": "Bip01 L Finger2", "lthumb": "Bip01 L Finger0"},
    "unreal": {"root": "pelvis", "lhipjoint": "hip_bone_l", "lfemur": "thigh_l",
               "ltibia": "calf_l", "lfoot": "foot_l", "ltoes": "ball_l", "lowerback": "spine_01",
               "upperback": "spine_02", "thorax": "spine_03", "lowerneck": "neck_01",
               "upperneck": "neck_02", "head": "head", "lclavicle": "clavicle_l",
               "lhumerus": "upperarm_l", "lradius": "lowerarm_l", "lwrist": "lowerarm_twist_01_l",
               "lhand": "hand_l", "lfingers": "middle_01_l", "lthumb": "thumb_01_l"},
}


def _mirror(rename: dict[str, str]) -> dict[str, str]:
    """Complete a left-side rename with the right side."""
    out = dict(rename)
    swaps = [("Left", "Right"), (" L ", " R "), ("_l", "_r"), ("LThumb", "RThumb"),
             ("LHip", "RHip")]
    for asf, name in rename.items():
        if asf.startswith("l") and asf not in ("lowerback", "lowerneck"):
            right = name
            for a, b in swaps:
                right = right.replace(a, b)
            out["r" + asf[1:]] = right
    return out


def asf_skeleton(names: dict[str, str] | None = None) -> Skeleton:
    order = list(ASF_BONES)
    parents = [-1 if ASF_BONES[n][0] is None else order.index(ASF_BONES[n][0]) for n in order]
    offsets = [(0, 0, 0) if ASF_BONES[n][0] is None else ASF_BONES[ASF_BONES[n][0]][1]
               for n in order]
    has_child = {ASF_BONES[n][0] for n in order}
    ends = {j: ASF_BONES[n][1] for j, n in enumerate(order) if n not in has_child}
    labels = [names.get(n, n) for n in order] if names else order
    return Skeleton(names=labels, parents=parents, offsets=offsets, end_sites=ends)


def still_motion(skeleton: Skeleton, n_frames: int = 60, fps: float = 120.0) -> Motion:
    rotations = np.tile([1.0, 0, 0, 0], (n_frames, skeleton.n_joints, 1))
    root = np.tile([0.0, HIP_HEIGHT, 0.0], (n_frames, 1))
    return Motion(skeleton, fps, root, rotations, name="still")


def ballistic_motion(skeleton: Skeleton, n_frames: int = 120, fps: float = 120.0) -> Motion:
    t = np.arange(n_frames) / fps
    root = np.c_[0.3 * t, 1.0 + 2.0 * t - 0.5 * G * t ** 2, -0.2 * t]
    rotations = np.tile([1.0, 0, 0, 0], (n_frames, skeleton.n_joints, 1))
    return Motion(skeleton, fps, root, rotations, name="ballistic")


def hop_motion(skeleton: Skeleton, fps: float = 120.0, flight: float = 0.4) -> tuple[Motion, int, int]:
    """Stand 0.5 s, fly a parabola of ``flight`` seconds, stand 0.5 s; the whole
    body rigid.  Returns the motion and the first and last airborne frames."""
    rest = int(0.5 * fps)
    t = np.arange(2 * rest + int(flight * fps)) / fps - rest / fps
    height = np.where((t > 0) & (t < flight), 0.5 * G * t * (flight - t), 0.0)
    root = np.c_[np.zeros_like(t), HIP_HEIGHT + height, np.zeros_like(t)]
    rotations = np.tile([1.0, 0, 0, 0], (len(t), skeleton.n_joints, 1))
    airborne = np.flatnonzero(height > 0)
    return Motion(skeleton, fps, root, rotations, name="hop"), airborne[0], airborne[-1]


# ------------------------------------------------------------------ anthropometry

@pytest.mark.parametrize("sex", ["male", "female"])
def test_de_leva_table_accounts_for_the_whole_body(sex):
    paired = {"upper_arm", "forearm", "hand", "thigh", "shank", "foot"}
    total = sum(row[2][sex][0] * (2 if part in paired else 1)
                for part, row in DE_LEVA_1996.items())
    assert total == pytest.approx(100.0, abs=0.02)   # the published table rounds to 0.01 %
    smap = mt.segment_map(asf_skeleton(), sex=sex)
    assert smap.mass_fractions.sum() == pytest.approx(1.0, abs=2 * len(smap.segments) * EPS)
    assert smap["left_thigh"].mass_fraction == pytest.approx(
        DE_LEVA_1996["thigh"][2][sex][0] / total)


def test_asf_mapping_follows_the_bone_definitions():
    smap = mt.segment_map(asf_skeleton())
    assert smap.names == ["head", "trunk", "left_upper_arm", "right_upper_arm", "left_forearm",
                          "right_forearm", "left_hand", "right_hand", "left_thigh", "right_thigh",
                          "left_shank", "right_shank", "left_foot", "right_foot"]
    assert set(smap.sources.values()) == {"asf"}
    expected = {
        "left_thigh": ("lfemur", "ltibia"), "left_shank": ("ltibia", "lfoot"),
        "left_foot": ("lfoot", "ltoes"), "left_upper_arm": ("lhumerus", "lradius"),
        "left_forearm": ("lradius", "lhand"),   # radius start -> wrist end
        "left_hand": ("lhand", "lfingers"), "head": ("lowerneck", "head.end"),
    }
    for name, (proximal, distal) in expected.items():
        assert smap[name].proximal == BodyPoint.parse(proximal)
        assert smap[name].distal == BodyPoint.parse(distal)
    trunk = smap["trunk"]
    assert trunk.proximal == BodyPoint.parse({"lfemur": 0.5, "rfemur": 0.5})
    assert trunk.distal == BodyPoint.parse("lowerneck")
    # de Leva measures the trunk COM from CERV (44.86 %); our trunk starts at the hips.
    assert trunk.com_fraction == pytest.approx(1 - 0.4486)
    owners = dict(zip(smap.skeleton.names, smap.joint_segments))
    assert owners["lclavicle"] == owners["lhipjoint"] == "trunk"   # massless on their own
    assert owners["ltoes"] == "left_foot" and owners["lfingers"] == "left_hand"


def test_com_weights_reproduce_the_segment_coms_in_one_product():
    smap = mt.segment_map(asf_skeleton())
    weights = smap.com_weights()
    skel = smap.skeleton
    # Columns: joints, then the end sites the map uses (head top; toe tips for contact).
    ends = smap.end_site_joints()
    assert [skel.names[j] for j in ends] == ["ltoes", "rtoes", "head"]
    assert weights.shape == (14, 31 + 3)
    np.testing.assert_allclose(weights.sum(axis=1), 1.0)
    rest = skel.rest_positions()
    points = np.vstack([rest, [rest[j] + skel.end_sites[j] for j in ends]])
    thigh = smap["left_thigh"]
    expected = rest[2] + thigh.com_fraction * (rest[3] - rest[2])
    np.testing.assert_allclose((weights @ points)[smap.names.index("left_thigh")], expected)


@pytest.mark.parametrize("rig", sorted(RENAMES))
def test_rig_names_map_like_the_asf_skeleton(rig):
    rename = _mirror(RENAMES[rig])
    reference = ballistic_motion(asf_skeleton())
    renamed = reference.copy(skeleton=asf_skeleton(rename))
    smap = mt.segment_map(renamed.skeleton)
    assert "topology" not in smap.sources.values(), smap.summary()
    assert smap.mass_fractions.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(mt.center_of_mass(renamed).segments,
                               mt.center_of_mass(reference).segments,
                               rtol=0, atol=2 * position_tolerance(reference))


def test_unknown_names_fall_back_to_the_topology():
    names = {n: f"bone{k:02d}" for k, n in enumerate(ASF_BONES)}
    smap = mt.segment_map(asf_skeleton(names))
    by_asf = {v: k for k, v in names.items()}
    assert "topology" in smap.sources.values()
    landmarks = {
        "left_thigh": ("lfemur", "ltibia"), "right_thigh": ("rfemur", "rtibia"),
        "left_shank": ("ltibia", "lfoot"), "left_foot": ("lfoot", "ltoes"),
        "left_upper_arm": ("lhumerus", "lradius"), "right_upper_arm": ("rhumerus", "rradius"),
    }
    for segment, (proximal, distal) in landmarks.items():
        assert by_asf[smap[segment].proximal.terms[0][0]] == proximal
        assert by_asf[smap[segment].distal.terms[0][0]] == distal
    assert by_asf[smap["head"].proximal.terms[0][0]] == "lowerneck"
    assert smap["head"].distal == BodyPoint.parse(names["head"] + ".end")
    assert any("guessed" in note for note in smap.notes)
    # The body COM agrees with the named map within a centimetre (the wrist may differ).
    still = still_motion(asf_skeleton(names), 2)
    named = still_motion(asf_skeleton(), 2)
    np.testing.assert_allclose(mt.center_of_mass(still).body, mt.center_of_mass(named).body,
                               atol=0.01)


def test_topology_tells_left_from_right_by_the_feet():
    # Turn the body round (left at -X, facing -Z): the toes still point forward.
    names = {n: f"bone{k:02d}" for k, n in enumerate(ASF_BONES)}
    skel = asf_skeleton(names)
    mirrored = Skeleton(skel.names, skel.parents, skel.offsets * [-1, 1, -1],
                        end_sites={j: v * [-1, 1, -1] for j, v in skel.end_sites.items()})
    smap = mt.segment_map(mirrored)
    assert smap["left_thigh"].proximal == BodyPoint.parse(names["lfemur"])


def test_override_from_dict_and_json(tmp_path):
    skel = asf_skeleton()
    smap = mt.segment_map(skel, override={"landmarks": {"left_wrist": "lwrist"}})
    assert smap["left_forearm"].distal == BodyPoint.parse("lwrist")
    assert smap.sources["left_wrist"] == "override"
    path = tmp_path / "rig.json"
    path.write_text(json.dumps({"segments": {"head": {"mass_fraction": 0.2}}}))
    heavy_head = mt.segment_map(skel, override=path)
    assert heavy_head.mass_fractions.sum() == pytest.approx(1.0)
    assert heavy_head["head"].mass_fraction == pytest.approx(0.2 / (1 - 0.0694 + 0.2))
    # A map written as an override reads back to the same segments.
    again = mt.segment_map(skel, override=json.loads(json.dumps(heavy_head.to_json())))
    assert again.segments == heavy_head.segments


@pytest.mark.parametrize("override, message", [
    ({"landmarks": {"left_kneecap": "ltibia"}}, "unknown landmark 'left_kneecap'"),
    ({"landmarks": {"left_knee": "no_such_joint"}}, "'no_such_joint' is neither a joint"),
    ({"segments": {"tail": {"mass_fraction": 0.1}}}, "unknown segment 'tail'"),
    ({"landmarks": {"neck": {"lowerneck": 0.5, "thorax": 0.2}}}, "weights must sum to 1"),
    ({"joints": {}}, "keys 'landmarks' and/or 'segments'"),
])
def test_bad_overrides_say_what_is_wrong(override, message):
    with pytest.raises(MotionTensorError, match=message):
        mt.segment_map(asf_skeleton(), override=override)


def test_bad_override_file_names_the_file(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{"landmarks": {"neck": }')
    with pytest.raises(MotionTensorError, match=r"broken\.json:1: segment override is not JSON"):
        mt.segment_map(asf_skeleton(), override=path)


def test_missing_essential_segments_are_listed():
    # A legs-and-trunk skeleton: no arms.
    keep = [n for n in ASF_BONES if not n[1:].startswith(("clavicle", "humerus", "radius",
                                                          "wrist", "hand", "fingers", "thumb"))]
    order = list(ASF_BONES)
    skel = asf_skeleton()
    index = [order.index(n) for n in keep]
    parents = [-1] + [index.index(skel.parents[j]) for j in index[1:]]
    ends = {index.index(j): v for j, v in skel.end_sites.items() if j in index}
    armless = Skeleton(keep, parents, skel.offsets[index], end_sites=ends)
    with pytest.raises(MotionTensorError) as err:
        mt.segment_map(armless)
    for segment in ("left_upper_arm", "right_upper_arm", "left_forearm", "right_forearm"):
        assert segment in str(err.value)


def test_missing_feet_go_to_the_shanks():
    # Legs ending in bare ankles (no toes, no end sites): the feet's mass joins the shanks.
    order = list(ASF_BONES)
    keep = [n for n in order if n not in ("ltoes", "rtoes")]
    skel = asf_skeleton()
    index = [order.index(n) for n in keep]
    parents = [-1] + [index.index(skel.parents[j]) for j in index[1:]]
    ends = {index.index(j): v for j, v in skel.end_sites.items() if j in index}
    names = {n: n.replace("lfoot", "LeftAnkle").replace("rfoot", "RightAnkle") for n in keep}
    footless = Skeleton([names[n] for n in keep], parents, skel.offsets[index], end_sites=ends)
    smap = mt.segment_map(footless)
    assert "left_foot" in smap.missing and "left_foot" not in smap
    assert smap["left_shank"].mass_fraction == pytest.approx(0.0433 + 0.0137)
    assert any("left_foot not found" in note for note in smap.notes)
    assert smap.foot_points[0] == (smap["left_shank"].distal,)


# ----------------------------------------------------------------------- landmarks

@pytest.mark.parametrize("name, expected", [
    ("mixamorig:LeftUpLeg", ("left", "upleg")), ("Bip01 R Calf", ("right", "calf")),
    ("thigh_l", ("left", "thigh")), ("CC_Base_L_Thigh", ("left", "thigh")),
    ("LeftHandMiddle1", ("left", "handmiddle1")),
    # ASF: the side letter glued to one word, a body-part word or one starting with a limb word
    ("lfemur", ("left", "femur")), ("rclavicle", ("right", "clavicle")),
    ("lhipjoint", ("left", "hipjoint")), ("rfingers", ("right", "fingers")),
    ("lowerback", (None, "lowerback")), ("Spine1", (None, "spine1")), ("root", (None, "root")),
    ("radius", (None, "radius")), ("leg", (None, "leg")),
])
def test_joint_names_give_their_side_and_body_part(name, expected):
    assert side_and_part(name) == expected


@pytest.mark.parametrize("rig", sorted(RENAMES))
def test_every_rig_has_the_asf_skeletons_landmark_joints(rig):
    reference = find_landmarks(asf_skeleton())
    assert set(reference.points) == set(LANDMARK_NAMES)
    assert set(reference.sources.values()) == {"asf"}
    renamed = find_landmarks(asf_skeleton(_mirror(RENAMES[rig])))
    assert renamed.joints() == reference.joints()
    assert set(renamed.points) == set(LANDMARK_NAMES)


def test_landmarks_of_unknown_names_come_from_the_topology_and_overrides():
    names = {n: f"bone{k:02d}" for k, n in enumerate(ASF_BONES)}
    skel = asf_skeleton(names)
    index = {n: k for k, n in enumerate(ASF_BONES)}
    found = find_landmarks(still_motion(skel, 2))             # a motion's first frame as the pose
    joints = found.joints()
    for landmark, asf in (("left_hip", "lfemur"), ("right_knee", "rtibia"), ("left_ankle", "lfoot"),
                          ("right_shoulder", "rhumerus"), ("left_elbow", "lradius"),
                          ("neck", "lowerneck")):
        assert joints[landmark] == index[asf], landmark
        assert found.sources[landmark] == "topology"
    assert found.points["head_top"] == BodyPoint.parse(names["head"] + ".end")
    assert "head_top" not in joints and found.notes
    fixed = find_landmarks(skel, {"left_wrist": names["lwrist"]})
    assert fixed.joints()["left_wrist"] == index["lwrist"]
    assert fixed.sources["left_wrist"] == "override"
    with pytest.raises(MotionTensorError, match="unknown landmark 'spine'"):
        find_landmarks(skel, {"spine": names["thorax"]})


# ----------------------------------------------------------------------- features

def test_ballistic_flight_falls_at_minus_g_to_the_last_frame():
    motion = ballistic_motion(asf_skeleton())
    acc = mt.com_acceleration(motion)
    np.testing.assert_allclose(acc, np.tile([0.0, -G, 0.0], (motion.n_frames, 1)),
                               rtol=0, atol=derivative_tolerance(motion, 2))
    com = mt.center_of_mass(motion)
    assert com.body.shape == (120, 3) and com.segments.shape == (120, 14, 3)
    velocity = mt.physics.com_velocity(motion)
    t = np.arange(motion.n_frames) / motion.fps
    np.testing.assert_allclose(velocity, np.c_[np.full_like(t, 0.3), 2.0 - G * t,
                                               np.full_like(t, -0.2)],
                               rtol=0, atol=derivative_tolerance(motion, 1))


def test_window_is_in_seconds_whatever_the_frame_rate():
    for fps in (24.0, 60.0, 120.0):
        motion = ballistic_motion(asf_skeleton(), n_frames=int(fps), fps=fps)
        np.testing.assert_allclose(mt.com_acceleration(motion)[:, 1], -G,
                                   rtol=0, atol=derivative_tolerance(motion, 2))
    t = np.arange(240) / 120.0
    wave = np.sin(2 * np.pi * 2.0 * t)   # 2 Hz: a 0.1 s window barely damps it
    speed = smooth_derivative(wave, 120.0, 1)
    np.testing.assert_allclose(speed[20:-20], 4 * np.pi * np.cos(4 * np.pi * t[20:-20]),
                               rtol=0, atol=0.05 * 4 * np.pi)


def test_short_clips_still_differentiate():
    skel = asf_skeleton()
    for n_frames in (1, 2, 3, 5):
        acc = mt.com_acceleration(ballistic_motion(skel, n_frames))
        assert acc.shape == (n_frames, 3) and np.all(np.isfinite(acc))
    short = ballistic_motion(skel, 5)
    np.testing.assert_allclose(mt.com_acceleration(short)[:, 1], -G,
                               rtol=0, atol=derivative_tolerance(short, 2))


def test_standing_still_has_no_acceleration_and_no_momentum():
    motion = still_motion(asf_skeleton())
    np.testing.assert_allclose(mt.com_acceleration(motion), 0.0,
                               rtol=0, atol=derivative_tolerance(motion, 2))
    features = mt.motion_features(motion, ["com_acc", "L:body"] + list(FEATURE_PRESETS["full"]))
    np.testing.assert_allclose(features[:, :3], 0.0, rtol=0, atol=derivative_tolerance(motion, 2))
    np.testing.assert_allclose(features[:, 3:], 0.0, rtol=0, atol=momentum_tolerance(motion))


def test_standing_com_sits_at_de_leva_height():
    motion = still_motion(asf_skeleton(), 1)
    positions = motion.positions()[0]
    low, high = positions[:, 1].min(), positions[:, 1].max()
    ratio = (mt.center_of_mass(motion).body[0, 1] - low) / (high - low)
    assert 0.55 < ratio < 0.65


def test_segment_momentum_is_the_papers_formula_under_translation():
    skel = asf_skeleton()
    motion = ballistic_motion(skel)
    momenta = mt.segment_angular_momenta(motion, body_mass=80.0)
    smap = mt.segment_map(skel)
    com = mt.center_of_mass(motion).segments
    rest = skel.rest_positions()
    for s, segment in enumerate(smap.segments):
        proximal = smap.point_weights([segment.proximal])[0, :skel.n_joints] @ rest
        lever = com[:, s] - (proximal + motion.root_translation)
        velocity = mt.physics.com_velocity(motion)   # every point moves with the root
        expected = 80.0 * segment.mass_fraction * np.cross(lever, velocity)
        np.testing.assert_allclose(momenta[segment.name], expected, rtol=0,
                                   atol=2 * momentum_tolerance(motion, 80.0 * segment.mass_fraction))
    doubled = mt.segment_angular_momenta(motion, body_mass=160.0)
    np.testing.assert_allclose(doubled["left_foot"], 2 * momenta["left_foot"])


def test_rigid_spin_has_the_point_mass_angular_momentum():
    skel = asf_skeleton()
    fps, omega = 120.0, 2.0   # rad/s about the vertical axis through the root
    t = np.arange(120) / fps
    spin = euler_to_quat(np.c_[np.zeros_like(t), omega * t, np.zeros_like(t)], "xyz")
    rotations = np.tile([1.0, 0, 0, 0], (len(t), skel.n_joints, 1))
    rotations[:, 0] = spin
    motion = Motion(skel, fps, np.tile([0, HIP_HEIGHT, 0], (len(t), 1)), rotations)
    momentum = mt.whole_body_angular_momentum(motion, body_mass=75.0)
    com = mt.center_of_mass(motion)
    masses = 75.0 * mt.segment_map(skel).mass_fractions
    r = com.segments - com.body[:, None]
    # Point masses spinning at w about y: L = sum m r x (w x r) = w sum m (|r|^2 e_y - r_y r).
    axis = np.array([0.0, 1.0, 0.0])
    expected = omega * np.einsum("s,fsc->fc", masses,
                                 (r ** 2).sum(-1, keepdims=True) * axis - r[..., 1:2] * r)
    inner = slice(10, -10)
    np.testing.assert_allclose(momentum[inner], expected[inner], rtol=0,
                               atol=2e-3 * np.abs(expected).max())
    assert expected[:, 1].min() > 1.0   # kg m^2/s: arms out, the spin is not negligible


def test_features_turn_with_the_body_unless_in_its_facing_frame():
    # Turning the whole clip about the vertical axis turns every world-frame feature vector
    # with it, and leaves the features in the clip's facing frame as they are.
    skel = asf_skeleton()
    motion = ballistic_motion(skel)
    rng = np.random.default_rng(3)
    rotations = motion.rotations.copy()
    rotations[:, 1:] = euler_to_quat(rng.normal(0, 0.3, (skel.n_joints - 1, 3)), "xyz")
    wiggle = np.sin(np.arange(motion.n_frames) / 7.0)[:, None]
    rotations[:, 5] = euler_to_quat(np.c_[wiggle, 0 * wiggle, 0.5 * wiggle], "xyz")
    motion = motion.copy(rotations=rotations)
    turn = euler_to_quat(np.array([0.0, 0.7, 0.0]), "xyz")
    turned = motion.copy(root_translation=mt.rotations.quat_apply(turn, motion.root_translation),
                         rotations=rotations.copy())
    turned.rotations[:, 0] = mt.rotations.quat_multiply(turn, rotations[:, 0])
    spec = ["com_acc", "L:left_foot", "L:body"]
    before = mt.motion_features(motion, spec, frame="world").reshape(-1, 3, 3)
    after = mt.motion_features(turned, spec, frame="world").reshape(-1, 3, 3)
    # both clips' rounding, per feature (acceleration, two momenta), and the turn's own few eps
    bound = np.array([[derivative_tolerance(clip, 2), momentum_tolerance(clip),
                       momentum_tolerance(clip)] for clip in (motion, turned)]).sum(axis=0)
    bound = bound + 8 * EPS * np.abs(before).max(axis=(0, 2))
    assert np.all(np.abs(after - mt.rotations.quat_apply(turn, before)) <= bound[:, None])
    facing = mt.motion_features(motion, spec).reshape(-1, 3, 3)     # facing is the default
    turned_facing = mt.motion_features(turned, spec).reshape(-1, 3, 3)
    assert np.all(np.abs(turned_facing - facing) <= 2 * bound[:, None])
    with pytest.raises(MotionTensorError, match="frame must be"):
        mt.motion_features(motion, spec, frame="root")
    assert np.abs(before[:, 1]).max() > 0.01   # the foot really moves


@pytest.mark.parametrize("animated_offsets", [False, True])
def test_head_com_lies_between_neck_and_head_end_site(animated_offsets):
    skel = asf_skeleton()
    motion = ballistic_motion(skel, 10)
    rotations = motion.rotations.copy()
    rotations[:, skel.index("head")] = euler_to_quat(np.array([0.6, 0.2, -0.4]), "xyz")
    rotations[:, skel.index("upperneck")] = euler_to_quat(np.array([-0.3, 0.5, 0.1]), "xyz")
    offsets = None
    if animated_offsets:   # BVH files may translate any joint per frame
        offsets = skel.offsets * (1 + 0.1 * np.arange(10))[:, None, None]
    motion = motion.copy(rotations=rotations, offsets=offsets)
    head = mt.segment_map(skel)["head"]
    top = motion.end_site_positions()[skel.index("head")]
    neck = motion.positions()[:, skel.index("lowerneck")]
    expected = neck + head.com_fraction * (top - neck)
    com = mt.center_of_mass(motion)
    np.testing.assert_allclose(com.segments[:, com.names.index("head")], expected,
                               rtol=0, atol=2 * position_tolerance(motion))


def test_z_up_skeletons_fall_along_z():
    # The same body with Z up (Y-up coordinates (x, y, z) -> (x, -z, y)).
    skel = asf_skeleton()
    to_z = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=float)
    z_up = Skeleton(skel.names, skel.parents, skel.offsets @ to_z.T, up_axis="z",
                    end_sites={j: to_z @ v for j, v in skel.end_sites.items()})
    motion = ballistic_motion(skel)
    motion = Motion(z_up, motion.fps, motion.root_translation @ to_z.T, motion.rotations)
    np.testing.assert_allclose(mt.com_acceleration(motion), np.tile([0, 0, -G], (120, 1)),
                               rtol=0, atol=derivative_tolerance(motion, 2))
    hop, first, last = hop_motion(skel)
    hop = Motion(z_up, hop.fps, hop.root_translation @ to_z.T, hop.rotations)
    [(start, stop)] = mt.flight_phases(hop)
    assert first <= start and stop - 1 <= last
    assert mt.segment_map(z_up)["left_thigh"].proximal == BodyPoint.parse("lfemur")


def test_flight_phase_of_a_hop():
    motion, first, last = hop_motion(asf_skeleton())
    phases = mt.flight_phases(motion)
    assert len(phases) == 1
    start, stop = phases[0]
    # Feet must be 3 cm up: the phase lies inside the airborne frames, losing only the
    # first and last few (0.4 s flight, 3 cm of 20 cm peak height).
    assert first <= start <= first + 6 and last - 6 <= stop - 1 <= last
    assert mt.flight_phases(still_motion(asf_skeleton())) == []


def test_lifting_is_no_flight():
    # Feet off the ground at constant speed (carried): no free fall.
    skel = asf_skeleton()
    t = np.arange(180) / 120.0
    height = np.clip(t - 0.5, 0.0, None) * 0.5
    root = np.c_[np.zeros_like(t), HIP_HEIGHT + height, np.zeros_like(t)]
    motion = Motion(skel, 120.0, root, np.tile([1.0, 0, 0, 0], (len(t), skel.n_joints, 1)))
    assert mt.flight_phases(motion) == []
    heights = foot_heights(motion)
    assert heights.shape == (2, 180) and heights[:, -1].min() > 0.2


def test_motion_features_presets_and_columns():
    motion = ballistic_motion(asf_skeleton())
    for preset, width in (("walking", 9), ("grabbing", 6), ("cartwheel", 15), ("full", 39)):
        assert mt.motion_features(motion, preset).shape == (120, width)
        assert len(feature_labels(preset)) == width
    features = mt.motion_features(motion, ["com_acc", "L:right_hand", "L:body"], frame="world")
    np.testing.assert_allclose(features[:, :3], mt.com_acceleration(motion))
    np.testing.assert_allclose(features[:, 3:6],
                               mt.segment_angular_momenta(motion)["right_hand"])
    np.testing.assert_allclose(features[:, 6:], mt.whole_body_angular_momentum(motion))
    assert feature_labels(["com_acc", "L:body"])[3] == "L:body.x"
    assert features.flags.c_contiguous


@pytest.mark.parametrize("spec, message", [
    ("dancing", "unknown feature preset 'dancing'"),
    (["com_acc", "L:tail"], r"unknown features \['L:tail'\]"),
    ([], "the feature list is empty"),
])
def test_bad_feature_specs_say_what_exists(spec, message):
    with pytest.raises(MotionTensorError, match=message):
        mt.motion_features(still_motion(asf_skeleton()), spec)


def test_bad_parameters_are_rejected():
    motion = still_motion(asf_skeleton())
    with pytest.raises(MotionTensorError, match="body mass must be positive"):
        mt.segment_angular_momenta(motion, body_mass=0.0)
    with pytest.raises(MotionTensorError, match="sex must be 'male' or 'female'"):
        mt.segment_map(motion.skeleton, sex="other")
    with pytest.raises(MotionTensorError, match="window and fps must be positive"):
        mt.com_acceleration(motion, window=0.0)


# ---------------------------------------------------------------------- real data

@pytest.fixture(scope="module")
def hdm05_clips(mocap_dir, manifest):
    return [mt.load(mocap_dir / row["path"]) for row in manifest
            if row["path"].startswith("hdm05/") and row["path"].endswith(".amc")]


def _trimmed_flight_mean(motion: Motion) -> float:
    """Mean vertical COM acceleration while both feet are clearly (5 cm) off the
    ground, leaving out half a differentiator window at each end."""
    heights = foot_heights(motion)
    ground = np.percentile(heights.min(axis=0), 5)
    off = np.all(heights > ground + 0.05, axis=0)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], off.astype(int), [0]])))
    start, stop = max(zip(edges[::2], edges[1::2]), key=lambda r: r[1] - r[0])
    trim = int(round(mt.physics.DEFAULT_WINDOW * motion.fps)) // 2
    assert stop - start > 2 * trim + 10, f"{motion.name}: flight of {stop - start} frames"
    return float(mt.com_acceleration(motion)[start + trim:stop - trim, 1].mean())


def test_hops_fall_at_g_in_flight(mocap_dir, manifest):
    paths = [mocap_dir / row["path"] for row in manifest if row["class"] == "hopBothLegs1hops"]
    assert len(paths) == 15
    means = {p.name: _trimmed_flight_mean(mt.load(p)) for p in paths}
    means["02_04"] = _trimmed_flight_mean(mt.load(mocap_dir / "cmu_asfamc/02/02_04.amc"))
    off = {name: round(m, 2) for name, m in means.items() if abs(m + 9.81) > 1.0}
    assert not off, f"flight COM acceleration away from -9.81 m/s²: {off}"


def test_flight_phases_find_each_hop_and_no_walking_flight(mocap_dir, manifest):
    for row in manifest:
        if row["class"] == "hopBothLegs1hops":
            motion = mt.load(mocap_dir / row["path"])
            phases = mt.flight_phases(motion)
            assert len(phases) == 1, (motion.name, phases)
            assert 0.25 < (phases[0][1] - phases[0][0]) / motion.fps < 0.6, (motion.name, phases)
    jump = mt.flight_phases(mt.load(mocap_dir / "cmu_asfamc/02/02_04.amc"))
    assert len(jump) == 1, jump
    for walk in ("02/02_01.amc", "02/02_02.amc", "03/03_01.amc", "03/03_02.amc"):
        assert mt.flight_phases(mt.load(mocap_dir / "cmu_asfamc" / walk)) == [], walk


def test_clips_starting_still_start_without_acceleration(mocap_dir, manifest, hdm05_clips):
    cmu = [mt.load(mocap_dir / row["path"]) for row in manifest
           if row["path"].startswith("cmu_asfamc/") and row["path"].endswith(".amc")]
    checked = {}
    for motion in hdm05_clips + cmu:
        body = mt.center_of_mass(motion).body
        moved = np.linalg.norm(body - body[0], axis=1) > 0.005
        still = int(np.argmax(moved)) if moved.any() else motion.n_frames
        if still < 0.25 * motion.fps:
            continue   # not standing still: the COM leaves a 5 mm ball within 0.25 s
        # Up to half a window before the COM starts moving, the estimate sees only rest.
        inside = still - int(round(mt.physics.DEFAULT_WINDOW * motion.fps)) // 2
        checked[motion.name] = np.linalg.norm(mt.com_acceleration(motion)[:inside], axis=1).max()
    assert len(checked) >= 5, checked
    loud = {name: round(a, 2) for name, a in checked.items() if a > 1.0}
    assert not loud, f"|COM acceleration| at rest above 1 m/s²: {loud}"


def test_first_frame_com_height_is_anthropometric(hdm05_clips):
    assert len(hdm05_clips) >= 100
    ratios = {}
    for motion in hdm05_clips:
        first = motion[:1]
        positions = first.positions()[0][:, 1]
        body = mt.center_of_mass(first).body[0, 1]
        ratios[motion.name] = (body - positions.min()) / np.ptp(positions)
    outside = {name: round(r, 3) for name, r in ratios.items() if not 0.52 <= r <= 0.68}
    assert not outside, outside


def turned_clip(motion: Motion, degrees: float, shift) -> Motion:
    """The clip turned about the up axis through the origin and shifted in the ground plane."""
    turn = up_rotation(np.radians(degrees), motion.skeleton.up_axis)
    rotations = motion.rotations.copy()
    rotations[:, 0] = mt.rotations.quat_multiply(turn, rotations[:, 0])
    return motion.copy(root_translation=mt.rotations.quat_apply(turn, motion.root_translation)
                       + shift, rotations=rotations)


@pytest.mark.parametrize("clip", ["grabHighR/HDM_dg_grabHighR_013_120.amc",
                                  "jogLeftCircle4StepsRstart/HDM_bd_jogLeftCircle4StepsRstart_001_120.amc"])
def test_features_of_real_clips_do_not_depend_on_heading_or_place(mocap_dir, clip):
    motion = mt.load(mocap_dir / "hdm05" / "cut_amc" / clip)
    features = mt.motion_features(motion)      # the default frame is the clip's facing
    scale = np.abs(features).max()
    for degrees in (90.0, 200.0):
        moved = turned_clip(motion, degrees, [2.5, 0.0, -4.0])
        difference = np.abs(mt.motion_features(moved) - features).max()
        bound = max(momentum_tolerance(clip_) for clip_ in (motion, moved))
        assert difference <= min(1e-9 * scale, bound), (degrees, difference)
        world = mt.motion_features(moved, frame="world") - mt.motion_features(motion, frame="world")
        assert np.abs(world).max() > 0.1 * scale          # the world-frame features did turn


def test_segment_map_covers_every_skeleton(mocap_dir, manifest):
    skeletons = {}
    for row in manifest:
        path = mocap_dir / row["path"]
        if row["path"].endswith(".asf"):
            skeletons[row["path"]] = mt.read_asf(path)
        elif row["path"].endswith(".bvh"):
            skeletons[row["path"]] = mt.load(path)
    assert sum(p.endswith(".asf") for p in skeletons) == 7   # 5 HDM05 actors, CMU 02 and 03
    assert sum(p.endswith(".bvh") for p in skeletons) >= 10
    for path, source in skeletons.items():
        smap = mt.segment_map(source)
        assert smap.mass_fractions.sum() == pytest.approx(1.0), path
        assert len(smap.segments) == 14 or smap.notes, (path, smap.summary())
        unexplained = [s for s in smap.missing if not any(s in n for n in smap.notes)]
        assert not unexplained, (path, smap.summary())
        if path.endswith(".asf"):
            assert set(smap.sources.values()) == {"asf"}, path


def _named_side(joint: str) -> str | None:
    """'left' or 'right' when a BVH joint name says so (``LeftUpLeg``, ``CC_Base_L_Thigh``)."""
    lowered = joint.split(":")[-1].removesuffix(".end").lower()
    for side in ("left", "right"):
        if side in lowered or re.search(rf"(^|_|\s){side[0]}(_|\s)", lowered):
            return side
    return None


def test_real_bvh_rigs_map_limbs_to_their_sides_and_com_to_de_leva_height(mocap_dir, manifest):
    """Each limb segment of every real BVH rig starts at a joint named for its side, and the
    first frame's body COM sits where it does on the HDM05 skeletons."""
    ratios, wrong_side = {}, []
    for row in manifest:
        if row["format"] != "BVH":
            continue
        motion = mt.load(mocap_dir / row["path"])
        smap = mt.segment_map(motion)
        for segment in smap.segments:
            side = segment.name.split("_")[0]
            if side in ("left", "right"):
                joint = segment.proximal.terms[0][0]
                if _named_side(joint) != side:
                    wrong_side.append((row["path"], segment.name, joint))
        first = motion[:1]
        heights = first.positions()[0][:, 1]
        body = mt.center_of_mass(first, segments=smap).body[0, 1]
        ratios[row["path"]] = (body - heights.min()) / np.ptp(heights)
    assert len(ratios) == 10
    assert wrong_side == []
    outside = {path: round(r, 3) for path, r in ratios.items() if not 0.52 <= r <= 0.68}
    assert not outside, outside


def test_feature_presets_follow_the_motion_class():
    from motion_tensor.physics.features import class_feature_preset, feature_preset_for
    expected = {"walkRightCircle4StepsRstart": "walking", "jogLeftCircle4StepsRstart": "walking",
                "sneak2StepsLstart": "walking", "hopBothLegs1hops": "walking", "kickRSide1Reps": "walking",
                "grabHighR": "grabbing", "depositFloorR": "grabbing", "grabMiddleL": "grabbing_left",
                "depositLowL": "grabbing_left", "cartwheelLHandStart1Reps": "cartwheel",
                "squat1Reps": "full", "throwBasketball": "full", "grab": "full"}
    assert {name: class_feature_preset(name) for name in expected} == expected
    motion = ballistic_motion(asf_skeleton())
    grab, deposit, squat = (motion.copy(labels={"style": s}) for s in ("grabHighR", "depositFloorR",
                                                                        "squat1Reps"))
    assert feature_preset_for([grab, deposit]) == "grabbing"
    assert feature_preset_for([grab, squat]) == "full"          # classes that disagree
    assert feature_preset_for([motion.copy(labels={"class": "hopLLeg1hops"}, name="x")]) == "walking"
    assert mt.motion_features(grab, "grabbing_left").shape == (motion.n_frames, 6)
    # every preset of the paper's classes starts with the COM acceleration, as the paper's do
    assert {p: FEATURE_PRESETS[p][0] for p in PAPER_PRESETS} == dict.fromkeys(PAPER_PRESETS, "com_acc")


def test_paper_presets_warp_on_raw_vectors_and_others_unit_scaled():
    # the paper's cosine of the raw vectors for its class presets; equal weights per 3-vector else
    assert {p: feature_group_size(p) for p in PAPER_PRESETS} == dict.fromkeys(PAPER_PRESETS)
    assert set(PAPER_PRESETS) == set(FEATURE_PRESETS) - {"full"}
    assert feature_group_size("full") == 3
    assert feature_group_size(["com_acc", "L:right_hand"]) == 3


def test_the_hips_axis_from_their_chains_is_the_whole_bodys_bit_for_bit(mocap_dir, hdm05_clips):
    # facing only runs the kinematics of the hips' chains (issue 21's build time); each point is
    # the same operations on the same values as in the whole body's pass.
    from motion_tensor.physics.facing import _hip_axes
    from motion_tensor.physics.landmarks import find_landmarks
    clips = hdm05_clips[::12] + [mt.load(mocap_dir / "bvh_fixtures/bvh-toolbox/walk01.bvh")]
    for motion in clips + [clip[7] for clip in clips]:
        points = find_landmarks(motion.skeleton).points
        left, right = (motion.skeleton.index(points[side].terms[0][0]) for side in ("left_hip", "right_hip"))
        whole = motion.positions()
        assert np.array_equal(_hip_axes(motion, None), whole[:, left] - whole[:, right]), motion.name


def test_the_hips_chains_take_end_sites_and_animated_offsets():
    from motion_tensor.physics.facing import _hip_axes
    from motion_tensor.physics.landmarks import BodyPoint
    skel = Skeleton(["Hips", "Spine", "LeftUpLeg", "LeftLeg", "RightUpLeg"], [-1, 0, 0, 2, 0],
                    [[0, 1, 0], [0, 0.2, 0], [0.1, 0, 0], [0, -0.4, 0], [-0.1, 0, 0]],
                    end_sites={3: [0, -0.4, 0.1]})
    rng = np.random.default_rng(5)
    motion = Motion(skel, 30, rng.normal(size=(6, 3)), rng.normal(size=(6, 5, 4)),
                    offsets=rng.normal(size=(6, 5, 3)))
    hips = (BodyPoint((("LeftLeg.end", 0.5), ("LeftUpLeg", 0.5))), BodyPoint((("RightUpLeg", 1.0),)))
    whole = motion.positions(end_sites=[3])
    assert np.array_equal(_hip_axes(motion, hips), 0.5 * whole[:, 5] + 0.5 * whole[:, 2] - whole[:, 4])
    with pytest.raises(MotionTensorError, match="without an end site.*RightUpLeg"):
        _hip_axes(motion, (hips[0], BodyPoint((("RightUpLeg.end", 1.0),))))
