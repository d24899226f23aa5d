"""Synthesis: the sliders' motion keyed on the target, its estimated error and quality, and Synthesize.

:func:`keyed_synthesis` turns the sliders into a motion of the scene's model at
the Model panel's ranks and keys it on the target armature at the scene's
frame rate (resampled when that is not the model's, so that it plays at its
speed), with its estimated error per keyed frame (leave-one-out,
:func:`show_estimated_error`) as the target's custom property
:data:`~..names.CONFIDENCE_PROPERTY` (an F-curve in the same Action, for the Graph
Editor) and its mean and maximum in the scene state (for the Synthesis panel).  Every synthesis
also measures what the animator sees in the motion as keyed (:func:`show_quality`: max pop, toe
speed near the floor, lowest toe, against the model's roughest clip) for the Synthesis panel's
quality line.  What it made is one :class:`Synthesis`, which the live path (:mod:`.live`) hands on
to the user's rig; :func:`shown_synthesis` is the same value read back from the target's Action.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import bpy
import numpy as np

from ...motion_tensor.analysis import confidence, source_frames
from ...motion_tensor.errors import MotionTensorError
from ...motion_tensor.preprocess import at_rate
from ...motion_tensor.quality import motion_quality
from ...motion_tensor.skeleton import Motion
from ...motion_tensor.tensor.model import MotionModel
from ..bridge.armature import built_for
from ..bridge.clip_actions import write_action
from ..bridge.keys import key_curve, remove_curve
from ..bridge.object_motion import root_motion_clause, split_on_clip_armature
from ..names import CONFIDENCE_PROPERTY, LIVE_PROPERTY, RESULT_PROPERTY, WEIGHTS_PROPERTY
from ..packed_model import leave_one_out_errors, scene_model, working_model
from ..render import display_armature
from ..scene_change import fit_scene_range, scene_rate
from ..weights import parse_weights, set_weights, weights_name, weights_of, zero_modes

#: Name of the Action the live sliders rewrite.
LIVE_ACTION_NAME = "MotionTensor Live"


@dataclass(frozen=True)
class Synthesis:
    """One synthesis as the target shows it: what the live path hands from the sliders to the user's rig."""

    #: The model (at the Model panel's ranks) it is a motion of.
    model: MotionModel
    #: ``{mode: {label: weight}}``, labels as the model spells them.
    weights: dict
    #: The motion as keyed, at the scene's rate.
    motion: Motion
    #: The model frame each key plays (fractional for a blended timing or another scene rate).
    model_frames: np.ndarray
    #: The target's Action holding the keys.
    action: object


def ensure_target(context, model):
    """The scene's synthesis target, made when none is set (or it was built for another skeleton)."""
    settings = context.scene.motion_tensor
    # Every synthesis is shown on one armature with the reference clip's bone lengths.
    skeleton = model.tensor.reference_skeleton
    if settings.target is not None and built_for(settings.target, skeleton):
        return settings.target
    settings.target = display_armature(context, "synthesis", skeleton)
    return settings.target


def keyed_synthesis(scene, target, action=None, name: str | None = None) -> Synthesis:
    """The sliders' motion keyed on ``target`` at the scene's frame rate (:func:`synthesis_at_scene_rate`),
    ``action`` rewritten in place (the live slider path) or a new one made, with its estimated error and
    quality."""
    model = working_model(scene)
    weights = weights_of(scene, model)
    zero = zero_modes(weights)
    if zero:
        raise ValueError(f"all {' and '.join(zero)} weights are 0, which gives no motion (every joint at "
                         "its rest pose); give at least one entry of each mode a weight")
    motion = synthesis_at_scene_rate(scene, model, weights)
    action = write_action(target, motion, action=action, name=name or weights_name(weights))
    action[WEIGHTS_PROPERTY] = json.dumps({m: {str(k): v for k, v in e.items()} for m, e in weights.items()})
    synthesis = Synthesis(model, weights, motion, source_frames(motion, model.tensor.fps), action)
    show_estimated_error(scene, synthesis, target)
    show_quality(scene, motion)
    return synthesis


def _recorded_weights(action, model) -> dict | None:
    """The weights a synthesis keyed on ``action`` was made with (:data:`~..names.WEIGHTS_PROPERTY`), labels
    as ``model`` spells them, or None when the Action holds none for its labels (e.g. edited by hand)."""
    try:
        recorded = json.loads(action[WEIGHTS_PROPERTY])
        weights = {mode: {label: float(recorded.get(mode, {}).get(str(label), 0.0))
                          for label in model.tensor.labels[mode]} for mode in model.tensor.natural_modes}
    except (KeyError, TypeError, ValueError, AttributeError):
        return None
    return weights if isinstance(recorded, dict) else None


def shown_synthesis(scene, motion, action=None) -> Synthesis:
    """The synthesis ``motion`` (read back from the target's ``action``, or the core's) is: its weights
    the motion's own, else those ``action`` records, else the sliders'; on the model frames its keys
    play."""
    model = working_model(scene)
    weights = motion.metadata.get("weights") or (_recorded_weights(action, model) if action is not None else None) \
        or weights_of(scene, model)
    return Synthesis(model, weights, motion, source_frames(motion, model.tensor.fps), action)


def synthesis_at_scene_rate(scene, model, weights: dict):
    """``model``'s synthesis of ``weights`` on its reference skeleton, with the blended timing when Blend
    Timing is on, at the scene's frame rate (:func:`motion_tensor.preprocess.at_rate`), so that it plays at
    its speed there."""
    # Models from files written before timing blends keep no warping paths: the reference's timing.
    timing = scene.motion_tensor.blend_timing and model.tensor.warp_times is not None
    motion = model.synthesize(weights, skeleton=model.tensor.reference_skeleton, timing=timing)
    return at_rate(motion, scene_rate(scene))


