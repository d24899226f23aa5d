"""Any armature's Actions as clips: its rest pose as a Skeleton in the world, its keys as Motions.

An armature from Blender's BVH or FBX importer, Mixamo's or a hand-keyed rig stands in the scene
through its object transform: an FBX import typically has scale 0.01 and a 90 degree turn about X
(the file's centimetres, Y up).  :func:`world_skeleton` is :func:`.rig_actions.armature_skeleton`
(bone heads, identity rest rotations, so rolls and bone axes drop out) carried into the world by
the object's transform and into metres by the scene's unit scale, Z up as the rig stands.
:func:`action_motion` reads an Action through the slot that animates the armature (4.4+ slotted
Actions; legacy ``Action.fcurves`` on 4.2), at the times its keys are at: an evenly keyed Action
(every frame, or every fourth of a 120 Hz BVH scaled into a 30 fps scene) is sampled on its keys,
at the scene's rate divided by their spacing; uneven keys on the whole frames between the first
and the last.  The local rotations are conjugated by the object's turn, ``q L q*``, so that the
rest pose stays the identity and the world pose is the rig's.
"""

from __future__ import annotations

import bpy
import numpy as np

from ...motion_tensor.rotations import matrix_to_quat, quat_conjugate, quat_multiply
from ...motion_tensor.skeleton import Motion, Skeleton
from ..names import SKELETON_ID_PROPERTY
from ..scene_change import scene_rate
from .keys import slot_channels
from .rig_actions import armature_skeleton, rig_motion_from_action
from .timing import key_times, sample_frames

_SLOTTED_ACTIONS = bpy.app.version >= (4, 4, 0)


def _metres_per_unit(scene) -> float:
    return scene.unit_settings.scale_length if scene.unit_settings.system != 'NONE' else 1.0


def _placement(obj, scene) -> tuple[np.ndarray, float, np.ndarray]:
    """``(rotation (3, 3), metres per armature unit, translation in metres)`` of ``obj`` in the world;
    refuses a mirrored or unevenly scaled object, whose bones no rotation and scale can place."""
    matrix = np.array(obj.matrix_world, dtype=float)
    linear = matrix[:3, :3]
    scales = np.linalg.norm(linear, axis=0)
    if np.linalg.det(linear) <= 0 or scales.max() - scales.min() > 1e-4 * scales.max():
        raise ValueError(f"armature {obj.name!r} is mirrored or scaled unevenly (scale "
                         f"{', '.join(f'{s:.4g}' for s in obj.matrix_world.to_scale())}): apply its scale "
                         "(Object > Apply > Scale) first")
    unit = _metres_per_unit(scene)
    return linear / scales, float(scales.mean()) * unit, matrix[:3, 3] * unit


def world_skeleton(obj, scene, turning=None) -> Skeleton:
    """The armature's rest pose as a Skeleton in the world, metres, Z up (module notes); the joints
    named in ``turning`` (default all; :func:`rotated_bones`) get rotation channels, the others none
    (a BVH's static joints, which the model leaves out as it does a file's)."""
    rig = armature_skeleton(obj)
    turn, scale, translation = _placement(obj, scene)
    offsets = scale * rig.offsets @ turn.T
    offsets[0] += translation
    channels = [c if turning is None or name in turning or j == 0 else ()
                for j, (name, c) in enumerate(zip(rig.names, rig.channels))]
    return Skeleton(rig.names, rig.parents, offsets, channels,
                    {j: scale * np.asarray(v) @ turn.T for j, v in rig.end_sites.items()}, up_axis="z",
                    metadata={"source": obj.name, "format": "blender armature"})


def rotated_bones(obj, actions) -> set[str]:
    """Names of the bones some of ``actions`` key a rotation of (through the slot animating ``obj``):
    the rig's rotating joints, as a file's channels say which of its joints rotate."""
    keyed = set()
    for action in actions:
        channels = slot_channels(action, action_slot(action, obj))
        if channels is not None:
            keyed |= {fc.data_path.split('"')[1] for fc in channels.fcurves
                      if fc.data_path.startswith('pose.bones["') and '"].rotation_' in fc.data_path}
    return keyed


def is_clip_action(action) -> bool:
    """Whether MotionTensor keyed ``action`` on one of its own armatures (a clip, a synthesis)."""
    return SKELETON_ID_PROPERTY in action


