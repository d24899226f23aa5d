"""Retargeting: a motion on one skeleton played on another.

:func:`find_bone_map` pairs the joints of two rigs.  The joints that
:func:`~motion_tensor.physics.landmarks.find_landmarks` recognises (hips,
knees, ankles, toes, shoulders, elbows, wrists, hand ends, neck) are paired
first, so every rig the landmarks know by name (HDM05/CMU ASF, CMU BVH,
Mixamo, Rigify, Character Creator, Unreal, generic ``LeftUpLeg``) or by shape
maps alike.  Between those anchors: the body root (the common ancestor of hips
and neck), the joints along the spine, neck and clavicle chains, paired by
their position along the chain; below the wrists and ankles, fingers and toes
by finger name and number; anything else by identical side and body-part name.
Joints left without a partner are listed, not guessed.  A map is a plain
``{source joint: target joint}`` dict: edit it, save it as a JSON preset with
:func:`save_bone_map`, read it back with :func:`load_bone_map`.

:func:`retarget` transfers world-space bone orientations relative to each
rig's rest pose.  Per mapped target joint, the source joint's world rotation
is composed with a rest alignment (the rotation taking the target's rest
bone onto the source's, about the body frame both rigs share), then turned
so that the bone points exactly at the joint it aims at (its mapped
descendant): each mapped limb points the same way in the world as in the
source whatever the rest poses (T or A pose, bone rolls, axis conventions).
Joints aiming at several mapped descendants (pelvis, chest) take the best
fit of those directions.  Unmapped target joints (extra spine or twist
bones) keep their parent's world rotation, so a chain of them turns as one
with its mapped top joint.  The root follows the source's mid-hip point
scaled by the ratio of leg lengths, so feet stay on the floor.

Examples
--------
>>> import motion_tensor as mt                                                    # doctest: +SKIP
>>> clip = mt.load("HDM_bd_grabHighR_001_120.amc")                                 # doctest: +SKIP
>>> mixamo = mt.read_bvh("test_freebvh.bvh").skeleton                              # doctest: +SKIP
>>> mapping = bone_map(clip.skeleton, mixamo)                                      # doctest: +SKIP
>>> mapping["lfemur"]                                                              # doctest: +SKIP
'mixamorig:LeftUpLeg'
>>> on_mixamo = retarget(clip, mixamo, mapping)                                    # doctest: +SKIP
"""

from .bone_maps import BONE_MAP_FORMAT, BoneMap, bone_map, find_bone_map, load_bone_map, save_bone_map
from .feet import floor_on_target
from .transfer import leg_length, retarget

__all__ = ["BoneMap", "find_bone_map", "bone_map", "save_bone_map", "load_bone_map", "floor_on_target",
           "retarget", "leg_length", "BONE_MAP_FORMAT"]
