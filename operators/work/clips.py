"""Clip files: import BVH / ASF+AMC clips into the clip list (re-imports refresh), export BVH.

Import keeps the scene's settings unless asked (as Blender's BVH importer
does): by default each clip keys every captured frame at its own time on the
scene's timeline (:func:`..bridge.timing.clip_key_frames`; fractional frames, as
io_anim_bvh's Scale FPS, linear between them), so a 120 Hz capture plays at its
speed in a 24 fps scene and its Action holds every sample: Build, Compare and
Analyse read the keys at their times, at the clip's rate, and build what a
clip-rate import builds.  Use Clip Frame Rate keys every captured frame on a
whole frame and sets the scene's rate to the clip's instead.  The frame range
is the user's too: Update Scene Duration sets it to ``1 ..`` the longest
imported clip's last key, like Build and Compare's Match Scene Timing do with
their result; off by default, because importing into a scene that already
holds an animation must not cut its range.  The clip list keeps the capture's
rate and frame count; the Action records the rate of its keys
(:data:`..names.FPS_PROPERTY`, the capture's).  Export BVH writes the Action at
its speed at the scene's rate (resampled by the core when its keys are at
another), as Blender's exporters bake at the scene's frames.

A file that cannot be read cancels its whole batch by default: Import is one
undo step and ranks repetitions over the batch, so importing the rest would
hand the user labels computed without the file they chose.  Skip Bad Files
imports the others and warns about each skipped file instead.
"""

from __future__ import annotations

import math
import os
import time

import bpy

from ...motion_tensor.formats import load_many
from ...motion_tensor.formats.bvh import save_bvh
from ...motion_tensor.formats.naming import clip_labels
from ...motion_tensor.rates import same_rate
from ..bridge.armature import active_clip_armature, create_armature, find_armature
from ..bridge.clip_actions import motion_from_action, write_action
from ..bridge.timing import FRAME_TOLERANCE, at_scene_rate, clip_key_frames
from ..names import IMPORT_WARNING, NATURAL_MODES
from ..scene_change import FRAME_START, change_scene_timing, error_text, output_path, scene_rate


def _file_paths(operator) -> list[str]:
    """The operator's files: ``files`` in ``directory`` (multi-select) or ``filepath``.

    Paths starting with ``//`` are relative to the .blend file, as elsewhere in Blender.
    """
    names = [f.name for f in operator.files if f.name]
    paths = [os.path.join(operator.directory, n) for n in names] or [operator.filepath] * bool(operator.filepath)
    return list(dict.fromkeys(os.path.abspath(bpy.path.abspath(p)) for p in paths))


def _armature_name(skeleton, motion) -> str:
    source = skeleton.metadata.get("source")
    return os.path.splitext(os.path.basename(source))[0] if source else motion.name


def import_clips(operator, context) -> None:
    """Import Mocap Clips: the operator's files read by the core, keyed on their skeletons' armatures."""
    scene = context.scene
    started = time.perf_counter()
    window_manager = context.window_manager
    rate = scene_rate(scene)
    paths = _file_paths(operator)
    if not paths:
        raise LookupError("no files given: set 'filepath', or 'files' and 'directory'")
    first = len(scene.motion_tensor.clips)
    window_manager.progress_begin(0, 2 * len(paths))
    try:
        motions, skipped = _read(operator, paths, window_manager)
        listed = {c.source_path: c for c in scene.motion_tensor.clips}
        new = [m for m in motions if os.path.abspath(m.source) not in listed]
        labels = dict(zip((m.source for m in new), _batch_labels(scene, [m.source for m in new])))
        created, refreshed, own_rates, longest = set(), [], set(), 0
        for done, motion in enumerate(motions):
            clip = listed.get(os.path.abspath(motion.source))
            if clip is None:
                clip = _new_clip(scene, motion, labels[motion.source])
            else:  # a file already listed is read again, keeping its labels
                refreshed.append(clip)
            frames = None if operator.use_clip_frame_rate else clip_key_frames(motion, scene)
            if frames is not None:
                own_rates.add(f"{motion.fps:.4g}")
            created.add(_key_clip(context, clip, motion, frames))
            # the scene frames up to its last key, a fractional one included
            longest = max(longest, math.ceil(clip.action.frame_range[1] - FRAME_TOLERANCE) - FRAME_START + 1)
            window_manager.progress_update(len(paths) + done + 1)
    finally:
        window_manager.progress_end()
    clips = scene.motion_tensor.clips[first:] + refreshed
    if not clips:
        raise ValueError(f"none of the {len(paths)} files could be imported")
    _update_scene(operator, scene, clips, longest)
    partial = partial_read_warning(clips)
    if partial:
        operator.report({'WARNING'}, partial)
    scene.motion_tensor.active_clip_index = len(scene.motion_tensor.clips) - 1
    n_new = len(created - {None})
    operator.report({'INFO'}, f"Imported {len(clips) - len(refreshed)} clips on {n_new or 'existing'} "
                              f"armature(s) in {time.perf_counter() - started:.2f} s"
                              + (f", refreshed {len(refreshed)} already listed" if refreshed else "")
                              + (f", keyed at their own {'/'.join(sorted(own_rates))} fps on the scene's "
                                 f"{rate:.4g} fps timeline" if own_rates else "")
                              + (f", skipped {len(skipped)}" if skipped else ""))


