"""F-curves: where an Action's curves live (slotted or legacy), and keys written and read in bulk.

Every Action is keyed on every frame from :data:`~..scene_change.FRAME_START` with linear
interpolation, written in bulk: a new F-curve's keys are its sample points (one raw
``foreach_set``) turned into keyframes by Blender (``convert_to_keyframes``); rewriting the same
layout sets ``co`` in place.  Blender 4.4+ actions are slotted: every clip uses the slot
:data:`~..names.SLOT_NAME`, so assigning another clip's Action to an armature picks its slot by
itself.  Blender 4.2 gets legacy ``Action.fcurves`` (5.0 has none).
"""

from __future__ import annotations

import bpy
import numpy as np

from ..names import CURVE_GROUP, FPS_PROPERTY, SLOT_NAME
from ..scene_change import FRAME_START

_SLOTTED_ACTIONS = bpy.app.version >= (4, 4, 0)
_LINEAR = bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items["LINEAR"].value
_AUTO_SMOOTHING = {item.identifier: item.value for item in
                   bpy.types.FCurve.bl_rna.properties["auto_smoothing"].enum_items}


def action_channels(action, create: bool = False):
    """Where ``action``'s F-curves live: its :data:`SLOT_NAME` channelbag (4.4+) or the action.

    Returns ``(channels, slot)``: ``channels`` has ``fcurves`` (and ``groups``);
    ``slot`` is ``None`` on legacy actions.  With ``create=False`` a slotted
    action without that slot gives ``(None, None)``.
    """
    if not _SLOTTED_ACTIONS:
        return action, None
    slot = next((s for s in action.slots if s.name_display == SLOT_NAME), None)
    if slot is None:
        if not create:
            return None, None
        slot = action.slots.new(id_type='OBJECT', name=SLOT_NAME)
    if not action.layers:
        if not create:
            return None, slot
        action.layers.new("Layer")
    layer = action.layers[0]
    if not layer.strips:
        if not create:
            return None, slot
        layer.strips.new(type='KEYFRAME')
    return layer.strips[0].channelbag(slot, ensure=create), slot


def bone_path(name: str, prop: str) -> str:
    """The data path of a pose bone's property."""
    return f'pose.bones["{bpy.utils.escape_identifier(name)}"].{prop}'


def _user_smoothing() -> int:
    return _AUTO_SMOOTHING[bpy.context.preferences.edit.fcurve_new_auto_smoothing]


def make_fcurve(channels, data_path: str, index: int, group_name: str, keys: np.ndarray):
    """A new F-curve holding ``keys`` (N, 2) = (frame, value), linear, written in bulk.

    ``channels`` is an Action (legacy) or a channelbag (see :func:`action_channels`).
    The frames must be the whole frames ``keys[0, 0]`` to ``keys[0, 0] + N - 1``
    (see :func:`_new_linear_fcurve`).
    """
    fcurve = _new_linear_fcurve(channels, data_path, index, group_name, keys)
    settings = np.empty(len(channels.fcurves), dtype=np.int32)
    channels.fcurves.foreach_get("auto_smoothing", settings)
    position = [fc.as_pointer() for fc in channels.fcurves].index(fcurve.as_pointer())
    settings[position] = _user_smoothing()
    channels.fcurves.foreach_set("auto_smoothing", settings)  # no update: handles stay as made
    return fcurve


def _new_linear_fcurve(channels, data_path: str, index: int, group_name: str, keys: np.ndarray):
    """:func:`make_fcurve`'s curve, left with auto-smoothing ``'NONE'``.

    The keys are written as the curve's sample points, in one raw copy, and
    Blender's ``convert_to_keyframes`` makes them linear keyframes on the
    whole frames from ``keys[0, 0]`` and computes their handles, in C.
    Auto-smoothing only shapes Bezier handles and is the costly part of the
    conversion: callers set the curves' own setting back afterwards with
    ``foreach_set`` (no update, so the handles stay as made), which later
    edits then use.
    """
    start = int(keys[0, 0]) if len(keys) else FRAME_START
    if not np.array_equal(keys[:, 0], start + np.arange(len(keys))):
        raise ValueError(f"F-curve {data_path}[{index}]: key frames must be the whole frames "
                         f"{start}, {start + 1}, ... in order")
    if _SLOTTED_ACTIONS:
        fcurve = channels.fcurves.new(data_path, index=index)
        group = channels.groups.get(group_name) or channels.groups.new(group_name)
        fcurve.group = group
    else:
        fcurve = channels.fcurves.new(data_path, index=index, action_group=group_name)
    fcurve.auto_smoothing = 'NONE'
    if len(keys):
        fcurve.keyframe_points.add(1)  # convert_to_samples samples the keyframes there are
        fcurve.convert_to_samples(start, start + len(keys))
        fcurve.sampled_points.foreach_set("co", np.ascontiguousarray(keys, dtype=np.float32).ravel())
        fcurve.convert_to_keyframes(start, start + len(keys))
    return fcurve


