"""A generated Rigify rig's controls keyed in closed form: the relation found once per rig, array maths per frame.

Between a control and the bone it sets lie ORG and MCH copies whose constraints,
with the follow switches keyed as :mod:`.rigify` keys them, hold fixed
transforms: each control's parent frame is a fixed transform of one other keyed
control's frame (its *anchor*: ``thigh_fk.L`` hangs from ``spine_fk`` through
``MCH-thigh_parent.L``, ``ORG-spine`` and ``tweak_spine``), or of the armature
(``foot_ik.L``'s parent switch on the root), and the bone it sets (``ORG-thigh.L``,
or a DEF bone's direction and head) is a fixed transform of the control.  Which
control anchors which, and those transforms, are read off the evaluated rig
(:func:`relation`): at rest and in :data:`PROBES` poses turning every keyed control
at random, the one relation that holds in all of them (to :data:`RIGID_SHARE`)
is the rig's.  It is cached per rig, rest pose, the other bones' pose and plan.

Per frame (:func:`solve`), controls are set anchors first: a control whose bone
copies it takes the bone's wanted world rotation (the joint's world rotation on
the bone's rest) through the fixed transforms; one setting a DEF bone's direction
turns by the swing that points it; an IK control also takes the position its bone's
head is wanted at; a pole target sits in the plane of its limb's bend, at Rigify's
distance from the knee or elbow; the root control turns with the root joint and
moves by what the root joint's head misses.  No depsgraph update per frame.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
from mathutils import Matrix

from ...motion_tensor.rotations import matrix_to_quat, nearest_rotation, quat_to_matrix, swing_between
from ..bridge.armature import bone_matrices

#: Random poses (besides the rest) a relation must hold in to be the rig's.
PROBES = 2
_PROBE_ANGLE = 0.6  # radians: far beyond float32 noise, short of any flip of a track
_PROBE_MOVE = 0.1  # of the rig's size, for the poles
_PROBE_SEED = 27
#: A relation is fixed when the probes change it by less than this share of how far they move the
#: controls: a blend of two parents changes it by about the blend's share (0.5 for Rigify's 0.5
#: follow defaults: 0.05-0.5 here); what is left (Blender's IK solver: ~1e-4) is reported as the
#: relation's residual.
RIGID_SHARE = 0.01
_RIGID = RIGID_SHARE * min(_PROBE_ANGLE / 2, _PROBE_MOVE)
#: A pole's share of the rest bend direction: only a straight limb, which has no bend plane, takes it.
_POLE_REST_SHARE = 1e-3

#: (rig, its data, plan by identity) -> (the plan, kept alive so that its id stays its own; which pose values are
#: the unkeyed bones'; their pose as read; Relation): one rig is retargeted onto at a time.
_relations: dict = {}


@dataclass
class Keys:
    """What :func:`solve` found: per keyed bone its basis rotations (F, 4), located ones' locations."""

    plan: object
    rotations: dict
    locations: dict
    residual: float  # the relation's (Relation.residual)


@dataclass
class Relation:
    """A plan's fixed transforms (see the module notes), per control in ``plan.controls`` order."""

    plan: object
    order: list  # controls, anchors first
    anchors: np.ndarray  # (C,) index of the anchor control, -1: the armature
    parent_frames: np.ndarray  # (C, 4, 4) the control's parent frame in its anchor's (or armature space)
    moving_frames: np.ndarray  # (C, 3, 3) the axes its location moves along, in its parent frame
    turns: np.ndarray  # (C,) whether the bone it sets follows its whole turn (else its direction)
    follower_turns: np.ndarray  # (C, 3, 3) the bone it sets, turned in the control's frame
    follower_directions: np.ndarray  # (C, 3) that bone's direction in the control's frame
    follower_heads: np.ndarray  # (C, 3) that bone's head in the control's frame
    rest_turns: np.ndarray  # (C, 3, 3) the bone it sets (or itself) at rest, armature space
    pole_offsets: np.ndarray  # (L, 3) each IK limb's pole at rest from its middle joint's head
    residual: float  # the largest change of a found transform between the poses


