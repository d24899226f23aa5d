"""The user's armature as a retarget target: its skeleton, the bone map the panel shows, the keys.

The target becomes a Skeleton whose rest pose is its bones' heads
(:func:`.bridge.rig_skeleton`), the core pairs the joints
(:func:`~motion_tensor.retarget.find_bone_map`, or the map in the Retarget
panel, edited or loaded from a preset) and transfers the world-space bone
orientations (:func:`~motion_tensor.retarget.retarget`); the feet are then held
where they land on the source's floor carried onto the rig
(:func:`~motion_tensor.physics.contacts.fix_foot_skate`) with the source's contacts: a clip's own, or for the synthesis target the model's
cells weighted by the sliders, not the skating output's (its own contacts only
where a mode's weights sum to 0 and no share can be taken).  Only mapped bones
(and the root) are keyed, so the rig's other bones (face, twist, props) keep
whatever the user gave them.

A plain rig, Rigify's human metarig included, is keyed on the mapped bones
themselves.  The metarig's face rig (the ``face`` bone and everything below it)
is left out of its skeleton: it holds no body joints, and with it below the
head bone the head's top (its tail, which a Skeleton keeps only as a leaf's end
site) is lost, so the map would pair the source's head and upper neck with the
face rig's brow and temple chains instead of the head and neck bones.  A
generated Rigify rig's skeleton is its DEF bones and its keys go to its controls
(:mod:`.rigify`), because its DEF bones follow constraints that would override keys.
"""

from __future__ import annotations

import json

import bpy
import numpy as np

from . import rigify
from .packed_model import scene_model

#: Name of the Rigify face rig's top bone, left out of a metarig's skeleton.
_RIGIFY_FACE = "face"

_rigs: dict = {}
_contacts: dict = {}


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


def _body_bones(obj) -> list[str]:
    """A plain rig's bones that can take a body joint: all but a Rigify face rig's."""
    bones = obj.data.bones
    face = bones.get(_RIGIFY_FACE)
    left_out = set()
    if face is not None:
        left_out = {face.name, *(b.name for b in face.children_recursive)}
    return [b.name for b in bones if b.name not in left_out]


def rig_skeleton(obj):
    """The target armature as a Skeleton (see :func:`.bridge.rig_skeleton`), cached per rig."""
    from . import bridge
    bones = obj.data.bones
    heads = np.empty(3 * len(bones))
    bones.foreach_get("head_local", heads)
    key = (obj.name, obj.data.as_pointer(), len(bones), np.round(heads, 6).tobytes())
    if key not in _rigs:
        _rigs.clear()
        if rigify.is_generated_rig(obj):
            deform, stand_ins = rigify.body_bones(obj)
            _rigs[key] = bridge.rig_skeleton(obj, {n: n for n in deform}, stand_ins)
        else:
            _rigs[key] = bridge.rig_skeleton(obj, {n: n for n in _body_bones(obj)})
    return _rigs[key]


# --- the bone map ---------------------------------------------------------------------------------

def _source_key(source) -> str:
    from . import bridge
    return source.data.get(bridge.SKELETON_ID_PROPERTY, "")


def stored_map(scene, source, target) -> dict | None:
    """The Retarget panel's map when it was made for this source skeleton and target, else None."""
    settings = scene.motion_tensor.retarget
    if not len(settings.bone_map) or settings.map_source != _source_key(source) \
            or settings.map_target != target.name:
        return None
    return {pair.name: pair.target_bone for pair in settings.bone_map if pair.target_bone}


def store_map(scene, source, target, pairs: dict, how: dict | None = None) -> None:
    """Show ``pairs`` in the Retarget panel, every source joint listed (unmapped ones empty)."""
    from . import bridge
    settings = scene.motion_tensor.retarget
    settings.bone_map.clear()
    for joint in bridge.skeleton_of(source).names:
        pair = settings.bone_map.add()
        pair.name = joint
        pair.target_bone = pairs.get(joint, "")
        pair.how = (how or {}).get(joint, "preset" if joint in pairs else "")
    settings.map_source = _source_key(source)
    settings.map_target = target.name


