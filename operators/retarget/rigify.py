"""A generated Rigify rig as a retarget target: its DEF bones are the body, its controls take the keys.

A generated rig deforms through DEF bones that follow constraints (keys on
them are overridden), and its controls hang from mechanism bones whose pose
depends on the rig's follow switches, so neither takes a rotation worked out
from rest poses the way a metarig's bones do.

The body is the DEF bones of the metarig's bones (``DEF-thigh.L``; its B-bone
segment ``DEF-thigh.L.001`` stands for it, as does ``ORG-thigh.L``), each
joint's parent the nearest ancestor standing for another joint, so the
skeleton has the metarig's tree whatever mechanism lies between; the face rig
is left out.  The core maps and retargets onto it as onto any rig.

Each joint is keyed on one control, found by Rigify's naming and the ORG
bone's constraints: its FK control (``thigh_fk.L``, ``spine_fk.001``), else the
control its ORG bone copies (``shoulder.L``, ``head``), else the control named
like it (``f_index.01.L``), else the control sharing its head and direction
(``neck``); a joint with none is keyed on its DEF bone if that has no
constraint, else left to follow its neighbours (the report lists it).  Limbs
are switched to FK (``IK_FK`` keyed 1), and the topmost control above the
root joint's (``torso``) takes the root's position and turn.

The keys are found by evaluation, so they hold whatever mechanism lies between
a control and its bone: per frame every control is turned by the world
rotation its bone still misses (the ORG bone where that copies the control,
else only the swing onto the DEF bone's direction), the root control moved by
what the root joint's head misses, and the depsgraph updated, until all are
within :data:`TOLERANCE_DEGREES`; then the controls' ``matrix_basis`` are read.
All keys are written at the end; the scene's frame is untouched and the pose
put back.  This costs depsgraph updates per frame, too slow for the live
sliders, which therefore do not follow onto a generated rig.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from mathutils import Matrix

from ...motion_tensor.rotations import matrix_to_quat, nearest_rotation, quat_to_matrix, swing_between
from ..bridge.armature import bone_matrices
from ..bridge.rig_actions import write_pose_action
from .rigify_names import (
    IK_FK, ORG_FACE, ORG_PREFIX, DEF_PREFIX, RIG_ID, base_name, deform_name, fk_name, is_control, org_name,
    switch_path, unnumbered,
)

#: A frame is solved when every control's bone is within this angle (degrees) ...
TOLERANCE_DEGREES = 0.05
#: ... and the root joint's head within this distance (metres) of the retargeted pose.
TOLERANCE_METRES = 1e-4
_MAX_PASSES = 16
_SAME_PLACE = 1e-4  # metres
_SAME_DIRECTION = np.cos(np.radians(10.0))


def is_generated_rig(obj) -> bool:
    """Whether ``obj`` is a rig Rigify generated (``rig_id`` stamped, ORG bones)."""
    return obj.data.get(RIG_ID) is not None and any(b.name.startswith(ORG_PREFIX) for b in obj.data.bones)


def body_bones(obj) -> tuple[list[str], dict]:
    """``(DEF bones of the body, {bone standing for one: that DEF bone})`` for
    :func:`..bridge.rig_actions.armature_skeleton`."""
    bones = obj.data.bones
    face = bones.get(ORG_FACE)
    left_out = {face.name, *(b.name for b in face.children_recursive)} if face is not None else set()
    organs = [b.name for b in bones if b.name.startswith(ORG_PREFIX) and b.name not in left_out
              and bones.get(deform_name(b.name)) is not None]
    deform = [deform_name(name) for name in organs]
    stand_ins = dict(zip(organs, deform))
    chosen = set(deform)
    for bone in bones:
        segment_of = unnumbered(bone.name)
        if bone.name.startswith(DEF_PREFIX) and bone.name not in chosen and segment_of in chosen:
            stand_ins[bone.name] = segment_of
    return deform, stand_ins


@dataclass(frozen=True)
class Control:
    """A pose bone keyed for one joint, and the bone whose pose it sets."""

    bone: str
    joint: int
    follower: str
    turns: bool  # the follower copies the control's whole turn; else only its direction is set


def _candidates(obj, bone: str, rest: dict):
    """``(control, turns)`` pairs for the joint of DEF ``bone``, in the module notes' order."""
    organ = obj.pose.bones.get(org_name(bone))
    copied = [c.subtarget for c in (organ.constraints if organ is not None else ()) if c.type == 'COPY_TRANSFORMS']
    fk = fk_name(bone)
    yield fk, fk in copied
    yield from ((name, True) for name in copied)
    yield base_name(bone), False
    frame = rest[bone]
    for name, other in rest.items():
        if is_control(name) and np.linalg.norm(other[:3, 3] - frame[:3, 3]) < _SAME_PLACE \
                and other[:3, 1] @ frame[:3, 1] > _SAME_DIRECTION:
            yield name, False


def controls(obj, skeleton, joints) -> tuple[list[Control], list[str]]:
    """The control keyed per joint of ``joints`` (the mapped ones of the body ``skeleton``, named by
    DEF bones), and those with no control whose DEF bone is constrained (left to follow)."""
    pose = obj.pose.bones
    rest = dict(zip(obj.data.bones.keys(), bone_matrices(obj.data.bones)))
    found, left, taken = [], [], set()
    for j, bone in enumerate(skeleton.names):
        if bone not in joints:
            continue
        for name, turns in _candidates(obj, bone, rest):
            if name in pose and is_control(name) and name not in taken:
                taken.add(name)
                found.append(Control(name, j, org_name(bone) if turns else bone, turns))
                break
        else:
            if len(pose[bone].constraints):
                left.append(bone)
            else:
                found.append(Control(bone, j, bone, True))
    return found, left