def _setting(bone, prop: str):
    """A pose bone's custom property or setting ``prop``."""
    return bone[prop] if prop in bone.keys() else getattr(bone, prop)


def _set(bone, prop: str, value) -> None:
    if prop in bone.keys():
        bone[prop] = type(bone[prop])(value)  # pole_vector is a Boolean property
    else:
        setattr(bone, prop, value)


@contextmanager
def _posing(view_layer, obj, bones: list[str], switches):
    """Yield ``evaluate(bases) -> (matrices, bases)`` of all pose bones with ``bones`` posed by ``bases``
    (B, 4, 4) and ``switches`` set, the Action off; the pose, switches and Action are put back after."""
    pose = obj.pose.bones
    saved = {name: pose[name].matrix_basis.copy() for name in bones}
    saved_switches = [(bone, prop, _setting(pose[bone], prop)) for bone, prop, _ in switches]
    animation = obj.animation_data
    action = animation.action if animation is not None else None
    slot = getattr(animation, "action_slot", None) if action is not None else None

    def evaluate(bases):
        for name, basis in zip(bones, bases):
            pose[name].matrix_basis = Matrix(basis.tolist())
        obj.update_tag()
        view_layer.update()
        return bone_matrices(pose, "matrix"), bone_matrices(pose, "matrix_basis")

    try:
        if action is not None:  # its keys would put the pose back on every update
            animation.action = None
        for bone, prop, value in switches:
            _set(pose[bone], prop, value)
        yield evaluate
    finally:
        for name, matrix in saved.items():
            pose[name].matrix_basis = matrix
        for bone, prop, value in saved_switches:
            _set(pose[bone], prop, value)
        if action is not None:
            animation.action = action
            if slot is not None:
                animation.action_slot = slot
        obj.update_tag()
        view_layer.update()


def _probe_bases(plan, size: float) -> np.ndarray:
    """``(PROBES, C, 4, 4)`` random bases: every control turned, the poles moved too."""
    controls = plan.controls
    rng = np.random.default_rng(_PROBE_SEED)
    axes = rng.normal(size=(PROBES, len(controls), 3))
    angles = rng.uniform(_PROBE_ANGLE / 2, _PROBE_ANGLE, size=(PROBES, len(controls)))
    half = angles[..., None] / 2
    quats = np.concatenate([np.cos(half), np.sin(half) * axes / np.linalg.norm(axes, axis=-1, keepdims=True)], -1)
    bases = np.tile(np.eye(4), (PROBES, len(controls), 1, 1))
    bases[..., :3, :3] = quat_to_matrix(quats)
    poles = [c.bone for c in controls].index
    for limb in plan.limbs:
        bases[:, poles(limb.pole), :3, 3] = rng.uniform(-_PROBE_MOVE, _PROBE_MOVE, size=(PROBES, 3)) * size
    return bases


def _within_reach(obj, plan, probe: np.ndarray, matrices: np.ndarray, read: np.ndarray, moving: np.ndarray) -> None:
    """Move each IK limb's end control in ``probe`` (evaluated as ``matrices``, ``read``) to three
    quarters of its rest reach from where its first bone now is: the rest legs and arms are nearly
    straight, so turning the body above them puts their ends out of reach, where the end's bone
    no longer follows its control."""
    index = {name: i for i, name in enumerate(obj.pose.bones.keys())}
    names = [c.bone for c in plan.controls]
    rest = {name: np.array(obj.data.bones[name].head_local) for limb in plan.limbs for name in limb.bones}
    for limb in plan.limbs:
        k = next(k for k, c in enumerate(plan.controls) if c.located and c.joint == limb.joints[2])
        first, end = limb.bones[0], limb.bones[2]
        wanted = matrices[index[first], :3, 3] + 0.75 * (rest[end] - rest[first])
        bone, basis = matrices[index[names[k]]], read[index[names[k]]]
        parent_turn = bone[:3, :3] @ basis[:3, :3].T
        parent_head = bone[:3, 3] - parent_turn @ moving[k] @ basis[:3, 3]
        probe[k, :3, 3] = (parent_turn @ moving[k]).T @ (wanted - parent_head)