def rewrite_keys(fcurve, keys: np.ndarray) -> None:
    """``keys`` (N, 2), frames increasing, as ``fcurve``'s N linear keys, in place (e.g. every slider move).

    Keys are added or cleared to make N (clearing is one C call; removing the surplus one by one costs
    a call per key), and then all made linear; the same count keeps the keys' interpolation (linear
    as written: a slider's move sets ``co`` alone).  No ``fcurve.update()``: with frames in order it
    would only recompute the Bezier handles, which linear keys do not use and Blender's editors
    recompute when they make keys Bezier or move them.
    """
    points = fcurve.keyframe_points
    resized = len(points) != len(keys)
    if len(points) > len(keys):
        points.clear()
    if len(points) < len(keys):
        points.add(len(keys) - len(points))
    points.foreach_set("co", np.ascontiguousarray(keys, dtype=np.float32).ravel())
    if resized:
        points.foreach_set("interpolation", np.full(len(keys), _LINEAR, dtype=np.int32))


def frame_keys(n_frames: int, frames: np.ndarray | None = None) -> np.ndarray:
    """A float32 ``(F, 2)`` key buffer whose frame column holds ``frames`` (default the whole frames
    from :data:`FRAME_START`)."""
    keys = np.empty((n_frames, 2), dtype=np.float32)
    keys[:, 0] = FRAME_START + np.arange(n_frames) if frames is None else frames
    return keys


def key_curve(action, data_path: str, values: np.ndarray) -> None:
    """Key ``values`` (F,) on the frames from :data:`FRAME_START` as ``action``'s curve ``data_path``
    (a custom property's, e.g.): rewritten in place, or made in the group :data:`~..names.CURVE_GROUP`."""
    channels, _ = action_channels(action, create=True)
    keys = frame_keys(len(values))
    keys[:, 1] = values
    fcurve = channels.fcurves.find(data_path)
    if fcurve is None:
        make_fcurve(channels, data_path, 0, CURVE_GROUP, keys)
    else:
        rewrite_keys(fcurve, keys)


def remove_curve(action, data_path: str) -> None:
    """Remove ``action``'s curve ``data_path`` when it has one."""
    channels, _ = action_channels(action)
    stale = None if channels is None else channels.fcurves.find(data_path)
    if stale is not None:
        channels.fcurves.remove(stale)


def write_curves(obj, action, name: str, layout, values, n_frames: int, progress=None, frames=None):
    """Key ``values`` (an ``(F,)`` array per F-curve of ``layout``, ``(data_path, index, group)``) on
    ``action`` (new when ``None``) and assign the Action to ``obj``.

    Each curve's keys go through one float32 (F, 2) buffer whose frame column is written once: the
    whole frames from :data:`FRAME_START`, or ``frames`` (F,) increasing (a clip's captured frames at
    their times, fractional), linear either way.  The Action gets a manual frame range, its first key
    to its last, and a fake user (clips must outlive being unassigned).

    An Action holding the layout's curves is rewritten in place, the one way every Action is rewritten
    (a slider's every move on the synthesis target and on the user's rig): its curves and groups kept,
    their keys overwritten (resized when the key count changed: a timing blend's duration moving with
    a slider), custom-property curves keyed after the layout's (a synthesis' estimated error) kept.
    """
    keys = frame_keys(n_frames, frames)
    whole = frames is None
    created = action is None
    if created:
        action = bpy.data.actions.new(name)
        action.use_fake_user = True
        if not _SLOTTED_ACTIONS:
            action.id_root = 'OBJECT'
    try:
        channels, slot = action_channels(action, create=True)
        # Blender files a new curve of an existing group with that group's curves, so the curves may
        # stand in another order than the layout's (a rig's switch keyed on a bone also turned).
        fcurves = list(channels.fcurves)
        extra = fcurves[len(layout):]
        if all(fc.data_path.startswith('["') for fc in extra) and not any(p.startswith('["') for p, _, _ in layout):
            fcurves = fcurves[:len(layout)]  # custom-property curves keyed after the bones' stay
        by_channel = {(fc.data_path, fc.array_index): fc for fc in fcurves}
        in_place = len(by_channel) == len(fcurves) == len(layout) and all((p, i) in by_channel for p, i, _ in layout)
        if not in_place:
            channels.fcurves.clear()
            for group in list(channels.groups):
                channels.groups.remove(group)
        for done, ((path, index, group), curve_values) in enumerate(zip(layout, values), 1):
            keys[:, 1] = curve_values
            if whole and not in_place:
                _new_linear_fcurve(channels, path, index, group, keys)
            else:  # convert_to_keyframes makes whole frames only: fractional keys go in as they are
                fcurve = by_channel[path, index] if in_place else _new_linear_fcurve(channels, path, index, group,
                                                                                     keys[:0])
                rewrite_keys(fcurve, keys)
                if not whole:  # handles for keys added at any time (a slider's whole frames skip it)
                    fcurve.update()
            if progress is not None:
                progress(done / len(layout))
        if not in_place:  # the channels hold only the new curves: give them the user's smoothing
            channels.fcurves.foreach_set("auto_smoothing", np.full(len(layout), _user_smoothing(), np.int32))
        start = float(keys[0, 0]) if n_frames else FRAME_START
        end = max(float(keys[-1, 0]) if n_frames else FRAME_START, start + 1.0)
        if not action.use_frame_range or tuple(action.frame_range) != (start, end):
            action.use_frame_range = True
            action.frame_start, action.frame_end = start, end
        animation = obj.animation_data or obj.animation_data_create()
        # Assigned only when it is not (assigning rebuilds the scene's relations), and re-evaluated:
        # foreach_set bypasses RNA updates (tagging the object is not reliable on Blender 4.2).
        if animation.action != action:
            animation.action = action
        if slot is not None and animation.action_slot != slot:
            animation.action_slot = slot
        if in_place:
            action.update_tag(refresh={'TIME'})
    except BaseException:
        if created:
            bpy.data.actions.remove(action)
        raise
    return action