def _bones_keyed(channels) -> set[str]:
    return {fc.data_path.split('"')[1] for fc in channels.fcurves if fc.data_path.startswith('pose.bones["')}


def _made_for(action, obj, slot) -> bool:
    """Whether ``action`` through ``slot`` keys bones, all of them ``obj``'s."""
    channels = slot_channels(action, slot)
    if channels is None:
        return False
    keyed = _bones_keyed(channels)
    return bool(keyed) and keyed <= set(obj.data.bones.keys())


def _assigned_slots(obj) -> dict:
    """``{action pointer: slot}`` of the Actions ``obj`` plays: its active one and its NLA strips'."""
    animation = obj.animation_data
    if animation is None:
        return {}
    played = [(s.action, getattr(s, "action_slot", None)) for t in animation.nla_tracks for s in t.strips
              if s.action is not None]
    if animation.action is not None:
        played.append((animation.action, getattr(animation, "action_slot", None)))
    return {action.as_pointer(): slot for action, slot in played}


def action_slot(action, obj):
    """The slot of ``action`` that animates ``obj`` (None on legacy Actions): the one ``obj`` plays it
    through, else the one named after ``obj``, else the only object slot keying ``obj``'s bones."""
    if not _SLOTTED_ACTIONS:
        return None
    assigned = _assigned_slots(obj).get(action.as_pointer())
    if assigned is not None:
        return assigned
    slots = [s for s in action.slots if s.target_id_type in ('OBJECT', 'UNSPECIFIED')]
    named = next((s for s in slots if s.name_display == obj.name), None)
    if named is not None:
        return named
    fitting = [s for s in slots if _made_for(action, obj, s)]
    if len(fitting) == 1:
        return fitting[0]
    raise LookupError(f"Action {action.name!r} has {'no' if not fitting else len(fitting)} slots keying "
                      f"the bones of {obj.name!r}: play it on the armature first, so its slot is chosen")


def armature_actions(obj, names: str = "") -> list:
    """The Actions to add as ``obj``'s clips: ``""`` its active Action, ``"ALL"`` every Action made for
    it (its NLA strips' and any other keying only its bones; MotionTensor's own clips left out), else
    the comma-separated Action names, in that order."""
    animation = obj.animation_data
    text = names.strip()
    if not text:
        if animation is None or animation.action is None:
            raise LookupError(f"armature {obj.name!r} has no active Action: give the Actions by name, or ALL")
        return [animation.action]
    if text.upper() == "ALL":
        played = _assigned_slots(obj)
        found = [a for a in bpy.data.actions if not is_clip_action(a) and (
            a.as_pointer() in played or _keys_bones_of(a, obj))]
        if not found:
            raise LookupError(f"no Action keys the bones of armature {obj.name!r}")
        return found
    wanted = [n.strip() for n in text.split(",") if n.strip()]
    missing = [n for n in wanted if bpy.data.actions.get(n) is None]
    if missing:
        raise LookupError(f"there is no Action {', '.join(map(repr, missing))} (names are case-sensitive)")
    return [bpy.data.actions[n] for n in dict.fromkeys(wanted)]


def _keys_bones_of(action, obj) -> bool:
    if not _SLOTTED_ACTIONS:
        return action.id_root in ('OBJECT', None, '') and _made_for(action, obj, None)
    return any(_made_for(action, obj, s) for s in action.slots if s.target_id_type in ('OBJECT', 'UNSPECIFIED'))


def action_motion(obj, action, scene, skeleton: Skeleton | None = None) -> Motion:
    """``action`` on the armature ``obj`` as a Motion of :func:`world_skeleton` (module notes)."""
    slot = action_slot(action, obj)
    channels = slot_channels(action, slot)
    times = key_times(channels.fcurves) if channels is not None else np.empty(0)
    if len(times) < 2:
        raise ValueError(f"Action {action.name!r} keys no bone of {obj.name!r} on two frames or more")
    frames, step = sample_frames(times)
    rig = armature_skeleton(obj)
    local = rig_motion_from_action(obj, rig, action=action, slot=slot, frames=frames)
    turn, scale, translation = _placement(obj, scene)
    q = matrix_to_quat(turn)
    rotations = quat_multiply(quat_multiply(q, local.rotations), quat_conjugate(q))
    return Motion(skeleton or world_skeleton(obj, scene), fps=scene_rate(scene) / step,
                  root_translation=scale * local.root_translation @ turn.T + translation,
                  rotations=rotations, name=action.name)