def found_map(source_skeleton, target_skeleton, target):
    """The core's bone map of the two rigs; refused when a landmark (a leg, an arm, the neck) has no
    partner, since the retargeted motion could not follow that limb."""
    from ..motion_tensor.retarget import find_bone_map
    found = find_bone_map(source_skeleton, target_skeleton)
    if found.unmapped_landmarks:
        raise ValueError(f"cannot map onto {target.name!r}: no partner for the landmarks "
                         f"{', '.join(found.unmapped_landmarks)} (edit the bone map or load a preset)")
    return found


# --- contacts, the retargeted motion and its keys ----------------------------------------------------

def _recorded_weights(action, tensor):
    """The weight rows a synthesis keyed on ``action`` was made with (:data:`.bridge.WEIGHTS_PROPERTY`),
    or None when the Action holds none for ``tensor``'s labels."""
    from .bridge import WEIGHTS_PROPERTY
    try:
        recorded = json.loads(action[WEIGHTS_PROPERTY]) if action is not None and WEIGHTS_PROPERTY in action \
            else None
        if not isinstance(recorded, dict):
            return None
        return [[float(recorded.get(mode, {}).get(str(label), 0.0)) for label in tensor.labels[mode]]
                for mode in tensor.natural_modes]
    except (TypeError, ValueError, AttributeError):  # edited by hand: fall back to the sliders
        return None


def synthesis_contacts(scene, motion, action=None):
    """Contacts of the synthesis shown on the synthesis target: its model's cells, weighted, on the model
    frames its frames play (a blended timing's, the scene rate's); None where they cannot be taken.

    The weights are the motion's own, else those ``action`` (the target's, read back as ``motion``) was
    synthesized with, else the sliders'.
    """
    from ..motion_tensor.analysis import source_frames
    from ..motion_tensor.errors import MotionTensorError
    from ..motion_tensor.physics.contacts import blended_contacts, cell_contacts
    model = scene_model(scene)
    key = scene.motion_tensor.model_hash
    if key not in _contacts:
        _contacts.clear()
        _contacts[key] = cell_contacts(model.tensor)
    weights = motion.metadata.get("weights")
    if weights is not None:
        weights = model.weight_rows(weights)
    else:
        weights = _recorded_weights(action, model.tensor)
    if weights is None:
        rows = {}
        for item in scene.motion_tensor.weights:
            rows.setdefault(item.mode, []).append(item.weight)
        weights = [rows[mode] for mode in model.tensor.natural_modes]
    contacts = _contacts[key]
    # Frame k of the motion plays the aligned clips' frame source_frames[k] (fractional when retimed or
    # keyed at another rate): it takes that frame's contacts.
    frames = np.rint(source_frames(motion, model.tensor.fps)).astype(np.int64)
    if len(frames) != motion.n_frames or (len(frames) and frames.max() >= contacts.shape[-2]):
        return None
    try:
        return blended_contacts(contacts, weights)[frames]
    except MotionTensorError:  # a mode's weights sum to 0 (extrapolation): no share of cells to take
        return None


def retargeted(motion, target_skeleton, pairs: dict, contacts=None, fix_feet: bool = True,
               measure: bool = True, metres_per_unit: float = 1.0):
    """``(motion on the target, quality before the fix, after)``.

    The target walks on the source's floor (:func:`~motion_tensor.physics.contacts.find_floor`,
    carried onto the rig); the fix holds the feet with ``contacts`` (the source's, default found on
    it on that floor) besides the target's own.  The qualities are
    :func:`~motion_tensor.quality.motion_quality`'s against that floor, measured on the motion alone
    (never the fix's contacts), in metres; None without ``measure`` (the live path).  The fix and
    the measures work in metres: a rig in other units (``metres_per_unit``) is scaled for them.
    """
    from ..motion_tensor.physics.contacts import find_floor, fix_foot_skate, foot_contacts
    from ..motion_tensor.quality import motion_quality
    from ..motion_tensor.retarget import floor_on_target, retarget
    in_metres = _in_metres(target_skeleton, metres_per_unit)
    result = retarget(motion, in_metres, pairs)
    floor = find_floor(motion)
    on_target = floor_on_target(floor, motion, result)
    before = motion_quality(result, on_target) if measure else None
    after = before
    if fix_feet:
        result = fix_foot_skate(result, foot_contacts(motion, floor) if contacts is None else contacts,
                                floor=on_target)
        after = motion_quality(result, on_target) if measure else None
    if in_metres is not target_skeleton:
        result = result.copy(skeleton=target_skeleton, root_translation=result.root_translation / metres_per_unit)
    return result, before, after


