"""The bone map: the core pairs the joints (:func:`~motion_tensor.retarget.find_bone_map`), the
Retarget panel shows and keeps the pairs for the source skeleton and target they were made for
(edited there, or loaded from a preset)."""

from __future__ import annotations

import bpy

from ...motion_tensor.retarget import find_bone_map
from ..bridge.armature import skeleton_of
from ..names import SKELETON_ID_PROPERTY


def _source_key(source) -> str:
    return source.data.get(SKELETON_ID_PROPERTY, "")


def stored_map(scene, source, target) -> dict | None:
    """The Retarget panel's map when it was made for this source skeleton and target, else None."""
    settings = scene.motion_tensor.retarget
    if not len(settings.bone_map) or settings.map_source != _source_key(source) \
            or settings.map_target != target.name:
        return None
    return {pair.name: pair.target_bone for pair in settings.bone_map if pair.target_bone}


def store_map(scene, source, target, pairs: dict, how: dict | None = None) -> None:
    """Show ``pairs`` in the Retarget panel, every source joint listed (unmapped ones empty)."""
    settings = scene.motion_tensor.retarget
    settings.bone_map.clear()
    for joint in skeleton_of(source).names:
        pair = settings.bone_map.add()
        pair.name = joint
        pair.target_bone = pairs.get(joint, "")
        pair.how = (how or {}).get(joint, "preset" if joint in pairs else "")
    settings.map_source = _source_key(source)
    settings.map_target = target.name


def found_map(source_skeleton, target_skeleton, target):
    """The core's bone map of the two rigs; refused when a landmark (a leg, an arm, the neck) has no
    partner, since the retargeted motion could not follow that limb."""
    found = find_bone_map(source_skeleton, target_skeleton)
    if found.unmapped_landmarks:
        raise ValueError(f"cannot map onto {target.name!r}: no partner for the landmarks "
                         f"{', '.join(found.unmapped_landmarks)} (edit the bone map or load a preset)")
    return found


def map_for(scene, source, target, source_skeleton, target_skeleton) -> tuple[dict, dict | None]:
    """``(pairs, how)``: the panel's map for these armatures, else the core's (``how`` then says how each
    pair was found, for :func:`store_map`; None for the panel's)."""
    pairs = stored_map(scene, source, target)
    if pairs is not None:
        return pairs, None
    found = found_map(source_skeleton, target_skeleton, target)
    return found.pairs, found.how


def source_of_map(scene):
    """The armature the panel's bone map was made for (its skeleton's fingerprint), or None."""
    fingerprint = scene.motion_tensor.retarget.map_source
    return next((o for o in bpy.data.objects if o.type == 'ARMATURE'
                 and o.data.get(SKELETON_ID_PROPERTY) == fingerprint), None)
