"""Analysis: a clip projected into the model and classified, style transfer, the synthesis' reliability.

Analyse Clip projects the active clip into the scene's model
(:func:`motion_tensor.analysis.project` and ``classify``) and stores, per
natural mode, how much of each label it is (``scene.motion_tensor.analysis``,
drawn as bars) and the nearest label with how far to trust it: of the model's
own takes left out and classified with as close a call, how many came out right
(:func:`motion_tensor.analysis.classification_checks`, once per model and
ranks); the repetition is "not in the model", a new clip being a new take.  Transfer Style
keeps the clip's own projected weights for the modes not replaced and takes
the sliders' weights for the ones named (style by default), with the clip's
own timing, as a new Action on the clip's armature keyed at the scene's rate.  Add to Model folds the
active clip into the model in its labels' cell without a rebuild
(:func:`motion_tensor.analysis.add`).  Every synthesis on the target keys
its estimated error per frame (degrees) as the target's custom property
:data:`~..names.CONFIDENCE_PROPERTY` (:mod:`.synthesis`), so the Graph
Editor shows where the synthesis is least reliable; Show Confidence keys it
for the sliders' weights on the Action the target shows and reports it.
"""

from __future__ import annotations

from ...motion_tensor.analysis import add, classify, project, source_frames, transfer
from ...motion_tensor.formats.naming import label_from_text
from ..bridge.clip_actions import motion_from_action, write_action
from ..bridge.timing import at_scene_rate
from ..names import CONFIDENCE_PROPERTY, NATURAL_MODES
from ..packed_model import classification_checks, leave_one_out_errors, scene_model, store_model, working_model
from ..weights import outside_hull, weights_of
from .model import sparse_keys_warning
from .model_state import show_model
from .synthesis import (Synthesis, ensure_target, show_estimated_error, show_result,
                        synthesis_at_scene_rate)


def active_clip(scene):
    """The scene clip the Clips list has active."""
    settings = scene.motion_tensor
    if not 0 <= settings.active_clip_index < len(settings.clips):
        raise LookupError(f"no active clip: the Clips list has {len(settings.clips)} clips")
    clip = settings.clips[settings.active_clip_index]
    if clip.armature is None or clip.action is None:
        raise LookupError(f"clip {clip.name!r} has no armature or Action to read")
    return clip


def clip_motion(clip):
    return motion_from_action(clip.armature, clip.action, name=clip.name)


def described_labels(model, found, checks) -> str:
    """Analyse Clip's line: per mode the nearest label and how often the model's own left-out takes
    with as close a call were named right; "not in the model" for the repetition."""
    parts = []
    for mode in model.tensor.natural_modes:
        if mode in found.not_in_model:
            parts.append(f"{mode}: not in the model (a new clip is a new take)")
            continue
        label, checked = found[mode], found.checked.get(mode)
        if len(model.tensor.labels[mode]) == 1:
            how = f"the model's only {mode}"
        elif checked is not None:
            how = f"{checked[0]} of {checked[1]} left-out takes this close were right"
        elif len(checks.margins.get(mode, ())):
            how = "a closer call than any left-out take: unchecked"
        else:
            how = "unchecked: the model has one take per cell"
        parts.append(f"{mode} {label} ({how})")
    return "; ".join(parts)


def clip_cell(model, clip) -> dict:
    """The clip's labels as the model spells them; a label the model lacks is new (a number if it is digits)."""
    cell = {}
    for mode in NATURAL_MODES:
        text = getattr(clip, mode).strip()
        if not text:
            raise ValueError(f"clip {clip.name!r} has no {mode} label: label it in the Clips list")
        cell[mode] = label_from_text(text, model.tensor.labels[mode])
    return cell