def show_estimated_error(scene, synthesis: Synthesis, target) -> np.ndarray | None:
    """The estimated error (degrees) of each key of ``synthesis`` (:func:`motion_tensor.analysis.confidence`
    from its model's cached leave-one-out errors, on the model frames its keys play), keyed as ``target``'s
    custom property :data:`CONFIDENCE_PROPERTY` in its Action (the F-curve rewritten in place, made when
    there is none) and summed up for the Synthesis panel; None when there is none, the panel then saying
    why (e.g. no mode with several entries to leave out) and the stale curve removed."""
    settings = scene.motion_tensor
    path = f'["{CONFIDENCE_PROPERTY}"]'
    try:
        curve = confidence(synthesis.model, synthesis.weights, leave_one_out_errors(scene, synthesis.model),
                           frame_positions=synthesis.model_frames)
    except MotionTensorError as error:
        settings.reliability_frames, settings.reliability_note = 0, str(error)
        remove_curve(synthesis.action, path)
        return None
    if CONFIDENCE_PROPERTY not in target:
        target[CONFIDENCE_PROPERTY] = float(curve[0])
    key_curve(synthesis.action, path, curve)
    settings.reliability_frames = len(curve)
    settings.reliability_mean, settings.reliability_max = float(curve.mean()), float(curve.max())
    settings.reliability_note = ""
    return curve


#: The quality figures the scene keeps of a motion: (setting, motion_quality's field); NaN for a measure
#: the rig does not have ("n/a").
_QUALITY_FIGURES = (("max_pop", "max_pop"), ("p99_pop", "p99_pop"), ("jerk", "mean_jerk"),
                    ("toe_speed", "toe_speed_low"), ("lowest_toe", "min_toe_height"))
_NAN = float("nan")


def clips_quality(scene, measured_for: str) -> None:
    """Measure the roughest of the scene model's clips as the target would show each (its cell at full
    rank, one-hot weights, the scene's rate and Blend Timing): largest max pop, p99 pop and mean jerk,
    kept in the scene with ``measured_for`` (what they were measured for)."""
    settings = scene.motion_tensor
    model = scene_model(scene)
    tensor = model.tensor
    qualities = []
    for index in zip(*np.nonzero(tensor.observed)):   # imputed cells are no clip
        labels = tensor.cell_labels(index)
        weights = {mode: {label: float(label == labels[mode]) for label in tensor.labels[mode]}
                   for mode in tensor.natural_modes}
        qualities.append(motion_quality(synthesis_at_scene_rate(scene, model, weights)))
    for setting, field in _QUALITY_FIGURES[:3]:  # the pops and jerk
        values = (getattr(q, field) for q in qualities)
        setattr(settings, f"clips_{setting}", max((_NAN if v is None else float(v) for v in values), default=_NAN))
    settings.clips_quality_of = measured_for


def show_quality(scene, motion) -> None:
    """:func:`motion_tensor.motion_quality` of ``motion`` as keyed on the target, and the roughest clip's
    figures, stored for the Synthesis panel's quality line.

    The clips' figures are measured (:func:`clips_quality`, ~1-4 ms a cell) once per model, rate and
    Blend Timing and kept in the scene with what they were measured for, so that neither a slider move
    nor reopening the file measures them again; a clip shown on the target has exactly the figures it
    contributes there."""
    quality = motion_quality(motion)
    settings = scene.motion_tensor
    settings.quality_frames = motion.n_frames
    for setting, field in _QUALITY_FIGURES:
        value = getattr(quality, field)
        setattr(settings, f"quality_{setting}", _NAN if value is None else float(value))
    measured_for = f"{settings.model_hash} at {scene_rate(scene):.9g} fps, timing {settings.blend_timing}"
    if settings.clips_quality_of != measured_for:
        clips_quality(scene, measured_for)


def show_result(context, model):
    """After Build or Load Model: the target shows the new model's motion at once.

    With Live on, the live Action is rewritten (frame count included); else
    the Action the previous Build or Load showed on this target is rewritten
    and renamed, so rebuilding never piles up Actions.
    """
    scene = context.scene
    target = ensure_target(context, model)
    if scene.motion_tensor.live:
        action = keyed_synthesis(scene, target, action=live_action(target), name=LIVE_ACTION_NAME).action
        action[LIVE_PROPERTY] = target.name
        return target, action
    previous = next((a for a in bpy.data.actions if a.get(RESULT_PROPERTY) == target.name), None)
    action = keyed_synthesis(scene, target, action=previous).action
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


def live_action(target):
    """The Action the live sliders rewrite on ``target`` (kept when other Actions were shown), or None."""
    current = target.animation_data.action if target.animation_data else None
    if current is not None and current.get(LIVE_PROPERTY) == target.name:
        return current
    return next((a for a in bpy.data.actions if a.get(LIVE_PROPERTY) == target.name), None)


def synthesize(operator, context) -> None:
    """Synthesize: the sliders' (or the operator's) weights as an Action on the target."""
    scene = context.scene
    model = scene_model(scene)
    if operator.weights.strip():
        set_weights(scene, parse_weights(scene, operator.weights))
    target = ensure_target(context, model)
    name = operator.action_name or weights_name(weights_of(scene, working_model(scene)))
    synthesis = keyed_synthesis(scene, target, action=_same_synthesis(target, name), name=name)
    split_on_clip_armature(target, synthesis.action, synthesis.motion, operator.root_motion)
    operator.report({'INFO'}, f"Synthesized {synthesis.motion.n_frames} frames as {synthesis.action.name!r} on "
                              f"{target.name}" + root_motion_clause(operator.root_motion))
    fit_scene_range(operator, scene, synthesis.action)
