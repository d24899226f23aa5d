"""Skeleton <-> armature: one bone per joint, and the skeleton remembered on the armature.

Bones are named after their joints; heads sit at the rest joint origins, tails at the child (the
mean of the children's heads for branching joints) or at the end site.  The rest pose is the
skeleton's rest pose.  The skeleton is stored as JSON on the Armature data with its fingerprint,
which makes Action -> Motion exact and lets importers reuse one armature per distinct skeleton.
"""

from __future__ import annotations

import hashlib
import json
import weakref

import bpy
import numpy as np

from ...motion_tensor.skeleton import Skeleton
from ..names import SKELETON_ID_PROPERTY, SKELETON_PROPERTY
from .axes import to_blender_space

_QUATERNION = bpy.types.PoseBone.bl_rna.properties["rotation_mode"].enum_items["QUATERNION"].value
#: Skeleton -> its fingerprint: skeletons are values (the core never changes one in place), and a
#: slider's every move asks whether the target was built for the model's skeleton.
_fingerprints: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
#: (armature object, its data, derivation, arguments) -> (the bones' rest matrices as read, what was derived):
#: see :func:`from_rest_pose`.
_from_rest: dict = {}
#: Derivations kept at most: a slider moves over two or three armatures (the synthesis target, the rig).
_FROM_REST_KEPT = 64


def skeleton_to_json(skeleton: Skeleton) -> str:
    """The skeleton as the JSON string armatures store (:meth:`Skeleton.to_dict`)."""
    return json.dumps(skeleton.to_dict(), sort_keys=True)


def skeleton_from_json(text: str) -> Skeleton:
    """Inverse of :func:`skeleton_to_json`.

    Also reads what armatures saved before :meth:`Skeleton.to_dict` existed:
    the same fields without ``version``, metadata values JSON lacked as strings.
    """
    return Skeleton.from_dict(json.loads(text))


def skeleton_fingerprint(skeleton: Skeleton) -> str:
    """A digest of what makes two skeletons interchangeable: names, tree, offsets, channels, axes."""
    fingerprint = _fingerprints.get(skeleton)
    if fingerprint is None:
        key = json.dumps({
            "names": list(skeleton.names),
            "parents": skeleton.parents.tolist(),
            "offsets": np.round(skeleton.offsets, 6).tolist(),
            "channels": [list(c) for c in skeleton.channels],
            "end_sites": {str(k): np.round(v, 6).tolist() for k, v in sorted(skeleton.end_sites.items())},
            "up_axis": skeleton.up_axis,
            "axis_rotations": np.round(skeleton.axis_rotations, 6).tolist(),
        }, sort_keys=True)
        fingerprint = _fingerprints[skeleton] = hashlib.sha1(key.encode()).hexdigest()
    return fingerprint


def is_motion_tensor_armature(obj) -> bool:
    """Whether ``obj`` is an armature object made by :func:`create_armature`."""
    return obj is not None and obj.type == 'ARMATURE' and SKELETON_PROPERTY in obj.data


def active_clip_armature(context):
    """The active object when it is a MotionTensor armature with an Action, else None."""
    obj = context.view_layer.objects.active
    return obj if is_motion_tensor_armature(obj) and obj.animation_data and obj.animation_data.action else None


def built_for(obj, skeleton: Skeleton) -> bool:
    """Whether the armature object ``obj`` was made (by :func:`create_armature`) for a skeleton
    interchangeable with ``skeleton``."""
    return obj is not None and obj.data.get(SKELETON_ID_PROPERTY) == skeleton_fingerprint(skeleton)


def find_armature(skeleton: Skeleton, objects=None):
    """An existing armature object built for an interchangeable skeleton, or ``None``."""
    return next((obj for obj in (bpy.data.objects if objects is None else objects)
                 if is_motion_tensor_armature(obj) and built_for(obj, skeleton)), None)


def skeleton_of(obj) -> Skeleton:
    """The skeleton an armature object made by :func:`create_armature` was built from."""
    if not is_motion_tensor_armature(obj):
        raise ValueError(f"object {getattr(obj, 'name', obj)!r} is not an armature made by "
                         "MotionTensor (it has no stored skeleton)")
    return skeleton_from_json(obj.data[SKELETON_PROPERTY])


def bone_matrices(bones, attribute: str = "matrix_local") -> np.ndarray:
    """``(B, 4, 4)`` matrices of every bone of ``bones`` (an armature's bones or pose bones, in their
    order) read in one ``foreach_get``: ``matrix_local`` (rest, armature space), or a pose bone's
    ``matrix`` or ``matrix_basis``."""
    flat = np.empty(len(bones) * 16, dtype=np.float32)
    bones.foreach_get(attribute, flat)
    return flat.reshape(-1, 4, 4).transpose(0, 2, 1).astype(float)  # foreach_get is column-major


