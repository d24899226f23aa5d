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
bone's constraints (:func:`plan`): its FK control (``thigh_fk.L``,
``spine_fk.001``), else the control its ORG bone copies (``shoulder.L``,
``head``), else the control named like it (``f_index.01.L``), else the control
sharing its head and direction (``neck``); a joint with none is keyed on its
DEF bone if that has no constraint, else left to follow its neighbours (the
report lists it).  The topmost control above the root joint's (``torso``)
takes the root's position and turn.  With IK the legs and arms are keyed as
animators key them: the end's IK control (``foot_ik.L``, ``hand_ik.L``, with
its position), the pole target (``thigh_ik_target.L``) in the plane of the
limb's bend, the tail's IK control (``toe_ik.L``) and ``IK_FK`` 0 with the
pole switched on; without, every limb is FK (``IK_FK`` 1).  The follow
switches are keyed so that every part inherits its parent's rotation
(:data:`.rigify_names.FOLLOW_CHAIN`), which the motion's rotations assume.

How each control sets its bone is found once per rig and solved per frame
with array maths (:mod:`.rigify_solve`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..bridge.armature import bone_matrices
from ..bridge.rig_actions import write_pose_action
from .rigify_names import (
    FOLLOW_CHAIN, IK_FK, IK_STRETCH, ORG_FACE, ORG_PREFIX, DEF_PREFIX, POLE_VECTOR, RIG_ID, base_name, deform_name, fk_name,
    ik_name, is_control, limb_of_master, org_name, pole_name, property_path, unnumbered,
)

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
    """A pose bone keyed for one joint (``joint``; -1: a pole), and the bone whose pose it sets."""

    bone: str
    joint: int
    follower: str  # '' : turned with its joint from its own rest (the root control), or a pole
    turns: bool  # the follower copies the control's whole turn; else only its direction is set
    located: bool = False  # keyed with a location too (IK controls, the root control, poles)


@dataclass(frozen=True)
class Limb:
    """A leg or arm keyed in IK: its master (switches), first/middle/end joints, their ORG bones and its
    pole control."""

    master: str
    joints: tuple
    bones: tuple
    pole: str


@dataclass(frozen=True)
class Plan:
    """What a generated rig is keyed on for a set of joints: controls, the root control, IK limbs,
    the constant switches ``(bone, property, value)``, and joints no control poses."""

    controls: tuple
    root: str
    limbs: tuple
    switches: tuple
    left: tuple


def _copied(obj, bone: str) -> list[str]:
    """The subtargets the ORG bone of ``bone`` copies (FK first, then IK, as limb_rigs.py adds them)."""
    organ = obj.pose.bones.get(org_name(bone))
    return [c.subtarget for c in (organ.constraints if organ is not None else ()) if c.type == 'COPY_TRANSFORMS']


def _candidates(obj, bone: str, rest: dict):
    """``(control, turns)`` pairs for the joint of DEF ``bone``, in the module notes' order."""
    copied = _copied(obj, bone)
    fk = fk_name(bone)
    yield fk, fk in copied
    yield from ((name, True) for name in copied)
    yield base_name(bone), False
    frame = rest[bone]
    for name, other in rest.items():
        if is_control(name) and np.linalg.norm(other[:3, 3] - frame[:3, 3]) < _SAME_PLACE \
                and other[:3, 1] @ frame[:3, 1] > _SAME_DIRECTION:
            yield name, False


def _limb_chain(obj, first: str) -> list[str]:
    """The ORG bones of the limb starting at ``first``: each next one the child copying its FK control."""
    chain, bone = [], obj.pose.bones.get(first)
    while bone is not None:
        chain.append(bone.name)
        bone = next((child for child in bone.children if child.name.startswith(ORG_PREFIX)
                     and fk_name(child.name) in _copied(obj, child.name)), None)
    return chain


def _ik_limbs(obj, index: dict) -> list[tuple[Limb, list[str]]]:
    """The limbs whose first three joints are in ``index`` ({DEF bone: joint}) and that have an IK
    control and a pole: ``(Limb, ORG chain)``."""
    pose = obj.pose.bones
    limbs = []
    for master in (b.name for b in pose if IK_FK in b.keys()):
        chain = _limb_chain(obj, limb_of_master(master))
        if len(chain) < 3 or not all(deform_name(b) in index for b in chain[:3]) \
                or ik_name(chain[2]) not in pose or pole_name(chain[0]) not in pose:
            continue
        limbs.append((Limb(master, tuple(index[deform_name(b)] for b in chain[:3]), tuple(chain[:3]),
                           pole_name(chain[0])), chain))
    return limbs


def _ik_chain(obj, master: str) -> list[str]:
    """The bones of the IK solver chains driven by a limb's master, which may stretch.

    Blender's IK solver takes a chain that may stretch (Rigify gives its two bones ``ik_stretch``
    0.1) as short as it reaches its target by, though the target is within reach: a bent knee
    comes out ~1.5 % short and 2 degrees off.  The motion keeps the limbs' lengths, so the keys
    hold those chains rigid while they play.
    """
    chain = []
    for bone in obj.pose.bones:
        for constraint in bone.constraints:
            if constraint.type == 'IK' and constraint.subtarget and _driven_by(obj, bone.name, master):
                link = bone
                for _ in range(constraint.chain_count):
                    if link is None:
                        break
                    if link.ik_stretch > 0.0 and link.name not in chain:
                        chain.append(link.name)
                    link = link.parent
    return chain


def _driven_by(obj, bone: str, master: str) -> bool:
    """Whether a driver of ``bone``'s constraints reads a property of ``master`` (the pole switch)."""
    drivers = obj.animation_data.drivers if obj.animation_data is not None else ()
    prefix = f'pose.bones["{bone}"].constraints'
    return any(d.data_path.startswith(prefix) and any(f'pose.bones["{master}"]' in t.data_path
                                                       for v in d.driver.variables for t in v.targets)
               for d in drivers)


def _root_control(obj, bone: str) -> str:
    """The topmost control above ``bone`` (the root joint's), short of a parentless master."""
    top, parent = bone, obj.pose.bones[bone].parent
    while parent is not None:
        if is_control(parent.name) and parent.parent is not None:
            top = parent.name
        parent = parent.parent
    return top


def plan(obj, skeleton, joints: tuple, ik: bool = False) -> Plan:
    """What keys pose ``joints`` (the mapped ones of the body ``skeleton``, named by DEF bones; the root
    joint's always) on the generated rig ``obj``, with the legs and arms in IK when ``ik``; made once
    per rig, rest pose, joints and mode (:func:`..bridge.armature.from_rest_pose`)."""
    pose = obj.pose.bones
    rest = dict(zip(obj.data.bones.keys(), bone_matrices(obj.data.bones)))
    wanted = set(joints) | {skeleton.names[0]}
    index = {bone: j for j, bone in enumerate(skeleton.names) if bone in wanted}
    limbs = _ik_limbs(obj, index) if ik else []
    found, left, taken, done = [], [], set(), set()
    for limb, chain in limbs:
        end, tails = chain[2], chain[3:]
        found.append(Control(ik_name(end), index[deform_name(end)], org_name(end), True, True))
        for tail in (t for t in tails if deform_name(t) in index):
            ik_copy = _copied(obj, tail)[1:2]
            if ik_copy and is_control(ik_copy[0]):
                found.append(Control(ik_copy[0], index[deform_name(tail)], org_name(tail), True))
                done.add(deform_name(tail))
        found.append(Control(limb.pole, -1, "", False, True))
        done.update(deform_name(b) for b in chain[:3])
    taken.update(c.bone for c in found)
    for bone, j in index.items():
        if bone in done:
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
    root = _root_control(obj, next((c.bone for c in found if c.joint == 0), skeleton.names[0]))
    if root in taken:
        found = [Control(c.bone, c.joint, c.follower, c.turns, True) if c.bone == root else c for c in found]
    else:
        found.append(Control(root, 0, "", True, True))
    in_ik = {limb.master for limb, _ in limbs}
    switches = [(b.name, IK_FK, 0.0 if b.name in in_ik else 1.0) for b in pose if IK_FK in b.keys()]
    switches += [(master, POLE_VECTOR, 1.0) for master in sorted(in_ik)]
    switches += [(b.name, prop, value) for b in pose for prop, value in FOLLOW_CHAIN.items() if prop in b.keys()]
    switches += [(bone, IK_STRETCH, 0.0) for limb, _ in limbs for bone in _ik_chain(obj, limb.master)]
    return Plan(tuple(found), root, tuple(limb for limb, _ in limbs), tuple(switches), tuple(left))


def key_controls(obj, keys, fps: float, action=None, name: str = "motion"):
    """Key :func:`.rigify_solve.solve`'s result on the controls, with the switches; returns the Action."""
    pose = obj.pose.bones
    switches = [(property_path(bone, prop, prop in pose[bone].keys()), 0, bone, value)
                for bone, prop, value in keys.plan.switches]
    return write_pose_action(obj, keys.rotations, keys.locations, fps, action, name, switches)


def summary(keys) -> str:
    """One line: which bones took keys, and why."""
    plan_ = keys.plan
    deform = sum(name.startswith(DEF_PREFIX) for name in keys.rotations)
    controls_keyed = len(keys.rotations) - deform
    how = (f"IK legs and arms ({len(plan_.limbs)} with pole targets, IK_FK 0, their IK chains keyed without "
           "stretch)" if plan_.limbs
           else "FK, limbs switched to FK")
    text = f"generated Rigify rig: keys on {controls_keyed} controls ({how}; its DEF bones follow constraints)"
    if deform:
        text += f" and {deform} unconstrained DEF bones"
    if plan_.left:
        text += f"; no control for {', '.join(base_name(b) for b in plan_.left)} (follows its neighbours)"
    return text + f"; solved in closed form, the controls' relation to the bones fixed to {keys.residual:.1g}"
