"""The source's motion on the target: the contacts the feet are held with, the core's retarget and
foot fix, what the animator sees of the feet, and the live path's rewrite of the target.

The core transfers the world-space bone orientations (:func:`~motion_tensor.retarget.retarget`);
the feet are then held where they land on the source's floor carried onto the rig
(:func:`~motion_tensor.retarget.feet.feet_on_floor`) with the source's contacts: a clip's
own, or for the synthesis target the model's cells weighted by the sliders, not the skating
output's (its own contacts only where a mode's weights sum to 0 and no share can be taken).
"""

from __future__ import annotations

import bpy
import numpy as np

from ...motion_tensor.errors import MotionTensorError
from ...motion_tensor.physics.contacts import blended_contacts, cell_contacts, find_floor, foot_contacts
from ...motion_tensor.quality import NEAR_FLOOR, motion_quality
from ...motion_tensor.retarget import floor_on_target, retarget
from ...motion_tensor.retarget.feet import feet_on_floor
from ..names import LIVE_RETARGET_PROPERTY, SKELETON_ID_PROPERTY
from .bone_maps import map_for, store_map
from .keying import key_retarget
from .targets import in_metres, metres_per_unit, target_skeleton

#: The model's tensor (by id, kept alive with it) -> its cells' foot contacts (one model is live at a time).
_contacts: dict = {}
#: What following the sliders onto the Retarget panel's rig derives once, while the rig's rest pose, the
#: source, the bone map and the units stand: key -> (rig skeleton, pairs, metres per unit).
_live_rigs: dict = {}


def synthesis_contacts(synthesis):
    """Contacts of a synthesis (:class:`..work.synthesis.Synthesis`): its model's cells weighted by its
    weights, on the model frames its keys play; None where they cannot be taken."""
    model = synthesis.model
    key = id(model.tensor)
    if key not in _contacts:
        _contacts.clear()
        _contacts[key] = (model.tensor, cell_contacts(model.tensor))  # the tensor kept: its id stays its own
    contacts = _contacts[key][1]
    # Key k plays the aligned clips' frame model_frames[k] (fractional when retimed or keyed at another
    # rate): it takes that frame's contacts.
    frames = np.rint(synthesis.model_frames).astype(np.int64)
    if len(frames) != synthesis.motion.n_frames or (len(frames) and frames.max() >= contacts.shape[-2]):
        return None
    try:
        return blended_contacts(contacts, model.weight_rows(synthesis.weights))[frames]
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
    scaled = in_metres(target_skeleton, metres_per_unit)
    result = retarget(motion, scaled, pairs)
    floor = find_floor(motion)
    on_target = floor_on_target(floor, motion, result)
    before = motion_quality(result, on_target) if measure else None
    after = before
    if fix_feet:
        result = feet_on_floor(motion, result, floor, foot_contacts(motion, floor) if contacts is None else contacts)
        after = motion_quality(result, on_target) if measure else None
    if scaled is not target_skeleton:
        result = result.copy(skeleton=target_skeleton, root_translation=result.root_translation / metres_per_unit)
    return result, before, after


#: Units a report names, by metres per unit: (length unit, unit for heights, metres per height unit).
_UNITS = ((1.0, "m", "cm", 0.01), (0.01, "cm", "cm", 0.01), (0.001, "mm", "mm", 0.001),
          (0.3048, "ft", "in", 0.0254), (0.0254, "in", "in", 0.0254))


def feet_summary(before, after, metres_per_unit: float = 1.0) -> str:
    """'toe speed near the floor 0.41 -> 0.18 m/s, lowest toe -3.8 -> 0.0 cm' (``before`` and ``after``
    are qualities in metres) in the rig's units, metres only when the rig is in metres; where the toes
    never come within 3 cm of the floor it says so instead of a speed."""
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


def _live_rig(scene, source, target, source_skeleton) -> tuple:
    """``(rig skeleton, pairs, metres per unit)`` the live path keys ``target`` with, derived on the first
    slider change and again only when the rig's rest pose (its skeleton, one object while that stands:
    :func:`.targets.target_skeleton`), the source, the bone map or the units change (the core's map then
    shown in the panel, as Retarget shows it)."""
    settings = scene.motion_tensor.retarget
    skeleton = target_skeleton(target)
    units = scene.unit_settings
    key = (skeleton, source.name, source.data.get(SKELETON_ID_PROPERTY), settings.map_source, settings.map_target,
           tuple((p.name, p.target_bone) for p in settings.bone_map), tuple(target.matrix_world.to_scale()),
           units.system, units.scale_length)
    if key not in _live_rigs:
        _live_rigs.clear()
        pairs, how = map_for(scene, source, target, source_skeleton, skeleton)
        if how is not None:
            store_map(scene, source, target, pairs, how)
        _live_rigs[key] = (skeleton, pairs, metres_per_unit(scene, target))
    return _live_rigs[key]


def follow(scene, synthesis) -> None:
    """The live path's retarget: key the freshly keyed ``synthesis`` on the Retarget panel's rig, its
    live Action rewritten in place (ValueError, LookupError: the Actions stay as they were).

    A generated Rigify rig is keyed on its controls (FK, or IK with the panel's Rigify IK) in closed
    form, the relation of its controls to its bones found on the first change.
    """
    settings = scene.motion_tensor
    target, source = settings.retarget.target, settings.target
    if target is None or source is None or target == source:
        return
    skeleton, pairs, units = _live_rig(scene, source, target, synthesis.motion.skeleton)
    result, _, _ = retargeted(synthesis.motion, skeleton, pairs, synthesis_contacts(synthesis),
                              settings.retarget.fix_feet, measure=False, metres_per_unit=units)
    shown = target.animation_data.action if target.animation_data else None
    action = shown if shown is not None and shown.get(LIVE_RETARGET_PROPERTY) == target.name else None
    action, _ = key_retarget(bpy.context.view_layer, target, result, pairs, f"{source.name} Live -> {target.name}",
                             action, settings.retarget.rigify_ik)
    action[LIVE_RETARGET_PROPERTY] = target.name