def _root_control(obj, bone: str) -> str:
    """The topmost control above ``bone`` (the root joint's), short of a parentless master."""
    top, parent = bone, obj.pose.bones[bone].parent
    while parent is not None:
        if is_control(parent.name) and parent.parent is not None:
            top = parent.name
        parent = parent.parent
    return top


@dataclass
class Keys:
    """What :func:`solve` found: per keyed bone its basis rotations, the root control's locations."""

    rotations: dict
    locations: dict
    switches: list
    left: list
    worst_degrees: float


def solve(view_layer, obj, motion, joints, progress=None) -> Keys:
    """The controls' keys posing ``motion``'s ``joints`` (on the rig's body skeleton; the root's too)
    on the generated rig ``obj``."""
    pose = obj.pose.bones
    keyed, left = controls(obj, motion.skeleton, set(joints) | {motion.skeleton.names[0]})
    root = motion.skeleton.names[0]
    root_control = _root_control(obj, next((c.bone for c in keyed if c.joint == 0), root))
    moved = [c.bone for c in keyed] + ([root_control] if root_control not in {c.bone for c in keyed} else [])
    switches = [b.name for b in pose if IK_FK in b.keys()]
    names, rest = obj.data.bones.keys(), bone_matrices(obj.data.bones)
    index = {name: i for i, name in enumerate(names)}
    followers = np.array([index[c.follower] for c in keyed], dtype=np.int64)
    turns = np.array([c.turns for c in keyed])
    world = quat_to_matrix(motion.world_rotations())
    wanted = world[:, [c.joint for c in keyed]] @ rest[followers, :3, :3]
    root_turn = world[:, 0] @ rest[index[root_control], :3, :3]
    root_head = motion.positions()[:, 0]
    top = moved.index(root_control)
    saved = {name: pose[name].matrix_basis.copy() for name in moved}
    saved_switches = {name: pose[name][IK_FK] for name in switches}
    animation = obj.animation_data
    action = animation.action if animation is not None else None
    slot = getattr(animation, "action_slot", None) if action is not None else None
    basis = np.empty((motion.n_frames, len(moved), 4))
    locations = np.empty((motion.n_frames, 3))
    worst = 0.0
    try:
        if action is not None:  # its keys would put the pose back on every update
            animation.action = None
        for name in switches:
            pose[name][IK_FK] = 1.0
        obj.update_tag()
        view_layer.update()
        for f in range(motion.n_frames):
            for _ in range(_MAX_PASSES):
                now = bone_matrices(pose, "matrix")
                current = nearest_rotation(now[followers, :3, :3])  # bones may stretch or shear
                turn = wanted[f] @ current.transpose(0, 2, 1)
                turn[~turns] = quat_to_matrix(swing_between(current[~turns, :, 1], wanted[f][~turns, :, 1]))
                cosine = (np.trace(turn, axis1=1, axis2=2) - 1.0) / 2.0
                error = np.degrees(np.arccos(np.clip(cosine.min(initial=1.0), -1.0, 1.0)))
                miss = root_head[f] - now[index[root], :3, 3]
                if error <= TOLERANCE_DEGREES and np.linalg.norm(miss) <= TOLERANCE_METRES:
                    break
                targets = now[[index[name] for name in moved]]
                targets[:len(keyed), :3, :3] = turn @ targets[:len(keyed), :3, :3]
                if top == len(keyed):  # a control of its own: turned with the root joint
                    targets[top, :3, :3] = root_turn[f]
                targets[top, :3, 3] += miss
                for name, matrix in zip(moved, targets):
                    pose[name].matrix = Matrix(matrix.tolist())
                view_layer.update()
            worst = max(worst, error)
            local = bone_matrices(pose, "matrix_basis")[[index[name] for name in moved]]
            basis[f] = matrix_to_quat(nearest_rotation(local[:, :3, :3]))
            locations[f] = local[top, :3, 3]
            if progress is not None:
                progress((f + 1) / motion.n_frames)
    finally:
        for name, matrix in saved.items():
            pose[name].matrix_basis = matrix
        for name, value in saved_switches.items():
            pose[name][IK_FK] = value
        if action is not None:
            animation.action = action
            if slot is not None:
                animation.action_slot = slot
        obj.update_tag()
        view_layer.update()
    return Keys(rotations=dict(zip(moved, np.swapaxes(basis, 0, 1))), locations={root_control: locations},
                switches=switches, left=left, worst_degrees=worst)


def key_controls(obj, keys: Keys, fps: float, action=None, name: str = "motion"):
    """Key :func:`solve`'s result on the controls, with the limbs switched to FK; returns the Action."""
    switches = [(switch_path(bone), 0, bone, 1.0) for bone in keys.switches]
    return write_pose_action(obj, keys.rotations, keys.locations, fps, action, name, switches)


def summary(keys: Keys) -> str:
    """One line: which bones took keys, and why."""
    deform = sum(name.startswith(DEF_PREFIX) for name in keys.rotations)
    controls_keyed = len(keys.rotations) - deform
    text = (f"generated Rigify rig: keys on {controls_keyed} controls (FK, limbs switched to FK; its DEF bones "
            f"follow constraints)")
    if deform:
        text += f" and {deform} unconstrained DEF bones"
    if keys.left:
        text += f"; no control for {', '.join(base_name(b) for b in keys.left)} (follows its neighbours)"
    return text + f"; solved to {keys.worst_degrees:.2g} deg"