def write_object_curves(obj, curves, fps: float, action=None, name: str | None = None):
    """Key arbitrary properties of any object (e.g. an Empty's location and custom properties).

    ``curves`` lists ``(data_path, index, group, values (F,))``, one F-curve each, keyed on the
    frames from :data:`FRAME_START`; ``fps`` is stored on the Action (:data:`~..names.FPS_PROPERTY`);
    ``action`` is rewritten when given, else a new one called ``name`` (default the object's).
    """
    layout = [(path, index, group) for path, index, group, _ in curves]
    values = [np.asarray(v, dtype=float) for *_, v in curves]
    action = write_curves(obj, action, name or obj.name, layout, values, len(values[0]))
    action[FPS_PROPERTY] = fps
    return action


def slot_channels(action, slot):
    """The channels (``fcurves``) of ``action`` that animate through ``slot`` (4.4+: the first strip
    holding a channelbag for it, None when none does; legacy actions: the action, ``slot`` None)."""
    if not _SLOTTED_ACTIONS:
        return action
    return next((bag for layer in action.layers for strip in layer.strips
                 if (bag := strip.channelbag(slot)) is not None), None)


def action_curves(obj, action, slot=None) -> tuple[object, dict, np.ndarray]:
    """``(action, {(data_path, index): F-curve}, whole frames of its range)``; default: ``obj``'s.

    The curves are those of the slot :data:`SLOT_NAME` (every Action MotionTensor keys), or of
    ``slot`` when given (a user's Action, 4.4+).
    """
    if action is None:
        action = obj.animation_data.action if obj.animation_data else None
        if action is None:
            raise ValueError(f"armature {obj.name!r} has no Action assigned")
    channels = action_channels(action)[0] if slot is None else slot_channels(action, slot)
    curves = {} if channels is None else {(fc.data_path, fc.array_index): fc for fc in channels.fcurves}
    if not curves:
        slot_name = SLOT_NAME if slot is None else slot.name_display
        raise ValueError(f"action {action.name!r} has no F-curves for slot {slot_name!r}")
    start, end = action.frame_range
    return action, curves, np.arange(int(round(start)), int(round(end)) + 1, dtype=float)


def sampled(curves: dict, frames: np.ndarray, path: str, size: int, default) -> np.ndarray | None:
    """``(F, size)`` values of the F-curves ``(path, 0 .. size-1)`` at ``frames`` (their keys when they
    are on those frames, else the curves evaluated there; ``default`` where a component has no
    curve), or None when none of them exists."""
    found = [curves.get((path, i)) for i in range(size)]
    if not any(found):
        return None
    out = np.repeat(np.asarray(default, dtype=float)[None], len(frames), axis=0)
    for i, fcurve in enumerate(found):
        if fcurve is not None and len(fcurve.keyframe_points):
            co = np.empty(2 * len(fcurve.keyframe_points), dtype=np.float32)
            fcurve.keyframe_points.foreach_get("co", co)
            if len(co) == 2 * len(frames) and np.allclose(co[0::2], frames, rtol=0.0, atol=1e-3):
                out[:, i] = co[1::2]  # a key on every frame sampled (every Action MotionTensor keys)
            else:  # keys between the frames (a simplified FBX bake, hand keys): the curve as Blender plays it
                out[:, i] = [fcurve.evaluate(frame) for frame in frames]
    return out