def _in_metres(skeleton, metres_per_unit: float):
    """``skeleton`` with its lengths in metres (itself when they are)."""
    if abs(metres_per_unit - 1.0) < 1e-9:
        return skeleton
    from ..motion_tensor.skeleton import Skeleton
    return Skeleton(skeleton.names, skeleton.parents, skeleton.offsets * metres_per_unit, skeleton.channels,
                    {j: np.asarray(v) * metres_per_unit for j, v in skeleton.end_sites.items()},
                    skeleton.up_axis, metadata=dict(skeleton.metadata))


def metres_per_unit(scene, obj) -> float:
    """Metres per unit of ``obj``'s armature space: its object scale times the scene's unit scale."""
    scale = float(np.mean(np.abs(np.array(obj.matrix_world.to_scale()))))
    return scale * (scene.unit_settings.scale_length if scene.unit_settings.system != 'NONE' else 1.0)


#: Units a report names, by metres per unit: (length unit, unit for heights, metres per height unit).
_UNITS = ((1.0, "m", "cm", 0.01), (0.01, "cm", "cm", 0.01), (0.001, "mm", "mm", 0.001),
          (0.3048, "ft", "in", 0.0254), (0.0254, "in", "in", 0.0254))


def feet_summary(before, after, metres_per_unit: float = 1.0) -> str:
    """'toe speed near the floor 0.41 -> 0.18 m/s, lowest toe -3.8 -> 0.0 cm' (``before`` and ``after``
    are qualities in metres) in the rig's units, metres only when the rig is in metres; where the toes
    never come within 3 cm of the floor it says so instead of a speed."""
    from ..motion_tensor.quality import NEAR_FLOOR
    unit, height_unit, height_metres = next(
        ((u, h, m) for k, u, h, m in _UNITS if abs(metres_per_unit / k - 1.0) < 1e-6),
        ("units", "units", metres_per_unit))
    speed_metres = metres_per_unit if unit == "units" else next(k for k, u, *_ in _UNITS if u == unit)

    def speed(quality):
        if quality.toe_speed_low is None:
            return f"none (toes never within {NEAR_FLOOR / height_metres:.3g} {height_unit} of the floor)"
        return f"{quality.toe_speed_low / speed_metres:.2f} {unit}/s"

    def height(quality):
        return "n/a" if quality.min_toe_height is None else f"{quality.min_toe_height / height_metres:.1f}"

    if before.min_toe_height is None and after.min_toe_height is None:
        return "no toes found to measure the feet"
    return (f"toe speed near the floor {speed(before)} -> {speed(after)}, lowest toe {height(before)} -> "
            f"{height(after)} {height_unit}")


def write_keys(view_layer, target, result, pairs: dict, name: str, action=None, progress=None):
    """Key the retargeted ``result`` (mapped joints and the root) on ``target``: ``(Action, one line
    saying which bones took the keys and why)``."""
    from . import bridge
    skeleton = result.skeleton
    keyed = set(pairs.values()) | {skeleton.names[0]}
    joints = [n for n in skeleton.names if n in keyed]
    if rigify.is_generated_rig(target):
        keys = rigify.solve(view_layer, target, result, joints, progress)
        return rigify.write_keys(target, keys, result.fps, action, name), rigify.summary(keys)
    action = bridge.write_rig_action(target, result, {n: n for n in joints}, action=action, name=name)
    return action, f"keys on its {len(joints)} mapped bones"