def _spread(transforms: np.ndarray, size: float) -> np.ndarray:
    """How far ``(P, ..., 4, 4)`` transforms over P poses are from the first: rotation entries, and
    translations in units of the rig's ``size``."""
    rotation = np.abs(transforms[..., :3, :3] - transforms[:1, ..., :3, :3]).max(axis=(0, -2, -1))
    translation = np.abs(transforms[..., :3, 3] - transforms[:1, ..., :3, 3]).max(axis=(0, -1)) / size
    return np.maximum(rotation, translation)


def _moving_frames(obj, names: list[str]) -> np.ndarray:
    """``(C, 3, 3)``: the rotation that takes each bone's location into its parent frame's axes — the
    identity for a bone moving along its own axes, its rest turn from its parent's for one that moves
    along its parent's (``use_local_location`` off, as Rigify's arm IK controls)."""
    bones = obj.data.bones
    out = np.tile(np.eye(3), (len(names), 1, 1))
    for k, name in enumerate(names):
        bone = bones[name]
        if not bone.use_local_location:
            rest = np.array(bone.matrix_local)[:3, :3]
            parent = np.array(bone.parent.matrix_local)[:3, :3] if bone.parent is not None else np.eye(3)
            out[k] = rest.T @ parent
    return out


def _moved(axes: np.ndarray, locations: np.ndarray) -> np.ndarray:
    """Locations ``(..., 3)`` along ``axes`` ``(..., 3, 3)``."""
    return np.einsum("...ij,...j->...i", axes, locations)


def _order(anchors: np.ndarray, names: list[str]) -> list[int]:
    """Controls with each one's anchor before it; refused when anchors go round in a circle."""
    order, placed = [], np.zeros(len(anchors), dtype=bool)
    while len(order) < len(anchors):
        ready = [c for c in range(len(anchors)) if not placed[c] and (anchors[c] < 0 or placed[anchors[c]])]
        if not ready:
            stuck = [names[c] for c in range(len(anchors)) if not placed[c]]
            raise ValueError(f"the generated rig's controls {', '.join(stuck)} hang from one another in a circle")
        order += ready
        placed[ready] = True
    return order