def _update_scene(operator, scene, clips, n_frames: int) -> None:
    """The scene's rate, and range ``1 .. n_frames``, as the options ask; a warning when the clips'
    rates differ and the scene can play only one of them."""
    asked = [name for name, on in (("Use Clip Frame Rate", operator.use_clip_frame_rate),
                                   ("Update Scene Duration", operator.update_scene_duration)) if on]
    if not asked:
        return
    change_scene_timing(operator, scene, clips[-1].fps if operator.use_clip_frame_rate else None,
                        n_frames if operator.update_scene_duration else None,
                        f"untick {' and '.join(asked)} to keep it")
    if operator.use_clip_frame_rate and any(not same_rate(c.fps, clips[-1].fps) for c in clips):
        rates = sorted({round(c.fps, 6) for c in clips})
        operator.report({'WARNING'}, f"Clips have different frame rates {rates}; the scene "
                                     f"plays at {clips[-1].fps:g} fps")


def _read(operator, paths, window_manager):
    """The readable files' Motions (through the core's format table) and the skipped paths."""
    skipped = []

    def skip(path, error):
        if not operator.skip_bad_files:
            raise ValueError(f"{os.path.basename(path)}: {error_text(error)}") from error
        skipped.append(path)
        operator.report({'WARNING'}, f"Skipped {os.path.basename(path)}: {error_text(error)}")

    motions = load_many(paths, asf=bpy.path.abspath(operator.asf_path) if operator.asf_path else None,
                        on_error=skip, progress=lambda done, _: window_manager.progress_update(done))
    return motions, skipped


def _batch_labels(scene, paths) -> list[dict]:
    """HDM05/CMU labels of the new clips, repetitions ranked among the scene's clips and these."""
    known = [os.path.splitext(os.path.basename(c.source_path))[0] for c in scene.motion_tensor.clips]
    stems = [os.path.splitext(os.path.basename(p))[0] for p in paths]
    return clip_labels(known + stems)[len(known):]


def _new_clip(scene, motion, labels: dict):
    clip = scene.motion_tensor.clips.add()
    clip.name = motion.name
    for mode in NATURAL_MODES:
        setattr(clip, mode, str(labels.get(mode) or motion.labels.get(mode) or ""))
    return clip


def _key_clip(context, clip, motion, frames):
    """Key ``motion`` on ``frames`` (its frames' scene frames; None: the whole frames) for ``clip`` (its
    own Action, rewritten, when it has one) on its skeleton's armature; the clip keeps ``motion``'s rate
    and frame count.

    Returns the armature when it had to be made.
    """
    skeleton = motion.skeleton
    obj = find_armature(skeleton, context.scene.objects)
    made = None
    if obj is None:
        obj = made = create_armature(context, skeleton, _armature_name(skeleton, motion))
    clip.action = write_action(obj, motion, action=clip.action, name=clip.name, frames=frames)
    clip.name = clip.action.name
    clip.armature = obj
    clip.source_path = os.path.abspath(motion.source)
    clip.fps = motion.fps
    clip.frames = motion.n_frames
    warning = _partial_read(motion)
    if warning:
        clip[IMPORT_WARNING] = warning
    else:  # read whole this time
        clip.pop(IMPORT_WARNING, None)
    return made


def _partial_read(motion) -> str:
    """What the reader left out of ``motion``'s file, in a few words ('' when it read it whole)."""
    truncated = motion.metadata.get("truncated")
    if truncated:
        return f"truncated, kept {truncated['kept']} of {truncated['declared']} frames"
    return "; ".join(motion.metadata.get("warnings", ()))


def partial_read_warning(clips) -> str | None:
    """One warning naming the clips whose files were not read whole and what was kept (Import says it,
    Build repeats it for the clips it uses); None when every file was read whole."""
    partial = [f"{os.path.basename(c.source_path) or c.name}: {c[IMPORT_WARNING]}" for c in clips
               if c.get(IMPORT_WARNING)]
    if not partial:
        return None
    return f"{len(partial)} clip file(s) were not read whole: {'; '.join(partial)}"


def export_bvh(operator, context) -> None:
    """Export BVH: the active MotionTensor armature's Action as a BVH file, at its speed at the scene's
    rate (a clip keyed at its own rate resampled by the core)."""
    obj = active_clip_armature(context)
    path = output_path(operator.filepath, operator.filename_ext)
    motion = at_scene_rate(motion_from_action(obj), context.scene)
    save_bvh(motion, path)
    operator.report({'INFO'}, f"Wrote {motion.n_frames} frames of {motion.name!r} to {path}")