def analyse_clip(operator, context) -> None:
    """Project the active clip into the model: how much of each actor, style, ... it is, and the nearest"""
    scene = context.scene
    settings = scene.motion_tensor
    clip = active_clip(scene)
    model = working_model(scene)
    motion = clip_motion(clip)
    sparse = sparse_keys_warning([clip], [motion], model.tensor.fps, "the analysis")
    weights = project(model, motion)
    checks = classification_checks(scene, model)
    nearest = classify(model, motion, checks=checks)
    settings.analysis.clear()
    for mode, entries in weights.items():
        for label, weight in entries.items():
            item = settings.analysis.add()
            item.name, item.mode, item.label, item.weight = f"{mode}:{label}", mode, str(label), weight
    settings.analysis_clip = clip.name
    settings.analysis_labels = described_labels(model, nearest, checks)
    if sparse:
        operator.report({'WARNING'}, sparse)
    operator.report({'INFO'}, f"{clip.name}: {settings.analysis_labels}")


def transfer_style(operator, context) -> None:
    """The active clip in the sliders' style (or other modes): a new Action with its own timing, at the scene's rate"""
    scene = context.scene
    clip = active_clip(scene)
    model = working_model(scene)
    sliders = weights_of(scene, model)
    modes = operator.modes.split()
    unknown = sorted(set(modes) - set(sliders))
    if not modes or unknown:
        raise LookupError(f"modes {unknown or modes!r}: name some of the model's natural modes "
                          f"{sorted(sliders)}")
    chosen = {m: sliders[m] for m in modes}
    motion = at_scene_rate(transfer(model, clip_motion(clip), chosen), scene)
    described = " ".join(f"{label}" for m in modes for label, w in chosen[m].items() if abs(w) > 1e-9)
    action = write_action(clip.armature, motion,
                                 name=operator.action_name or f"{clip.name} -> {described}")
    operator.report({'INFO'}, f"Transferred {clip.name} to {described}: {motion.n_frames} frames at "
                              f"{motion.fps:.4g} fps as {action.name!r} on {clip.armature.name}")


def show_confidence(operator, context) -> None:
    """Key the estimated error of the sliders' synthesis per frame (degrees) on the target's custom property"""
    scene = context.scene
    model = working_model(scene)
    weights = weights_of(scene, model)
    target = ensure_target(context, model)
    action = target.animation_data.action if target.animation_data else None
    if action is None:
        raise LookupError(f"{target.name} shows no synthesis: synthesize first")
    # the synthesis as the target keys it: its frames sit at fractional model frames
    motion = synthesis_at_scene_rate(scene, model, weights)
    leave_one_out_errors(scene, model)  # a model without them is refused before anything is keyed
    curve = show_estimated_error(scene, Synthesis(model, weights, motion, source_frames(motion, model.tensor.fps),
                                                  action), target)
    extrapolated = outside_hull(weights)
    note = f"; {' and '.join(extrapolated)} weights extrapolate" if extrapolated else ""
    operator.report({'WARNING'} if extrapolated else {'INFO'},
                    f"Estimated error {curve.mean():.1f} deg on average, {curve.max():.1f} at most"
                    f"{note} (custom property {CONFIDENCE_PROPERTY} of {target.name})")


def add_to_model(operator, context) -> None:
    """Fold the active clip into the model in its labels' cell, without rebuilding it"""
    scene = context.scene
    clip = active_clip(scene)
    model = scene_model(scene)
    motion = clip_motion(clip)
    sparse = sparse_keys_warning([clip], [motion], model.tensor.fps)
    folded, report = add(model, motion, clip_cell(model, clip), compare=True)
    store_model(scene, folded)
    show_model(scene, folded)
    show_result(context, folded)
    if sparse:
        operator.report({'WARNING'}, sparse)
    new = ", ".join(f"{m} {v}" for m, v in report["new_labels"].items())
    operator.report({'INFO'}, f"Added {clip.name} to the model" + (f" (new {new})" if new else "")
                              + f": E_total {report['e_total']:.3f} deg, a rebuild's "
                              f"{report['e_total_rebuild']:.3f} deg")
