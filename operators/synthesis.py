"""Synthesis: the sliders' weights, the live path that rewrites the target as they move, Synthesize.

The sliders are ``scene.motion_tensor.weights`` (one per entry of a natural
mode); :func:`synthesize_to` turns them into a motion of the scene's model at
the Model panel's ranks and keys it on the target armature at the scene's
frame rate (resampled when that is not the model's, so that it plays at its
speed), with its estimated error per keyed frame (leave-one-out,
:func:`estimated_error`) as the target's custom property
:data:`CONFIDENCE_PROPERTY` (an F-curve in the same Action, for the Graph
Editor) and its mean and maximum in the scene state (for the Synthesis panel).  With Live on, the update callbacks of
:mod:`.state` call :func:`synthesis_settings_changed` on every slider or rank
change, which rewrites the target's live Action in place, the estimated
error's F-curve included.  Every synthesis also measures what the animator sees in the motion as
keyed (:func:`show_quality`: max pop, toe speed near the floor, lowest toe, against the model's
roughest clip) for the Synthesis panel's quality line.  The core and :mod:`.bridge` are imported
inside the functions that need them, so registering the extension stays cheap.
"""

from __future__ import annotations

import json

import bpy
import numpy as np
from bpy.props import BoolProperty, StringProperty

from .packed_model import (NeedsModel, has_model, label_value, leave_one_out_errors, scene_model,
                           update_statistics, working_model)
from .render import display_armature
from .retarget import follow_synthesis
from .scene_change import EXTEND_SCENE_RANGE, SceneChange, fit_scene_range

#: Action custom property marking the Action the live sliders rewrite.
LIVE_PROPERTY = "motion_tensor_live"
#: Action custom property marking the Action Build and Load Model show on a target (rewritten by the next).
RESULT_PROPERTY = "motion_tensor_result"
#: Custom property of the synthesis target keyed with the estimated error per frame (degrees).
CONFIDENCE_PROPERTY = "motion_tensor_confidence"


# --- sliders -------------------------------------------------------------------------------------

def weights_of(scene, model=None) -> dict:
    """``{mode: {label: weight}}`` from the sliders, labels as the model spells them."""
    model = model or scene_model(scene)
    weights: dict = {}
    for item in scene.motion_tensor.weights:
        weights.setdefault(item.mode, {})[label_value(model, item.mode, item.label)] = item.weight
    return weights


