"""The armatures of a retarget: the source MotionTensor made, the user's target, and the target's skeleton.

The target becomes a Skeleton whose rest pose is its bones' heads
(:func:`..bridge.rig_actions.armature_skeleton`).  A plain rig, Rigify's human metarig included,
is its bones but the metarig's face rig (the ``face`` bone and everything below it): it holds no
body joints, and with it below the head bone the head's top (its tail, which a Skeleton keeps only
as a leaf's end site) is lost, so the map would pair the source's head and upper neck with the
face rig's brow and temple chains instead of the head and neck bones.  A generated Rigify rig's
skeleton is its DEF bones (:mod:`.rigify`), because those follow constraints that would override keys.
"""

from __future__ import annotations

import weakref

import bpy
import numpy as np

from ...motion_tensor.skeleton import Skeleton
from ..bridge.armature import from_rest_pose
from ..bridge.rig_actions import armature_skeleton
from ..packed_model import has_model
from . import rigify
from .rigify_names import FACE

#: Rig skeleton -> (metres per unit, it in metres): the core keeps its retarget plans and foot rigs per
#: Skeleton, so a rig in other units must stay one Skeleton while the sliders move.
_in_metres: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def armature(name: str, role: str):
    """The armature object called ``name``; refused by name when missing or not an armature."""
    if not name:
        raise ValueError(f"no {role} armature given")
    obj = bpy.data.objects.get(name)
    if obj is None:
        raise LookupError(f"there is no object {name!r} ({role})")
    if obj.type != 'ARMATURE':
        raise ValueError(f"{role} {name!r} is a {obj.type.lower()} object, not an armature")
    return obj


def default_source(context) -> str:
    """The synthesis target, else the active clip's armature, else ''."""
    settings = context.scene.motion_tensor
    if settings.target is not None:
        return settings.target.name
    clips = settings.clips
    if 0 <= settings.active_clip_index < len(clips) and clips[settings.active_clip_index].armature:
        return clips[settings.active_clip_index].armature.name
    return ""


def source_of(operator, context):
    """The operator's source armature (default: :func:`default_source`)."""
    return armature(operator.source or default_source(context), "source")


def target_of(operator, context):
    """The operator's target armature (default: the Retarget panel's)."""
    chosen = context.scene.motion_tensor.retarget.target
    return armature(operator.target or (chosen.name if chosen is not None else ""), "target")


def is_synthesis(scene, source) -> bool:
    """Whether ``source`` is the synthesis target of the scene's model."""
    return source == scene.motion_tensor.target and has_model(scene)


def _body_bones(obj) -> list[str]:
    """A plain rig's bones that can take a body joint: all but a Rigify face rig's."""
    bones = obj.data.bones
    face = bones.get(FACE)
    left_out = set()
    if face is not None:
        left_out = {face.name, *(b.name for b in face.children_recursive)}
    return [b.name for b in bones if b.name not in left_out]


def target_skeleton(obj) -> Skeleton:
    """The target armature as a Skeleton (see the module notes), made once per rig and rest pose
    (:func:`..bridge.armature.from_rest_pose`)."""
    return from_rest_pose(obj, _body_skeleton)


def _body_skeleton(obj) -> Skeleton:
    if rigify.is_generated_rig(obj):
        deform, stand_ins = rigify.body_bones(obj)
        return armature_skeleton(obj, {n: n for n in deform}, stand_ins)
    return armature_skeleton(obj, {n: n for n in _body_bones(obj)})


def metres_per_unit(scene, obj) -> float:
    """Metres per unit of ``obj``'s armature space: its object scale times the scene's unit scale."""
    scale = float(np.mean(np.abs(np.array(obj.matrix_world.to_scale()))))
    return scale * (scene.unit_settings.scale_length if scene.unit_settings.system != 'NONE' else 1.0)


def in_metres(skeleton: Skeleton, metres_per_unit: float) -> Skeleton:
    """``skeleton`` with its lengths in metres (itself when they are; the same object for the same skeleton
    and units)."""
    if abs(metres_per_unit - 1.0) < 1e-9:
        return skeleton
    units, scaled = _in_metres.get(skeleton, (None, None))
    if units != metres_per_unit:
        scaled = Skeleton(skeleton.names, skeleton.parents, skeleton.offsets * metres_per_unit, skeleton.channels,
                          {j: np.asarray(v) * metres_per_unit for j, v in skeleton.end_sites.items()},
                          skeleton.up_axis, metadata=dict(skeleton.metadata))
        _in_metres[skeleton] = (metres_per_unit, scaled)
    return scaled


def playing_action(obj):
    """The Action ``obj`` shows: the active one, else the top NLA track's (after Push to NLA)."""
    animation = obj.animation_data
    if animation is None:
        return None
    if animation.action is not None:
        return animation.action
    strips = [strip for track in animation.nla_tracks if not track.mute for strip in track.strips
              if strip.action is not None]
    return strips[-1].action if strips else None
