"""The model: build it from the scene's clips, save it to a model file, load one.

Build preprocesses the clips, time-warps them to the reference, stacks the
tensor and decomposes it (all in the core), packs the model into the .blend
(:mod:`..packed_model`) and shows its mean motion on the synthesis target.
"""

from __future__ import annotations

import time

import bpy

from ...motion_tensor.errors import MissingCellsError
from ...motion_tensor.files import atomic_write
from ...motion_tensor.formats.naming import label_from_text
from ...motion_tensor.tensor import build_report, build_tensor
from ...motion_tensor.tensor.model import MotionModel, load_model
from ...motion_tensor.tensor.takes import choose_takes
from ..bridge.clip_actions import motion_from_action
from ..names import NATURAL_MODES
from ..packed_model import packed_bytes, scene_model, store_model
from ..scene_change import action_frames, fit_scene_range, output_path, reported_timing, set_scene_timing
from .clips import partial_read_warning
from .compare import clear_comparison
from .model_state import show_model
from .synthesis import show_result


def _build_clips(scene):
    """The included clips; refuses, naming them, clips whose Action or armature was deleted."""
    clips = [c for c in scene.motion_tensor.clips if c.include]
    lost = [f"{c.name} ({'its armature' if c.armature is None else 'its Action'} was deleted)"
            for c in clips if c.action is None or c.armature is None]
    if lost:
        raise LookupError(f"{len(lost)} clip(s) cannot be read: {', '.join(lost)}; re-import them, "
                          "untick Include or remove them from the clip list")
    return clips


def _labels(clip) -> dict:
    return {m: label_from_text(getattr(clip, m)) for m in NATURAL_MODES}


def choose_clips(clips, repetitions: str) -> tuple[list, str]:
    """The clips Build passes to the core under the Repetitions choice, and a summary of the choice.

    ``common`` is the core's :func:`~motion_tensor.tensor.takes.choose_takes` on the clips' labels,
    what ``build_tensor`` keeps by default (the first k takes of every actor and style); ``impute``
    and ``strict`` keep every clip (the core imputes or refuses missing cells).
    """
    selection = choose_takes([_labels(c) for c in clips], NATURAL_MODES,
                             'common' if repetitions == 'common' else 'all')
    return [clips[i] for i in selection.kept], selection.summary()


def _missing_cells(error, settings, clips) -> ValueError:
    """A build refused for grid cells without a clip, in the panel's terms, advising only the settings
    that would let it through: Repetitions: Common only fills cells of actor/style pairs that have a take."""
    def cell(labels):
        return ", ".join(f"{mode} {labels[mode]}" for mode in NATURAL_MODES)

    cells = [cell(c) for c in error.missing_cells]
    listed = "; ".join(cells[:6]) + (f"; and {len(cells) - 6} more" if len(cells) > 6 else "")
    present = {(c.actor.strip(), c.style.strip()) for c in clips}
    empty = sorted({(str(c["actor"]), str(c["style"])) for c in error.missing_cells} - present)
    include = ("include takes of " + ", ".join(f"{actor} in {style}" for actor, style in empty)
               + " (import them, or tick Include)") if empty else "include the missing takes"
    if settings.repetitions == 'common':
        settings_advice = "set Missing Cells to Impute"
    else:
        settings_advice = "set Repetitions to " + ("All, Imputed" if empty else "Common or All, Imputed")
    return ValueError(f"{len(cells)} of {error.n_cells} grid cells have no clip ({listed}); "
                      f"{settings_advice}, or {include}")


def _fill(settings):
    """The core's ``fill`` for the Repetitions and Missing Cells choices."""
    if settings.repetitions == 'common':
        return None if settings.fill == 'none' else settings.fill
    return 'impute' if settings.repetitions == 'impute' else None


def build_changes(tensor) -> tuple[str, list[str]]:
    """What building changed in the clips: a clause for Build's report ("3 capture glitches repaired in
    3 clips, 2 joints aligned (rhumerus, rwrist) in 3 clips") and the core's line per clip
    (:func:`motion_tensor.tensor.build_report`) for the Info log; ``("", [])`` when nothing changed."""
    repairs = tensor.reference.get("repairs", {})
    twists = tensor.reference.get("aligned_twists", {})
    glitches = sum(len(found) for found in repairs.values())
    joints = list(dict.fromkeys(joint for turns in twists.values() for joint, _ in turns))
    parts = []
    if glitches:
        parts.append(f"{_counted(glitches, 'capture glitch', 'es')} repaired in {_counted(len(repairs), 'clip')}")
    if joints:
        parts.append(f"{_counted(len(joints), 'joint')} aligned ({', '.join(joints)}) in "
                     f"{_counted(len(twists), 'clip')}")
    return ", ".join(parts), build_report(tensor)


def _counted(count: int, noun: str, plural: str = "s") -> str:
    return f"{count} {noun}{plural if count != 1 else ''}"


