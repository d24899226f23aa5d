"""Synthesis: the sliders' motion keyed on the target, its estimated error and quality, and Synthesize.

:func:`synthesize_to` turns the sliders into a motion of the scene's model at
the Model panel's ranks and keys it on the target armature at the scene's
frame rate (resampled when that is not the model's, so that it plays at its
speed), with its estimated error per keyed frame (leave-one-out,
:func:`estimated_error`) as the target's custom property
:data:`~..names.CONFIDENCE_PROPERTY` (an F-curve in the same Action, for the Graph
Editor) and its mean and maximum in the scene state (for the Synthesis panel).  With Live on, the
update callbacks of :mod:`..state` call :func:`synthesis_settings_changed` on every slider or rank
change, which rewrites the target's live Action in place, the estimated
error's F-curve included.  Every synthesis also measures what the animator sees in the motion as
keyed (:func:`show_quality`: max pop, toe speed near the floor, lowest toe, against the model's
roughest clip) for the Synthesis panel's quality line.
"""

from __future__ import annotations

import json

import bpy
import numpy as np

from ...motion_tensor.analysis import confidence, source_frames
from ...motion_tensor.errors import MotionTensorError
from ...motion_tensor.quality import motion_quality
from ..bridge.armature import built_for
from ..bridge.clip_actions import overwrite_action_values, write_action
from ..bridge.keys import key_curve, remove_curve
from ..bridge.timing import at_scene_rate
from ..names import CONFIDENCE_PROPERTY, LIVE_PROPERTY, RESULT_PROPERTY, WEIGHTS_PROPERTY
from ..packed_model import has_model, leave_one_out_errors, scene_model, working_model
from ..render import display_armature
from ..retarget.transfer import follow_synthesis
from ..scene_change import fit_scene_range, scene_rate
from ..weights import parse_weights, set_weights, weights_name, weights_of, zero_modes
from .model_state import update_statistics


def ensure_target(context, model):
    """The scene's synthesis target, made when none is set (or it was built for another skeleton)."""
    settings = context.scene.motion_tensor
    # Every synthesis is shown on one armature with the reference clip's bone lengths.
    skeleton = model.tensor.reference_skeleton
    if settings.target is not None and built_for(settings.target, skeleton):
        return settings.target
    settings.target = display_armature(context, "synthesis", skeleton)
    return settings.target


def synthesize_to(scene, target, action=None, name: str | None = None):
    """Synthesize the sliders' motion on ``target`` at the scene's frame rate
    (:func:`synthesis_at_scene_rate`): rewrite ``action`` in place, or make a new one.  Returns the
    Action and the motion as keyed."""
    model = working_model(scene)
    weights = weights_of(scene, model)
    zero = zero_modes(weights)
    if zero:
        raise ValueError(f"all {' and '.join(zero)} weights are 0, which gives no motion (every joint at "
                         "its rest pose); give at least one entry of each mode a weight")
    motion = synthesis_at_scene_rate(scene, model, weights)
    # An existing Action with the same F-curves gets new key values in place (the live slider path).
    shown = target.animation_data.action if target.animation_data else None
    if action is None or action != shown or not overwrite_action_values(target, motion, action):
        action = write_action(target, motion, action=action, name=name or weights_name(weights))
    action[WEIGHTS_PROPERTY] = json.dumps({m: {str(k): v for k, v in e.items()} for m, e in weights.items()})
    _show_estimated_error(scene, model, weights, target, action, motion)
    show_quality(scene, motion)
    return action, motion


def synthesis_at_scene_rate(scene, model, weights: dict):
    """``model``'s synthesis of ``weights`` on its reference skeleton, with the blended timing when Blend
    Timing is on, at the scene's frame rate (:func:`..bridge.timing.at_scene_rate`), so that it plays at
    its speed there."""
    # Models from files written before timing blends keep no warping paths: the reference's timing.
    timing = scene.motion_tensor.blend_timing and model.tensor.warp_times is not None
    motion = model.synthesize(weights, skeleton=model.tensor.reference_skeleton, timing=timing)
    return at_scene_rate(motion, scene)


