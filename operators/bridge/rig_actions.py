"""Any armature (the user's rig): its skeleton, and a motion on it keyed on its pose bones.

A rig's bones keep their rest orientations, rolls and rotation modes: its skeleton has identity
rest rotations in armature space (:func:`armature_skeleton`), and its keys are in each pose bone's
own rotation mode.
"""

from __future__ import annotations

import functools

import numpy as np

from ...motion_tensor.rotations import (
    euler_to_quat, make_continuous, matrix_to_quat, quat_conjugate, quat_multiply, quat_normalize, quat_to_euler,
    quat_to_matrix,
)
from ...motion_tensor.skeleton import Motion, Skeleton
from ..names import FPS_PROPERTY
from .armature import bone_matrices, from_rest_pose
from .keys import action_curves, bone_path, sampled, write_curves
from .timing import action_rate

_EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")


def _topological(bones, chosen: list[str], stand_ins: dict) -> tuple[list[str], list[int]]:
    """``chosen`` bones parents first, each with the index of its nearest chosen ancestor
    (an ancestor in ``stand_ins`` counting as the chosen bone it stands for, unless that is itself).

    Bones whose chain does not reach the largest chosen tree (a rig's other roots: widgets,
    props, face helpers parented elsewhere) are left out, so the result has one root.
    """
    chosen_set = set(chosen)

    def chosen_parent(name: str) -> str | None:
        parent = bones[name].parent
        while parent is not None:
            found = stand_ins.get(parent.name, parent.name if parent.name in chosen_set else None)
            if found is not None and found != name:
                return found
            parent = parent.parent
        return None

    parent_of = {name: chosen_parent(name) for name in chosen}
    children: dict[str | None, list[str]] = {}
    for name in chosen:
        children.setdefault(parent_of[name], []).append(name)

    def tree(root: str) -> list[str]:
        order, stack = [], [root]
        while stack:
            name = stack.pop()
            order.append(name)
            stack.extend(reversed(children.get(name, [])))
        return order

    trees = [tree(root) for root in children.get(None, [])]
    if not trees:
        raise ValueError("the armature has no bones")
    order = max(trees, key=len)
    index = {name: j for j, name in enumerate(order)}
    return order, [index[parent_of[name]] if j else -1 for j, name in enumerate(order)]


def armature_skeleton(obj, joints=None, stand_ins=None) -> Skeleton:
    """The Skeleton of any armature object, for :func:`~motion_tensor.retarget.retarget`.

    Joints are bones (all of them, or ``joints``: ``{joint name: bone}``, the bone
    giving the joint's place in the tree and its rest head), parents first, each
    joint's parent its nearest chosen ancestor bone, or an ancestor that ``stand_ins``
    (``{bone: chosen bone}``) says stands for one (a generated Rigify rig's ORG bones and
    B-bone segments, whose mechanism bones sit between the body's bones).  The rest pose
    is the bones' heads in armature space (Blender's Z-up axes, metres) with identity
    rotations, as the core's rest poses are; a leaf's end site is its bone's tail.
    """
    if obj is None or obj.type != 'ARMATURE':
        raise ValueError(f"{getattr(obj, 'name', obj)!r} is not an armature object")
    bones = obj.data.bones
    joints = {b.name: b.name for b in bones} if joints is None else dict(joints)
    missing = sorted(bone for bone in joints.values() if bones.get(bone) is None)
    if missing:
        raise ValueError(f"armature {obj.name!r} has no bones {', '.join(missing)}")
    joint_of = {bone: joint for joint, bone in joints.items()}
    order, parents = _topological(bones, list(joints.values()), dict(stand_ins or {}))
    heads = np.array([bones[b].head_local for b in order], dtype=float).reshape(-1, 3)
    tails = np.array([bones[b].tail_local for b in order], dtype=float).reshape(-1, 3)
    parents = np.array(parents, dtype=np.int64)
    offsets = heads.copy()
    offsets[1:] -= heads[parents[1:]]
    has_children = np.zeros(len(order), dtype=bool)
    has_children[parents[1:]] = True
    rotations = ("Xrotation", "Yrotation", "Zrotation")
    channels = [("Xposition", "Yposition", "Zposition") + rotations] + [rotations] * (len(order) - 1)
    return Skeleton([joint_of[b] for b in order], parents, offsets, channels,
                    {j: tails[j] - heads[j] for j in np.flatnonzero(~has_children)}, up_axis="z",
                    metadata={"source": obj.name, "format": "blender armature"})