def _weight(mode: str, label, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise ValueError(f"weights: {mode} {label} must be a finite number, got {json.dumps(value)[:40]}")
    return float(value)


def parse_weights(scene, text: str) -> dict:
    """``{mode: {label: weight}}`` from the Synthesize operator's JSON, checked against the sliders.

    Per mode either ``{label: weight}`` (entries not given get 0) or a list
    with one weight per entry, in the sliders' order (as the core accepts).
    """
    try:
        given = json.loads(text)
    except ValueError as error:
        raise ValueError(f"weights are not valid JSON ({error}); expected e.g. "
                         '{"style": {"grabHighR": 0.5, "depositFloorR": 0.5}}') from None
    if not isinstance(given, dict):
        raise ValueError("weights: expected a JSON object of modes, e.g. {\"style\": [0.5, 0.5]}")
    labels: dict[str, list[str]] = {}
    for item in scene.motion_tensor.weights:
        labels.setdefault(item.mode, []).append(item.label)
    unknown = sorted(set(given) - set(labels))
    if unknown:
        raise LookupError(f"weights name modes {unknown}; the model's natural modes are {sorted(labels)}")
    weights = {}
    for mode, entries in given.items():
        if isinstance(entries, list) and len(entries) == len(labels[mode]):
            entries = dict(zip(labels[mode], entries))
        if not isinstance(entries, dict):
            raise ValueError(f"weights for {mode}: expected {{label: weight}} or a list of "
                             f"{len(labels[mode])} weights ({', '.join(labels[mode])}), "
                             f"got {json.dumps(entries)[:40]}")
        extra = sorted(set(map(str, entries)) - set(labels[mode]))
        if extra:
            raise LookupError(f"{mode} has no entries {extra}; it has {labels[mode]}")
        weights[mode] = {str(label): _weight(mode, label, value) for label, value in entries.items()}
    return weights


def set_weights(scene, weights: dict) -> None:
    """Set sliders from ``{mode: {label: weight}}`` (:func:`parse_weights`); entries not given get 0."""
    for item in scene.motion_tensor.weights:
        if item.mode in weights:
            # Through the ID property, so that a live target is rewritten once, not per slider.
            item["weight"] = weights[item.mode].get(item.label, 0.0)


def zero_modes(weights: dict) -> list[str]:
    """Modes whose weights are all 0: their synthesis would be the zero vector, i.e. the rest pose."""
    return [mode for mode, entries in weights.items() if entries and all(abs(w) < 1e-12 for w in entries.values())]


def weights_name(weights: dict) -> str:
    """A short Action name saying what was blended, mode by mode.

    E.g. ``"Synth bd | grabHighR 50% depositFloorR 50% | repetition mean"``:
    a one-hot mode gives its entry, equal weights give ``"<mode> mean"``,
    modes with a single entry are left out.  The exact weights are stored on
    the Action as JSON (:data:`.bridge.WEIGHTS_PROPERTY`).
    """
    parts = []
    for mode, entries in weights.items():
        if len(entries) < 2:
            continue
        values = np.array(list(entries.values()), dtype=float)
        chosen = [(label, w) for label, w in entries.items() if abs(w) > 1e-9]
        if np.allclose(values, 1.0 / len(values)):
            parts.append(f"{mode} mean")
        elif len(chosen) == 1 and abs(chosen[0][1] - 1.0) < 1e-9:
            parts.append(str(chosen[0][0]))
        else:
            parts.append(" ".join(f"{label} {100 * w:.0f}%" for label, w in chosen))
    return "Synth " + " | ".join(parts)


# --- the target and the live path ---------------------------------------------------------------

def ensure_target(context, model):
    """The scene's synthesis target, made when none is set (or it was built for another skeleton)."""
    from . import bridge
    settings = context.scene.motion_tensor
    # Every synthesis is shown on one armature with the reference clip's bone lengths.
    skeleton = model.tensor.reference_skeleton
    target = settings.target
    if target is not None and target.data.get(bridge.SKELETON_ID_PROPERTY) == bridge.skeleton_fingerprint(skeleton):
        return target
    settings.target = display_armature(context, "synthesis", skeleton)
    return settings.target


def synthesize_to(scene, target, action=None, name: str | None = None):
    """Synthesize the sliders' motion on ``target`` at the scene's frame rate
    (:func:`synthesis_at_scene_rate`): rewrite ``action`` in place, or make a new one.  Returns the
    Action and the motion as keyed."""
    from . import bridge
    model = working_model(scene)
    weights = weights_of(scene, model)
    zero = zero_modes(weights)
    if zero:
        raise ValueError(f"all {' and '.join(zero)} weights are 0, which gives no motion (every joint at "
                         "its rest pose); give at least one entry of each mode a weight")
    motion = synthesis_at_scene_rate(scene, model, weights)
    # An existing Action with the same F-curves gets new key values in place (the live slider path).
    shown = target.animation_data.action if target.animation_data else None
    if action is None or action != shown or not bridge.overwrite_action_values(target, motion, action):
        action = bridge.write_action(target, motion, action=action, name=name or weights_name(weights))
    action[bridge.WEIGHTS_PROPERTY] = json.dumps({m: {str(k): v for k, v in e.items()} for m, e in weights.items()})
    _show_estimated_error(scene, model, weights, target, action, motion)
    show_quality(scene, motion)
    return action, motion


def synthesis_at_scene_rate(scene, model, weights: dict):
    """``model``'s synthesis of ``weights`` on its reference skeleton, with the blended timing when Blend
    Timing is on, at the scene's frame rate (:func:`.bridge.at_scene_rate`), so that it plays at its speed
    there."""
    from . import bridge
    # Models from files written before timing blends keep no warping paths: the reference's timing.
    timing = scene.motion_tensor.blend_timing and model.tensor.warp_times is not None
    motion = model.synthesize(weights, skeleton=model.tensor.reference_skeleton, timing=timing)
    return bridge.at_scene_rate(motion, scene)


def estimated_error(scene, model, weights: dict, motion):
    """The estimated error (degrees) of each frame of ``motion``, ``model``'s synthesis of ``weights``.

    :func:`motion_tensor.analysis.confidence` from the model's cached
    leave-one-out errors, on the model frames the motion's frames play
    (:func:`motion_tensor.analysis.source_frames`: fractional ones for a
    timing blend or a scene rate other than the model's).
    """
    from ..motion_tensor.analysis import confidence, source_frames
    return confidence(model, weights, leave_one_out_errors(scene, model),
                      frame_positions=source_frames(motion, model.tensor.fps))


def key_estimated_error(scene, target, action, curve) -> None:
    """Key ``curve`` as the target's custom property :data:`CONFIDENCE_PROPERTY` in ``action``; its summary
    goes to the Synthesis panel.  The F-curve is rewritten in place (made when ``action`` has none)."""
    from . import bridge
    if CONFIDENCE_PROPERTY not in target:
        target[CONFIDENCE_PROPERTY] = float(curve[0])
    channels, _ = bridge.action_channels(action, create=True)
    path = f'["{CONFIDENCE_PROPERTY}"]'
    keys = np.empty((len(curve), 2), dtype=np.float32)
    keys[:, 0] = bridge.FRAME_START + np.arange(len(curve))
    keys[:, 1] = curve
    fcurve = channels.fcurves.find(path)
    if fcurve is None:
        bridge.make_fcurve(channels, path, 0, "MotionTensor", keys)
    else:
        bridge.rewrite_keys(fcurve, keys)
    settings = scene.motion_tensor
    settings.reliability_frames = len(curve)
    settings.reliability_mean, settings.reliability_max = float(curve.mean()), float(curve.max())
    settings.reliability_note = ""


def _show_estimated_error(scene, model, weights: dict, target, action, motion) -> None:
    """The estimated error of ``motion`` keyed on ``target`` (:func:`key_estimated_error`), or why there is none."""
    from . import bridge
    from ..motion_tensor.errors import MotionTensorError
    try:
        curve = estimated_error(scene, model, weights, motion)
    except MotionTensorError as error:   # e.g. no mode with several entries to leave out
        settings = scene.motion_tensor
        settings.reliability_frames, settings.reliability_note = 0, str(error)
        channels, _ = bridge.action_channels(action)
        stale = None if channels is None else channels.fcurves.find(f'["{CONFIDENCE_PROPERTY}"]')
        if stale is not None:
            channels.fcurves.remove(stale)
        return
    key_estimated_error(scene, target, action, curve)


# --- what the animator sees: the target's quality against its clips' ---------------------------

#: A blend is rougher than its clips when it turns a joint faster than this times the fastest clip
#: (issue 21's bound for blends) ...
POP_MARGIN = 1.2
#: ... its 99th-percentile pop is above the roughest clip's, or its jerk above this times the
#: roughest clip's (the bound for smooth warping).
JERK_MARGIN = 2.0


def _figure(value) -> float:
    """A quality figure as the scene stores it: NaN for a measure the rig does not have ("n/a")."""
    return float("nan") if value is None else float(value)


def clips_quality(scene) -> tuple[float, float, float]:
    """The roughest of the scene model's clips as the target would show each (its cell at full rank,
    one-hot weights, the scene's rate and Blend Timing): largest max pop, p99 pop and mean jerk.

    Measured once per model, rate and Blend Timing (~1-4 ms a cell) and kept in the scene with what
    they were measured for, so that reopening the file does not measure them again; a clip shown on
    the target has exactly the figures it contributes here."""
    from ..motion_tensor.quality import motion_quality
    from . import bridge
    settings = scene.motion_tensor
    measured_for = f"{settings.model_hash} at {bridge.scene_rate(scene):.9g} fps, timing {settings.blend_timing}"
    if settings.clips_quality_of != measured_for:
        model = scene_model(scene)
        tensor = model.tensor
        qualities = []
        for index in zip(*np.nonzero(tensor.observed)):   # imputed cells are no clip
            labels = tensor.cell_labels(index)
            weights = {mode: {label: float(label == labels[mode]) for label in tensor.labels[mode]}
                       for mode in tensor.natural_modes}
            qualities.append(motion_quality(synthesis_at_scene_rate(scene, model, weights)))
        settings.clips_max_pop, settings.clips_p99_pop, settings.clips_jerk = (
            max((_figure(getattr(q, name)) for q in qualities), default=float("nan"))
            for name in ("max_pop", "p99_pop", "mean_jerk"))
        settings.clips_quality_of = measured_for
    return settings.clips_max_pop, settings.clips_p99_pop, settings.clips_jerk


def show_quality(scene, motion) -> None:
    """:func:`motion_tensor.motion_quality` of ``motion`` as keyed on the target, and the roughest clip's
    figures (:func:`clips_quality`), stored for the Synthesis panel (:func:`rougher_than_clips`)."""
    from ..motion_tensor.quality import motion_quality
    quality = motion_quality(motion)
    settings = scene.motion_tensor
    settings.quality_frames = motion.n_frames
    settings.quality_max_pop, settings.quality_p99_pop = _figure(quality.max_pop), _figure(quality.p99_pop)
    settings.quality_jerk = _figure(quality.mean_jerk)
    settings.quality_toe_speed = _figure(quality.toe_speed_low)
    settings.quality_lowest_toe = _figure(quality.min_toe_height)
    clips_quality(scene)


def scene_length(scene, metres: float, per: str = "") -> str:
    """A length (``per=""``), speed (``"/s"``) or jerk (``"/s³"``) of the core's metres as the scene
    shows lengths: cm and m/s in a metric scene at scale 1, else in Blender's display of the scene's
    unit system (Blender units where it has none); "n/a" for NaN."""
    if np.isnan(metres):
        return "n/a"
    units = scene.unit_settings
    if units.system == 'METRIC' and units.scale_length == 1.0:
        return f"{100 * metres:.1f} cm" if not per else f"{metres:.{2 if per == '/s' else 0}f} m{per}"
    if units.system == 'NONE':
        return f"{metres:.3g} BU{per}"
    return bpy.utils.units.to_string(units.system, 'LENGTH', metres * units.scale_length,
                                     precision=3).strip() + per


def quality_line(scene) -> str:
    """The target's quality in one line: "Max pop 4.9°/frame, toe speed near floor 0.23 m/s,
    lowest toe -0.2 cm" ('' before the first synthesis)."""
    settings = scene.motion_tensor
    if not settings.quality_frames:
        return ""
    pop = "n/a" if np.isnan(settings.quality_max_pop) else f"{settings.quality_max_pop:.1f}°/frame"
    return (f"Max pop {pop}, toe speed near floor {scene_length(scene, settings.quality_toe_speed, '/s')}, "
            f"lowest toe {scene_length(scene, settings.quality_lowest_toe)}")


def rougher_than_clips(scene) -> list[str]:
    """How the target is rougher than the model's roughest clip, in words (empty: it is not): a joint
    turning more than :data:`POP_MARGIN` times faster than in any clip, a 99th-percentile pop above
    every clip's, or a jerk above :data:`JERK_MARGIN` times every clip's."""
    settings = scene.motion_tensor
    if not settings.quality_frames:
        return []
    rougher = []
    if settings.quality_max_pop > POP_MARGIN * settings.clips_max_pop:
        rougher.append(f"max pop {settings.quality_max_pop:.1f}°/frame (clips ≤ {settings.clips_max_pop:.1f})")
    if settings.quality_p99_pop > settings.clips_p99_pop:
        rougher.append(f"p99 pop {settings.quality_p99_pop:.1f}°/frame (clips ≤ {settings.clips_p99_pop:.1f})")
    if settings.quality_jerk > JERK_MARGIN * settings.clips_jerk:
        rougher.append(f"jerk {scene_length(scene, settings.quality_jerk, '/s³')} "
                       f"(clips ≤ {scene_length(scene, settings.clips_jerk, '/s³')})")
    return rougher


def show_result(context, model):
    """After Build or Load Model: the target shows the new model's motion at once.

    With Live on, the live Action is rewritten (frame count included); else
    the Action the previous Build or Load showed on this target is rewritten
    and renamed, so rebuilding never piles up Actions.
    """
    scene = context.scene
    target = ensure_target(context, model)
    if scene.motion_tensor.live:
        action, _ = synthesize_to(scene, target, action=_live_action(target), name="MotionTensor Live")
        action[LIVE_PROPERTY] = target.name
        return target, action
    previous = next((a for a in bpy.data.actions if a.get(RESULT_PROPERTY) == target.name), None)
    action, _ = synthesize_to(scene, target, action=previous)
    action[RESULT_PROPERTY] = target.name
    action.name = weights_name(weights_of(scene, model))
    return target, action


def _same_synthesis(target, name: str):
    """The synthesis Action called ``name`` that ``target`` shows or Build made for it, to rewrite
    rather than to make ``name.001`` beside it; None: a new Action."""
    from . import bridge
    action = bpy.data.actions.get(name)
    shown = target.animation_data.action if target.animation_data else None
    if action is None or action.get(bridge.WEIGHTS_PROPERTY) is None:
        return None
    return action if action == shown or action.get(RESULT_PROPERTY) == target.name else None


def _live_action(target):
    """The Action the live sliders rewrite on ``target`` (kept when other Actions were shown)."""
    current = target.animation_data.action if target.animation_data else None
    if current is not None and current.get(LIVE_PROPERTY) == target.name:
        return current
    return next((a for a in bpy.data.actions if a.get(LIVE_PROPERTY) == target.name), None)


def synthesis_settings_changed(scene) -> None:
    """Update callback of the weights, ranks and live toggle: rewrite the live target's Action.

    Property updates cannot report to the user, so a failure is printed and
    the Action stays as it was (the Synthesis panel shows why, e.g. a mode
    whose weights are all 0).
    """
    settings = scene.motion_tensor
    if not settings.live or settings.target is None or not has_model(scene):
        return
    target = settings.target
    action = _live_action(target)
    try:
        if action is None:
            action, motion = synthesize_to(scene, target, name="MotionTensor Live")
            action[LIVE_PROPERTY] = target.name
        else:
            _, motion = synthesize_to(scene, target, action=action)
    except (ValueError, LookupError) as error:
        print(f"MotionTensor: live synthesis failed: {error}")
        return
    follow_synthesis(scene, motion)  # the user's rig, when the Retarget panel has one


def ranks_changed(scene) -> None:
    """Update callback of the Model panel's ranks: statistics at the new ranks, then the live target."""
    if not has_model(scene):
        return
    for item in scene.motion_tensor.mode_ranks:
        if item.rank > item.maximum:  # IntProperty limits are static: clamp to the mode's size here
            item["rank"] = item.maximum
    try:
        update_statistics(scene, working_model(scene))
    except (ValueError, LookupError) as error:
        print(f"MotionTensor: cannot truncate the model: {error}")
        return
    synthesis_settings_changed(scene)


class MOTION_TENSOR_OT_synthesize(NeedsModel, bpy.types.Operator):
    """Synthesize a motion from the sliders' weights as a new Action on the target armature"""

    bl_idname = "motion_tensor.synthesize"
    bl_label = "Synthesize"
    bl_options = {'REGISTER', 'UNDO'}

    weights: StringProperty(
        name="Weights", options={'SKIP_SAVE'},
        description='Optional JSON such as {"style": {"grabHighR": 0.5, "depositFloorR": 0.5}} or '
                    '{"style": [0.5, 0.5]} (one weight per entry, in slider order): sets these sliders '
                    'first (entries of a named mode not given get 0)')
    action_name: StringProperty(name="Action Name", options={'SKIP_SAVE'},
                                description="Name of the new Action (default: after the weights)")
    match_scene_timing: BoolProperty(**EXTEND_SCENE_RANGE)

    def execute(self, context):
        scene = context.scene
        with SceneChange(self, context, "Cannot synthesize") as change:
            model = scene_model(scene)
            if self.weights.strip():
                set_weights(scene, parse_weights(scene, self.weights))
            target = ensure_target(context, model)
            name = self.action_name or weights_name(weights_of(scene, working_model(scene)))
            action, motion = synthesize_to(scene, target, action=_same_synthesis(target, name), name=name)
            self.report({'INFO'}, f"Synthesized {motion.n_frames} frames as {action.name!r} on {target.name}")
            fit_scene_range(self, scene, action)
        return change.result


classes = (MOTION_TENSOR_OT_synthesize,)