def estimated_error(scene, model, weights: dict, motion):
    """The estimated error (degrees) of each frame of ``motion``, ``model``'s synthesis of ``weights``.

    :func:`motion_tensor.analysis.confidence` from the model's cached
    leave-one-out errors, on the model frames the motion's frames play
    (:func:`motion_tensor.analysis.source_frames`: fractional ones for a
    timing blend or a scene rate other than the model's).
    """
    return confidence(model, weights, leave_one_out_errors(scene, model),
                      frame_positions=source_frames(motion, model.tensor.fps))


def key_estimated_error(scene, target, action, curve) -> None:
    """Key ``curve`` as the target's custom property :data:`CONFIDENCE_PROPERTY` in ``action``; its summary
    goes to the Synthesis panel.  The F-curve is rewritten in place (made when ``action`` has none)."""
    if CONFIDENCE_PROPERTY not in target:
        target[CONFIDENCE_PROPERTY] = float(curve[0])
    key_curve(action, f'["{CONFIDENCE_PROPERTY}"]', curve)
    settings = scene.motion_tensor
    settings.reliability_frames = len(curve)
    settings.reliability_mean, settings.reliability_max = float(curve.mean()), float(curve.max())
    settings.reliability_note = ""


def _show_estimated_error(scene, model, weights: dict, target, action, motion) -> None:
    """The estimated error of ``motion`` keyed on ``target`` (:func:`key_estimated_error`), or why there is none."""
    try:
        curve = estimated_error(scene, model, weights, motion)
    except MotionTensorError as error:   # e.g. no mode with several entries to leave out
        settings = scene.motion_tensor
        settings.reliability_frames, settings.reliability_note = 0, str(error)
        remove_curve(action, f'["{CONFIDENCE_PROPERTY}"]')
        return
    key_estimated_error(scene, target, action, curve)


def _figure(value) -> float:
    """A quality figure as the scene stores it: NaN for a measure the rig does not have ("n/a")."""
    return float("nan") if value is None else float(value)


def clips_quality(scene) -> tuple[float, float, float]:
    """The roughest of the scene model's clips as the target would show each (its cell at full rank,
    one-hot weights, the scene's rate and Blend Timing): largest max pop, p99 pop and mean jerk.

    Measured once per model, rate and Blend Timing (~1-4 ms a cell) and kept in the scene with what
    they were measured for, so that reopening the file does not measure them again; a clip shown on
    the target has exactly the figures it contributes here."""
    settings = scene.motion_tensor
    measured_for = f"{settings.model_hash} at {scene_rate(scene):.9g} fps, timing {settings.blend_timing}"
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
    figures (:func:`clips_quality`), stored for the Synthesis panel's quality line."""
    quality = motion_quality(motion)
    settings = scene.motion_tensor
    settings.quality_frames = motion.n_frames
    settings.quality_max_pop, settings.quality_p99_pop = _figure(quality.max_pop), _figure(quality.p99_pop)
    settings.quality_jerk = _figure(quality.mean_jerk)
    settings.quality_toe_speed = _figure(quality.toe_speed_low)
    settings.quality_lowest_toe = _figure(quality.min_toe_height)
    clips_quality(scene)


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
    action = bpy.data.actions.get(name)
    shown = target.animation_data.action if target.animation_data else None
    if action is None or action.get(WEIGHTS_PROPERTY) is None:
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


def synthesize(operator, context) -> None:
    """Synthesize: the sliders' (or the operator's) weights as an Action on the target."""
    scene = context.scene
    model = scene_model(scene)
    if operator.weights.strip():
        set_weights(scene, parse_weights(scene, operator.weights))
    target = ensure_target(context, model)
    name = operator.action_name or weights_name(weights_of(scene, working_model(scene)))
    action, motion = synthesize_to(scene, target, action=_same_synthesis(target, name), name=name)
    operator.report({'INFO'}, f"Synthesized {motion.n_frames} frames as {action.name!r} on {target.name}")
    fit_scene_range(operator, scene, action)