def from_rest_pose(obj, derive, *args):
    """``derive(obj, *args)``, something worked out from the armature's rest pose (its bones' rest
    matrices, names, tree), kept while the rest matrices stand: the rest pose does not change while the
    sliders move, so each move reads one array of them (one ``foreach_get``) and derives nothing again.
    ``args`` are hashable (skeletons by identity: the core never changes one in place)."""
    bones = obj.data.bones
    rest = np.empty(16 * len(bones), dtype=np.float32)
    bones.foreach_get("matrix_local", rest)
    key = (obj.name, obj.data.as_pointer(), derive, args)
    kept = _from_rest.get(key)
    if kept is None or kept[0] != rest.tobytes():
        if len(_from_rest) >= _FROM_REST_KEPT:
            _from_rest.clear()
        kept = _from_rest[key] = (rest.tobytes(), derive(obj, *args))
    return kept[1]


def _bone_tails(skeleton: Skeleton, heads: np.ndarray) -> np.ndarray:
    """Tails: the child's head, the children's mean, the end site, or a stub along the parent."""
    n_joints = skeleton.n_joints
    parents = skeleton.parents
    has_parent = parents >= 0
    child_sums = np.zeros_like(heads)
    np.add.at(child_sums, parents[has_parent], heads[has_parent])
    n_children = np.bincount(parents[has_parent], minlength=n_joints)
    tails = heads.copy()
    branching = n_children > 0
    tails[branching] = child_sums[branching] / n_children[branching, None]
    leaves = [j for j in skeleton.end_sites if not branching[j]]
    if leaves:
        ends = np.array([skeleton.end_sites[j] for j in leaves], dtype=float)
        tails[leaves] = heads[leaves] + to_blender_space(ends, skeleton.up_axis)
    lengths = np.linalg.norm(tails - heads, axis=1)
    short = np.flatnonzero(lengths < 1e-4)
    if len(short):
        # Blender deletes zero-length bones: these get a stub along their parent's bone
        # (parents precede children, so a stub parent's direction is known in time).
        offset_lengths = np.linalg.norm(skeleton.offsets[1:], axis=1)
        stub = 0.25 * float(np.mean(offset_lengths[offset_lengths > 1e-6])) \
            if np.any(offset_lengths > 1e-6) else 0.1
        directions = (tails - heads) / np.maximum(lengths, 1e-300)[:, None]
        for j in short:
            direction = directions[parents[j]] if parents[j] >= 0 else np.zeros(3)
            if not np.any(direction):
                direction = np.array([0.0, 0.0, 1.0])
            directions[j] = direction
            tails[j] = heads[j] + stub * direction
    return tails


def create_armature(context, skeleton: Skeleton, name: str):
    """A new armature object for ``skeleton``, linked to the active collection and made active.

    Leaves the object in Object mode with pose bones in QUATERNION mode.  The
    caller owns the result (removing the object and its data undoes it all).
    """
    if context.mode != 'OBJECT' and context.object is not None:
        bpy.ops.object.mode_set(mode='OBJECT')
    armature = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, armature)
    try:
        (context.collection or context.scene.collection).objects.link(obj)
        for other in context.view_layer.objects:
            other.select_set(False)
        context.view_layer.objects.active = obj
        obj.select_set(True)
        heads = to_blender_space(skeleton.rest_positions(), skeleton.up_axis)
        tails = _bone_tails(skeleton, heads)
        bpy.ops.object.mode_set(mode='EDIT')
        try:
            edit_bones = [armature.edit_bones.new(n) for n in skeleton.names]  # roll 0
            armature.edit_bones.foreach_set("head", heads.astype(np.float32).ravel())
            armature.edit_bones.foreach_set("tail", tails.astype(np.float32).ravel())
            for bone, parent in zip(edit_bones, skeleton.parents):
                if parent >= 0:
                    bone.parent = edit_bones[parent]
        finally:
            bpy.ops.object.mode_set(mode='OBJECT')
        if [b.name for b in armature.bones] != list(skeleton.names):
            raise ValueError(f"armature {name!r}: Blender renamed bones (joint names must be unique "
                             "and at most 63 bytes)")
        obj.pose.bones.foreach_set("rotation_mode", np.full(len(obj.pose.bones), _QUATERNION, np.int32))
        armature[SKELETON_PROPERTY] = skeleton_to_json(skeleton)
        armature[SKELETON_ID_PROPERTY] = skeleton_fingerprint(skeleton)
    except BaseException:
        bpy.data.objects.remove(obj)
        bpy.data.armatures.remove(armature)
        raise
    return obj