def _rest_turns(obj, bone_names: tuple) -> np.ndarray:
    """Rest rotations of bones as quaternions, (J, 4), armature space (kept by
    :func:`.armature.from_rest_pose`)."""
    bones = obj.data.bones
    return matrix_to_quat(bone_matrices(bones)[[bones.find(n) for n in bone_names], :3, :3])


def rotation_curves(mode: str, basis: np.ndarray) -> tuple[str, np.ndarray]:
    """``(property, values (F, n))`` of basis quaternions ``(F, 4)`` in a pose bone's rotation mode."""
    if mode in _EULER_ORDERS:  # Blender's 'XYZ' turns about X first: scipy's extrinsic "xyz"
        angles = np.empty((len(basis), 3))
        # the angles come in the order's sequence; rotation_euler holds them by axis
        angles[:, ["XYZ".index(axis) for axis in mode]] = quat_to_euler(basis, mode.lower())
        return "rotation_euler", np.unwrap(angles, axis=0)
    if mode == 'AXIS_ANGLE':
        sine = np.linalg.norm(basis[:, 1:], axis=1)
        angle = 2.0 * np.arctan2(sine, basis[:, 0])
        axis = np.where(sine[:, None] > 1e-12, basis[:, 1:] / np.maximum(sine, 1e-300)[:, None],
                        [0.0, 1.0, 0.0])
        return "rotation_axis_angle", np.column_stack([angle, axis])
    return "rotation_quaternion", basis


def write_rig_action(obj, motion: Motion, controls=None, action=None, name: str | None = None,
                     extra_curves=()):
    """Key a motion of :func:`armature_skeleton` ``(obj, ...)`` on the rig's pose bones and assign the Action.

    Parameters
    ----------
    obj : bpy.types.Object
        Any armature: its bones keep their rest orientations, rolls and rotation modes.
    motion : Motion
        On the rig's skeleton (rest rotations identity, armature space).
    controls : dict of str to str, optional
        ``{joint: pose bone keyed for it}`` (default the bone named like the joint);
        joints not in it are not keyed.  The root joint's bone also gets its location.
    action, name
        As in :func:`.clip_actions.write_action`; an Action of the same layout is rewritten in place.
    extra_curves : sequence of (data_path, index, group, value)
        Constant curves keyed alongside (e.g. a rig's IK/FK switch).

    A pose bone composes as ``M_c = M_parent B_parent^-1 B_c Basis_c``.  With the
    chain between the bone and its joint's parent joint at rest, ``M_parent
    B_parent^-1`` turns by the parent joint's world rotation, so asking the bone
    to turn from its rest ``R_c`` with its joint, ``rot(M_c) = W_j R_c``, gives
    ``Basis_c = R_c^T L_j R_c`` (``L_j`` the joint's local rotation): one rest
    quaternion per bone, broadcast over the frames.  The root's location is
    ``R_c^T (p_0 - h_0)`` (``p_0`` the root joint's position, ``h_0`` its rest head).
    """
    skeleton = motion.skeleton
    controls = {n: n for n in skeleton.names} if controls is None else dict(controls)
    missing = sorted(b for b in controls.values() if obj.pose.bones.get(b) is None)
    if missing:
        raise ValueError(f"armature {obj.name!r} has no bones {', '.join(missing)}")
    joints = [j for j, n in enumerate(skeleton.names) if n in controls]
    bone_names = [controls[skeleton.names[j]] for j in joints]
    rest = from_rest_pose(obj, _rest_turns, tuple(bone_names))
    local = motion.rotations[:, joints]
    basis = quat_multiply(quat_multiply(quat_conjugate(rest), local), rest)
    rotations = dict(zip(bone_names, np.swapaxes(basis, 0, 1)))
    locations = {}
    if joints and joints[0] == 0:
        locations[bone_names[0]] = (motion.root_translation - skeleton.offsets[0]) @ quat_to_matrix(rest[0])
    return write_pose_action(obj, rotations, locations, motion.fps, action, name or motion.name or "motion",
                             extra_curves)


@functools.lru_cache(maxsize=16)
def _pose_layout(channels: tuple, extra: tuple) -> tuple:
    """(data_path, index, group) of every F-curve :func:`write_pose_action` keys for ``channels``
    (``(bone, located, rotation property, its values)`` per bone, in order) and the ``extra`` curves;
    made once per rig and kept (a slider rewrites the same layout), never changed."""
    layout = []
    for bone, located, prop, size in channels:
        if located:
            layout += [(bone_path(bone, "location"), i, bone) for i in range(3)]
        layout += [(bone_path(bone, prop), i, bone) for i in range(size)]
    return tuple(layout) + extra