def _find(view_layer, obj, plan, rest_heads: np.ndarray) -> Relation:
    pose = obj.pose.bones
    index = {name: i for i, name in enumerate(pose.keys())}
    controls = plan.controls
    names = [c.bone for c in controls]
    size = float(np.ptp(rest_heads, axis=0).max()) or 1.0
    bases = np.concatenate([np.tile(np.eye(4), (1, len(controls), 1, 1)), _probe_bases(plan, size)])
    moving = _moving_frames(obj, names)
    with _posing(view_layer, obj, names, plan.switches) as evaluate:
        evaluated = [evaluate(bases[0])]
        for probe in bases[1:]:
            _within_reach(obj, plan, probe, *evaluate(probe), moving)
            evaluated.append(evaluate(probe))
    matrices = np.stack([m for m, _ in evaluated])  # (P, B, 4, 4)
    read_bases = np.stack([b for _, b in evaluated])
    mine = [index[n] for n in names]
    frames = matrices[:, mine].copy()  # each control's parent frame: the pose without its basis
    frames[..., :3, :3] = matrices[:, mine][..., :3, :3] @ np.swapaxes(read_bases[:, mine][..., :3, :3], -1, -2)
    frames[..., :3, 3] -= _moved(frames[..., :3, :3] @ moving, read_bases[:, mine][..., :3, 3])
    world = matrices[:, mine]
    # parent frame in the armature's, or in each other control's frame: (P, 1 + C, C, 4, 4)
    relative = np.concatenate([frames[:, None], np.linalg.inv(world)[:, :, None] @ frames[:, None]], axis=1)
    spread = _spread(relative, size)  # (1 + C, C): candidate anchor, control
    spread[1 + np.arange(len(controls)), np.arange(len(controls))] = np.inf
    best = spread.argmin(axis=0)
    worst = spread[best, np.arange(len(controls))]
    loose = [names[c] for c in np.flatnonzero(worst > _RIGID)]
    if loose:
        raise ValueError(f"the generated rig's controls {', '.join(loose)} follow no one control the same way "
                         "in every pose (a follow switch between two parents?)")
    anchors = best - 1
    parent_frames = relative[0, best, np.arange(len(controls))]
    follows = np.array([bool(c.follower) for c in controls])
    followers = [index[c.follower] if c.follower else index[c.bone] for c in controls]
    bone = matrices[:, followers].copy()
    bone[..., :3, :3] = nearest_rotation(bone[..., :3, :3])  # DEF bones stretch
    in_control = np.linalg.inv(world) @ bone  # (P, C, 4, 4)
    # a bone whose whole pose follows its control is set whole, even when found by name or place
    whole = _spread(in_control, size)
    turns = np.array([c.turns for c in controls]) | (whole <= _RIGID)
    directions = in_control[..., :3, 1]
    checked = np.where(turns, whole,
                       np.maximum(np.abs(directions - directions[:1]).max(axis=(0, -1)),
                                  np.abs(in_control[..., :3, 3] - in_control[:1, ..., :3, 3]).max(axis=(0, -1)) / size))
    loose = [c.follower for c, s in zip(controls, checked) if c.follower and s > _RIGID]
    if loose:
        raise ValueError(f"the generated rig's bones {', '.join(loose)} do not follow their controls the same "
                         f"way in every pose (they stray by {checked[[c.follower in loose for c in controls]].max():.2g} "
                         "of the probes' size)")
    residual = float(max(worst.max(initial=0.0), checked[follows].max(initial=0.0)))
    rest_turns = bone[0, :, :3, :3]
    rest_turns[~follows] = world[0, ~follows, :3, :3]
    pole_offsets = np.array([world[0, names.index(limb.pole), :3, 3] - rest_heads[limb.joints[1]]
                             for limb in plan.limbs]).reshape(-1, 3)
    return Relation(plan, _order(anchors, names), anchors, parent_frames, moving, turns, in_control[0, :, :3, :3],
                    directions[0], in_control[0, :, :3, 3], rest_turns, pole_offsets, residual)


def relation(view_layer, obj, plan, rest_heads: np.ndarray) -> Relation:
    """The fixed transforms of ``plan`` on the generated rig ``obj`` (found on first use, then cached);
    ``rest_heads`` (J, 3) are the body skeleton's joints at rest, armature space.

    ``plan`` stands for the rig's rest pose (:func:`.rigify.plan` is made once per rest pose): what
    each change reads is the pose of the bones it does not key (the user's), in one ``foreach_get``."""
    pose = obj.pose.bones
    bases = np.empty(16 * len(pose), dtype=np.float32)
    pose.foreach_get("matrix_basis", bases)
    key = (obj.name, obj.data.as_pointer(), id(plan))
    kept = _relations.get(key)
    if kept is None:  # a new plan: which bones' pose it reads
        keyed = {c.bone for c in plan.controls}
        unkeyed = np.repeat([name not in keyed for name in pose.keys()], 16)
    else:
        unkeyed = kept[1]
    posed = bases[unkeyed].tobytes()
    if kept is None or kept[2] != posed:
        _relations.clear()
        kept = _relations[key] = (plan, unkeyed, posed, _find(view_layer, obj, plan, rest_heads))
    return kept[3]


def _poles(relation_: Relation, world: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """``(L, F, 3)`` pole positions: in the plane of each limb's first, middle and end joints, on the
    middle's side, as far from it as at rest; a straight limb takes its rest bend turned with its first bone."""
    out = np.empty((len(relation_.plan.limbs), len(positions), 3))
    for k, limb in enumerate(relation_.plan.limbs):
        first, middle, end = (positions[:, j] for j in limb.joints)
        axis = end - first
        axis /= np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-12)

        def across(v):
            return v - np.sum(v * axis, axis=-1, keepdims=True) * axis

        offset = relation_.pole_offsets[k]
        distance = np.linalg.norm(offset)
        rest_bend = across(world[:, limb.joints[0]] @ offset)
        bend = across(middle - first) + _POLE_REST_SHARE * rest_bend
        out[k] = middle + distance * bend / np.maximum(np.linalg.norm(bend, axis=-1, keepdims=True), 1e-12)
    return out


