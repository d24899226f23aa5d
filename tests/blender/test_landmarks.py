"""Landmarks on Rigify's full human metarig (face rig included): its bone names give the limbs, the
shape the neck, which must be the spine's continuation, not one of the face rig's mirror-image chains."""

import importlib

import bpy


def test_the_metarig_neck_is_the_spine_above_the_shoulders_not_a_face_chain(clean_scene, registered, bridge):
    import addon_utils
    addon_utils.enable("rigify", default_set=True)
    assert bpy.ops.object.armature_human_metarig_add() == {'FINISHED'}
    rig = bpy.context.object
    assert rig.data.bones.get("face") is not None and len(rig.data.bones["face"].children_recursive) > 50
    landmarks = importlib.import_module(registered.__name__ + ".motion_tensor.physics.landmarks")
    skeleton = bridge.armature_skeleton(rig)
    found = landmarks.find_landmarks(skeleton)
    joints = {name: skeleton.names[j] for name, j in found.joints().items()}
    assert joints["neck"] == "spine.004" and found.sources["neck"] == "topology"
    for side, letter in (("left", "L"), ("right", "R")):
        assert [joints[f"{side}_{part}"] for part in ("hip", "knee", "ankle", "shoulder", "elbow", "wrist")] \
            == [f"{bone}.{letter}" for bone in ("thigh", "shin", "foot", "upper_arm", "forearm", "hand")]
    assert not found.pose_dependent