def write_pose_action(obj, rotations: dict, locations: dict, fps: float, action=None, name: str = "motion",
                      extra_curves=()):
    """Key pose bones' basis rotations ``{bone: (F, 4) quaternions}`` (each in its bone's rotation
    mode, made continuous) and locations ``{bone: (F, 3)}``, plus constant ``extra_curves``
    (as in :func:`write_rig_action`), on ``action`` (new when None) and assign it."""
    channels, values = [], []
    n_frames = len(next(iter(rotations.values()))) if rotations else 0
    bones = list(rotations)
    stacked = make_continuous(np.stack([np.asarray(rotations[b], dtype=float) for b in bones], axis=1)
                              if bones else np.empty((0, 0, 4)), axis=0)
    stacked *= np.where(stacked[:1, :, :1] < 0, -1.0, 1.0)
    for bone, basis in zip(bones, np.swapaxes(stacked, 0, 1)):
        if bone in locations:
            values += list(np.asarray(locations[bone]).T)
        prop, curves = rotation_curves(obj.pose.bones[bone].rotation_mode, basis)
        channels.append((bone, bone in locations, prop, curves.shape[1]))
        values += list(curves.T)
    values += [np.full(n_frames, float(value)) for *_, value in extra_curves]
    layout = _pose_layout(tuple(channels), tuple((path, index, group) for path, index, group, _ in extra_curves))
    action = write_curves(obj, action, name, layout, values, n_frames)
    action[FPS_PROPERTY] = fps
    return action


def rig_motion_from_action(obj, skeleton: Skeleton, controls=None, action=None, name: str | None = None,
                           slot=None, frames=None) -> Motion:
    """The Motion an Action poses on any armature, on its :func:`armature_skeleton`: the inverse of
    :func:`write_rig_action` (``L_j = R_c Basis_c R_c^T``; joints without curves keep the rest).

    ``slot``: the Action's slot to read (default MotionTensor's, :func:`.keys.action_curves`);
    ``frames``: the frames to sample (default the whole frames of the Action's range)."""
    controls = {n: n for n in skeleton.names} if controls is None else dict(controls)
    action, curves, whole_frames = action_curves(obj, action, slot)
    frames = whole_frames if frames is None else np.asarray(frames, dtype=float)
    joints = [j for j, n in enumerate(skeleton.names) if n in controls]
    bone_names = [controls[skeleton.names[j]] for j in joints]
    rest = from_rest_pose(obj, _rest_turns, tuple(bone_names))
    local = np.tile([1.0, 0.0, 0.0, 0.0], (len(frames), skeleton.n_joints, 1))
    root_translation = np.repeat(skeleton.offsets[:1], len(frames), axis=0)
    for k, (j, bone) in enumerate(zip(joints, bone_names)):
        mode = obj.pose.bones[bone].rotation_mode
        if mode in _EULER_ORDERS:
            angles = sampled(curves, frames, bone_path(bone, "rotation_euler"), 3, [0.0, 0.0, 0.0])
            basis = None if angles is None else euler_to_quat(angles[:, ["XYZ".index(a) for a in mode]],
                                                              mode.lower())
        elif mode == 'AXIS_ANGLE':
            values = sampled(curves, frames, bone_path(bone, "rotation_axis_angle"), 4, [0.0, 0.0, 1.0, 0.0])
            basis = None if values is None else np.column_stack([
                np.cos(values[:, 0] / 2), np.sin(values[:, 0] / 2)[:, None] * values[:, 1:]
                / np.maximum(np.linalg.norm(values[:, 1:], axis=1, keepdims=True), 1e-300)])
        else:
            basis = sampled(curves, frames, bone_path(bone, "rotation_quaternion"), 4, [1.0, 0.0, 0.0, 0.0])
        if basis is not None:
            local[:, j] = quat_multiply(quat_multiply(rest[k], quat_normalize(basis)), quat_conjugate(rest[k]))
        if j == 0:
            location = sampled(curves, frames, bone_path(bone, "location"), 3, [0.0, 0.0, 0.0])
            if location is not None:
                root_translation = skeleton.offsets[0] + location @ quat_to_matrix(rest[k]).T
    return Motion(skeleton, fps=action_rate(action), root_translation=root_translation, rotations=local,
                  name=name or action.name)