def _sweep(relation_: Relation, world, positions, poles):
    """Every control's world matrix (C, F, 4, 4), basis rotation (C, F, 3, 3) and location (C, F, 3)
    with the root control where its parent puts it, and the axes (C, F, 3, 3) each location moves along."""
    plan = relation_.plan
    controls = plan.controls
    n_frames = len(positions)
    matrices = np.empty((len(controls), n_frames, 4, 4))
    matrices[..., 3, :] = [0.0, 0.0, 0.0, 1.0]
    turns = np.empty((len(controls), n_frames, 3, 3))
    axes = np.empty((len(controls), n_frames, 3, 3))
    locations = np.zeros((len(controls), n_frames, 3))
    pole_of = {limb.pole: k for k, limb in enumerate(plan.limbs)}
    for c in relation_.order:
        control, anchor = controls[c], relation_.anchors[c]
        parent = relation_.parent_frames[c] if anchor < 0 else matrices[anchor] @ relation_.parent_frames[c]
        parent = np.broadcast_to(parent, (n_frames, 4, 4))
        parent_turn, parent_head = parent[:, :3, :3], parent[:, :3, 3]
        head = parent_head
        if control.bone in pole_of:
            turn, head = parent_turn, poles[pole_of[control.bone]]
        elif relation_.turns[c]:
            turn = world[:, control.joint] @ relation_.rest_turns[c] @ relation_.follower_turns[c].T \
                if control.follower else world[:, control.joint] @ relation_.rest_turns[c]
            if control.located and control.follower and control.bone != plan.root:
                head = positions[:, control.joint] - turn @ relation_.follower_heads[c]
        else:
            now = parent_turn @ relation_.follower_directions[c]
            wanted = world[:, control.joint] @ relation_.rest_turns[c][:, 1]
            turn = quat_to_matrix(swing_between(now, wanted)) @ parent_turn
        matrices[c, :, :3, :3], matrices[c, :, :3, 3] = turn, head
        turns[c] = parent_turn.transpose(0, 2, 1) @ turn
        axes[c] = parent_turn @ relation_.moving_frames[c]
        locations[c] = np.einsum("fji,fj->fi", axes[c], head - parent_head)
    return matrices, turns, locations, axes


def _below(relation_: Relation, top: int) -> np.ndarray:
    """Whether each control hangs, through its anchors, from control ``top``."""
    below = np.zeros(len(relation_.anchors), dtype=bool)
    for c in relation_.order:  # anchors first
        anchor = relation_.anchors[c]
        below[c] = anchor >= 0 and (anchor == top or below[anchor])
    return below


def solve(relation_: Relation, motion) -> Keys:
    """The controls' keys posing ``motion`` (on the rig's body skeleton) on the rig of ``relation_``."""
    plan = relation_.plan
    world = quat_to_matrix(motion.world_rotations())
    positions = motion.positions()
    poles = _poles(relation_, world, positions)
    matrices, turns, locations, axes = _sweep(relation_, world, positions, poles)
    # The root control moves by what the root joint's head misses where its control's bone puts it;
    # what hangs from it moves along, so a control placed in the armature below it moves back.
    controls = plan.controls
    rooted = next((c for c, control in enumerate(controls) if control.joint == 0 and control.follower), None)
    if rooted is not None:
        head = matrices[rooted, :, :3, 3] + matrices[rooted, :, :3, :3] @ relation_.follower_heads[rooted]
        miss = positions[:, 0] - head
        top = [c.bone for c in controls].index(plan.root)
        placed = _below(relation_, top) & np.array([c.located for c in controls])
        locations[top] += np.einsum("fji,fj->fi", axes[top], miss)
        locations[placed] -= np.einsum("cfji,fj->cfi", axes[placed], miss)
    rotations = dict(zip((c.bone for c in plan.controls), matrix_to_quat(turns)))
    located = {c.bone: locations[k] for k, c in enumerate(plan.controls) if c.located}
    return Keys(plan, rotations, located, relation_.residual)