def _show(operator, context, model) -> tuple:
    """Fill the panels from ``model``, key its motion on the target and (if asked) take its timing."""
    scene = context.scene
    clear_comparison(scene)  # it showed the previous model's reconstruction and E_mot
    show_model(scene, model)
    if not operator.match_scene_timing:
        target, action = show_result(context, model)
        fit_scene_range(operator, scene, action)  # warns when the scene's range cuts it
        return target, action
    with reported_timing(operator, scene, "untick Match Scene Timing to keep it"):
        set_scene_timing(scene, model.tensor.fps, None)  # first: the target is keyed at the scene's rate
        target, action = show_result(context, model)
        # the range of the motion shown: a blend's timing may be longer than the model's frames
        set_scene_timing(scene, None, action_frames(action)[1])
    return target, action


def build_model(operator, context) -> None:
    """Build Model: the scene's included clips through the core, packed into the scene and shown."""
    scene = context.scene
    settings = scene.motion_tensor
    started = time.perf_counter()
    window_manager = context.window_manager
    clips = _build_clips(scene)
    if not clips:
        raise LookupError("no clips to build from: import clips, or tick Include on some")
    unlabelled = [c.name for c in clips if not all(getattr(c, m).strip() for m in NATURAL_MODES)]
    if unlabelled:
        raise ValueError(f"clips without actor/style/repetition labels: {', '.join(unlabelled)}")
    included = {c.name for c in clips}
    clips, takes = choose_clips(clips, settings.repetitions)
    names = [c.name for c in clips]
    reference = settings.reference_clip or names[0]
    if reference not in names:
        why = " (Repetitions: Common leaves it unused)" if reference in included else ""
        raise LookupError(f"reference clip {reference!r} is not among the clips built from{why}")
    window_manager.progress_begin(0, len(clips) + 3)
    try:
        motions = []
        for done, clip in enumerate(clips):
            motion = motion_from_action(clip.armature, clip.action, name=clip.name)
            motion.labels = _labels(clip)
            motions.append(motion)
            window_manager.progress_update(done + 1)
        try:
            tensor = build_tensor(motions, modes=NATURAL_MODES, layout=settings.layout,
                                  representation=settings.representation,
                                  reference=names.index(reference), features=settings.features,
                                  n_frames=settings.n_frames or None, fill=_fill(settings),
                                  takes="all")  # chosen above
        except MissingCellsError as error:
            raise _missing_cells(error, settings, clips) from error
        window_manager.progress_update(len(clips) + 1)
        sparse = sparse_keys_warning(clips, motions, tensor.fps)
        model = MotionModel(tensor)
        window_manager.progress_update(len(clips) + 2)
        store_model(scene, model)
        target, action = _show(operator, context, model)
        window_manager.progress_update(len(clips) + 3)
    finally:
        window_manager.progress_end()
    for warning in (partial_read_warning(clips), sparse):
        if warning:
            operator.report({'WARNING'}, warning)
    changed, lines = build_changes(tensor)
    for line in lines:  # one per clip, in the Info log: the summary below counts them
        operator.report({'INFO'}, line)
    imputed = int((~tensor.observed).sum())
    retargeted = tensor.reference.get("retargeted", {})
    operator.report({'INFO'}, f"Built a {settings.tensor_shape} model from {len(clips)} clips"
                              + (f" ({takes})" if takes else "")
                              + (f" ({imputed} cells imputed)" if imputed else "")
                              + (f"; retargeted onto {reference}'s skeleton: {', '.join(retargeted)}"
                                 if retargeted else "")
                              + f" in {time.perf_counter() - started:.2f} s; E_total {settings.e_total:.3f} deg"
                              + f"; warped on {tensor.preparation.features} features"
                              + (f"; {changed} (listed in the Info log)" if changed else "")
                              + f"; {action.name!r} on {target.name}")


def save_model(operator, context) -> None:
    """Save Model: the packed model's bytes as a .npz model file."""
    scene = context.scene
    path = output_path(operator.filepath, operator.filename_ext)
    scene_model(scene)  # refuses packed bytes that cannot be read
    with atomic_write(path) as f:
        f.write(packed_bytes(scene))  # what MotionModel.save wrote when the model was packed
    operator.report({'INFO'}, f"Saved the model to {path}")


def load_model_file(operator, context) -> None:
    """Load Model: a .npz model file packed into the scene and shown."""
    scene = context.scene
    path = bpy.path.abspath(operator.filepath)
    model = load_model(path)
    store_model(scene, model)
    _show(operator, context, model)
    operator.report({'INFO'}, f"Loaded {scene.motion_tensor.tensor_shape} from {path}")


def sparse_keys_warning(clips, motions, model_fps: float, missing: str = "the model") -> str | None:
    """A warning naming the clips keyed at fewer frames per second than the model's and with fewer keys
    than captured frames (resampled to a low scene rate, as Import did before it keyed every captured
    frame at its time: a .blend saved then), what misses their detail, and the remedy; None when there
    are none."""
    sparse = [f"{clip.name} ({motion.fps:.4g} of {clip.fps:.4g} fps)" for clip, motion in zip(clips, motions)
              if motion.fps < model_fps and motion.n_frames < clip.frames]
    if not sparse:
        return None
    return (f"{len(sparse)} clip(s) are keyed below the model's {model_fps:.4g} fps, so {missing} misses "
            f"captured detail: {', '.join(sparse)}; re-import them (Import keys every captured frame)")
