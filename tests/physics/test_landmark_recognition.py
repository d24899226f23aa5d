"""Landmark recognition on a rig shaped like Rigify's human metarig: a spine without neck or head
names, and a face rig whose mirror-image chains have more bones than the legs."""

from motion_tensor.physics.landmarks import find_landmarks
from motion_tensor.skeleton import Skeleton


def metarig_like(face_chain: int = 8) -> Skeleton:
    """The metarig's layout, Z up, metres: spine.000-.006 (neck .004, head .006), legs, arms with three
    fingers, a face rig under the head with two mirror-image chains of ``face_chain`` 1 cm bones."""
    names, parents, offsets = [], [], []

    def add(name, parent, offset):
        names.append(name)
        parents.append(names.index(parent) if parent else -1)
        offsets.append(offset)

    add("spine", None, (0.0, 0.05, 1.0))
    for k, step in enumerate((0.1, 0.12, 0.14, 0.15, 0.05, 0.05), start=1):
        add(f"spine.{k:03d}", "spine" if k == 1 else f"spine.{k - 1:03d}", (0.0, 0.0, step))
    for side, x in (("L", 1.0), ("R", -1.0)):
        add(f"thigh.{side}", "spine", (0.1 * x, 0.0, 0.0))
        add(f"shin.{side}", f"thigh.{side}", (0.0, 0.0, -0.45))
        add(f"foot.{side}", f"shin.{side}", (0.0, 0.0, -0.45))
        add(f"toe.{side}", f"foot.{side}", (0.0, -0.12, -0.08))
        add(f"shoulder.{side}", "spine.003", (0.02 * x, -0.02, 0.12))
        add(f"upper_arm.{side}", f"shoulder.{side}", (0.16 * x, 0.02, 0.0))
        add(f"forearm.{side}", f"upper_arm.{side}", (0.28 * x, 0.0, 0.0))
        add(f"hand.{side}", f"forearm.{side}", (0.26 * x, 0.0, 0.0))
        for finger, y in (("f_index", -0.02), ("f_middle", 0.0), ("f_ring", 0.02)):
            add(f"{finger}.01.{side}", f"hand.{side}", (0.08 * x, y, 0.0))
            add(f"{finger}.02.{side}", f"{finger}.01.{side}", (0.04 * x, 0.0, 0.0))
            add(f"{finger}.03.{side}", f"{finger}.02.{side}", (0.03 * x, 0.0, 0.0))
        add(f"breast.{side}", "spine.003", (0.1 * x, -0.1, 0.0))
    add("face", "spine.006", (0.0, 0.0, 0.02))
    for side, x in (("L", 1.0), ("R", -1.0)):
        for k in range(face_chain):
            add(f"cheek.T.{side}" + (f".{k:03d}" if k else ""),
                "face" if k == 0 else f"cheek.T.{side}" + (f".{k - 1:03d}" if k > 1 else ""),
                (0.01 * x, -0.01 if k == 0 else 0.0, 0.01 if k else 0.0))
    leaves = set(range(len(names))) - set(parents)
    return Skeleton(names, parents, offsets, end_sites={j: (0.0, 0.0, 0.01) for j in leaves}, up_axis="z")


def test_the_neck_continues_the_spine_above_the_shoulders_not_into_a_face_chain():
    skeleton = metarig_like()
    # the face rig's pair of chains has more bones than a leg, as the metarig's forehead and lids do
    face_chain = [n for n in skeleton.names if n.startswith("cheek.T.L")]
    assert len(face_chain) > len([n for n in skeleton.names if n in ("thigh.L", "shin.L", "foot.L", "toe.L")])
    found = find_landmarks(skeleton)
    joints = {name: skeleton.names[j] for name, j in found.joints().items()}
    assert joints["neck"] == "spine.004" and found.sources["neck"] == "topology"
    assert joints["left_hip"] == "thigh.L" and joints["right_shoulder"] == "upper_arm.R"
    assert not found.pose_dependent


def test_without_names_the_limbs_are_the_longest_mirror_pairs_not_the_face_rigs():
    named = metarig_like()
    anonymous = Skeleton([f"j{k}" for k in range(named.n_joints)], named.parents, named.offsets,
                         end_sites=named.end_sites, up_axis="z")
    found = find_landmarks(anonymous)
    joints = {name: named.names[j] for name, j in found.joints().items()}
    assert joints["neck"] == "spine.004"
    assert {joints["left_knee"], joints["right_knee"]} == {"shin.L", "shin.R"}
    assert {joints["left_elbow"], joints["right_elbow"]} == {"forearm.L", "forearm.R"}
    # left from right came from the rest pose (the names do not say): the toes point -Y, the left is +X
    assert found.pose_dependent and joints["left_knee"] == "shin.L"
    assert all(found.sources[k] == "topology" for k in ("left_hip", "right_wrist", "neck"))
