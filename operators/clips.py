"""Clip files: import BVH / ASF+AMC clips into the clip list (re-imports refresh), export BVH.

Import keeps the scene's settings unless asked (as Blender's BVH importer
does): by default each clip is keyed at the scene's frame rate, resampled by
the core (slerp for rotations, linear for translations) through
:func:`.bridge.at_scene_rate`, as every motion MotionTensor keys, so a 120 Hz
capture plays at its speed in a 24 fps scene with 24 keys per second.  Use
Clip Frame Rate keys every captured frame and sets the scene's rate to the
clip's instead.  The frame range is the user's too: Update Scene Duration sets
it to ``1 ..`` the longest imported clip's last key, like Build and Compare's Match
Scene Timing do with their result; off by default, because importing into a
scene that already holds an animation must not cut its range.  The clip list
keeps the capture's rate and frame count; the Action records the rate its keys
are at (``bridge.FPS_PROPERTY``), which is what every reader of the Action
(Build, Export BVH, Analyse, ...) goes by.

A file that cannot be read cancels its whole batch by default: Import is one
undo step and ranks repetitions over the batch, so importing the rest would
hand the user labels computed without the file they chose.  Skip Bad Files
imports the others and warns about each skipped file instead.

Operators stay thin: the core reads, writes and computes; :mod:`.bridge`
turns Motions into armatures and Actions and back.  Both are imported inside
``execute`` so that registering the extension stays cheap.  Every operator
runs headless (``bpy.ops.motion_tensor.import_clips(filepath=...)`` from a
``blender --background`` script or the ``bpy`` module): none needs an area.
"""

import os
import time

import bpy
from bpy.props import BoolProperty, CollectionProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from .scene_change import IMPORT_WARNING, SceneChange, change_scene_timing, error_text, output_path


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


class MOTION_TENSOR_OT_import_clips(bpy.types.Operator, ImportHelper):
    """Import motion-capture clips (BVH, or AMC with their ASF skeleton): one Action per clip, keyed at
    the scene's frame rate unless Use Clip Frame Rate is on"""

    bl_idname = "motion_tensor.import_clips"
    bl_label = "Import Mocap Clips"
    bl_options = {'REGISTER', 'UNDO'}

    filter_glob: StringProperty(options={'HIDDEN'})
    files: CollectionProperty(type=bpy.types.OperatorFileListElement, options={'HIDDEN', 'SKIP_SAVE'})
    directory: StringProperty(subtype='DIR_PATH', options={'HIDDEN', 'SKIP_SAVE'})
    asf_path: StringProperty(
        name="ASF Skeleton", subtype='FILE_PATH',
        description="Skeleton of the AMC clips; when empty it is found by name "
                    "(HDM_<actor>.asf beside the clips or in ../asf, <subject>.asf for CMU)")
    skip_bad_files: BoolProperty(
        name="Skip Bad Files", default=False,
        description="Import the readable files and warn about the others, instead of cancelling")
    use_clip_frame_rate: BoolProperty(
        name="Use Clip Frame Rate", default=False,
        description="Key every captured frame and set the scene's frame rate to the clip's, instead of "
                    "resampling the clip to the scene's frame rate")
    update_scene_duration: BoolProperty(
        name="Update Scene Duration", default=False,
        description="Set the scene's frame range to the longest imported clip")

    def execute(self, context):
        from . import bridge

        scene = context.scene
        started = time.perf_counter()
        window_manager = context.window_manager
        scene_rate = bridge.scene_rate(scene)
        with SceneChange(self, context, "Cannot import") as change:
            paths = _file_paths(self)
            if not paths:
                raise LookupError("no files given: set 'filepath', or 'files' and 'directory'")
            first = len(scene.motion_tensor.clips)
            window_manager.progress_begin(0, 2 * len(paths))
            try:
                motions, skipped = self._read(paths, window_manager)
                listed = {c.source_path: c for c in scene.motion_tensor.clips}
                new = [m for m in motions if os.path.abspath(m.source) not in listed]
                labels = dict(zip((m.source for m in new), _batch_labels(scene, [m.source for m in new])))
                created, refreshed, resampled, longest = set(), [], set(), 0
                for done, motion in enumerate(motions):
                    clip = listed.get(os.path.abspath(motion.source))
                    if clip is None:
                        clip = _new_clip(scene, motion, labels[motion.source])
                    else:  # a file already listed is read again, keeping its labels
                        refreshed.append(clip)
                    keyed = motion if self.use_clip_frame_rate else bridge.at_scene_rate(motion, scene)
                    if keyed is not motion:
                        resampled.add(f"{motion.fps:.4g}")
                    created.add(_key_clip(context, bridge, clip, motion, keyed))
                    longest = max(longest, keyed.n_frames)
                    window_manager.progress_update(len(paths) + done + 1)
            finally:
                window_manager.progress_end()
            clips = scene.motion_tensor.clips[first:] + refreshed
            if not clips:
                raise ValueError(f"none of the {len(paths)} files could be imported")
            self._update_scene(scene, clips, longest)
            partial = partial_read_warning(clips)
            if partial:
                self.report({'WARNING'}, partial)
            scene.motion_tensor.active_clip_index = len(scene.motion_tensor.clips) - 1
            n_new = len(created - {None})
            self.report({'INFO'}, f"Imported {len(clips) - len(refreshed)} clips on {n_new or 'existing'} "
                                  f"armature(s) in {time.perf_counter() - started:.2f} s"
                                  + (f", refreshed {len(refreshed)} already listed" if refreshed else "")
                                  + (f", resampled from {'/'.join(sorted(resampled))} fps to the scene's "
                                     f"{scene_rate:.4g} fps" if resampled else "")
                                  + (f", skipped {len(skipped)}" if skipped else ""))
        return change.result

    def _update_scene(self, scene, clips, n_frames: int) -> None:
        """The scene's rate, and range ``1 .. n_frames``, as the options ask; a warning when the clips'
        rates differ and the scene can play only one of them."""
        from ..motion_tensor.rates import same_rate
        asked = [name for name, on in (("Use Clip Frame Rate", self.use_clip_frame_rate),
                                       ("Update Scene Duration", self.update_scene_duration)) if on]
        if not asked:
            return
        change_scene_timing(self, scene, clips[-1].fps if self.use_clip_frame_rate else None,
                            n_frames if self.update_scene_duration else None,
                            f"untick {' and '.join(asked)} to keep it")
        if self.use_clip_frame_rate and any(not same_rate(c.fps, clips[-1].fps) for c in clips):
            rates = sorted({round(c.fps, 6) for c in clips})
            self.report({'WARNING'}, f"Clips have different frame rates {rates}; the scene "
                                     f"plays at {clips[-1].fps:g} fps")

    def _read(self, paths, window_manager):
        """The readable files' Motions (through the core's format table) and the skipped paths."""
        from ..motion_tensor.formats import load_many

        skipped = []

        def skip(path, error):
            if not self.skip_bad_files:
                raise ValueError(f"{os.path.basename(path)}: {error_text(error)}") from error
            skipped.append(path)
            self.report({'WARNING'}, f"Skipped {os.path.basename(path)}: {error_text(error)}")

        motions = load_many(paths, asf=bpy.path.abspath(self.asf_path) if self.asf_path else None,
                            on_error=skip, progress=lambda done, _: window_manager.progress_update(done))
        return motions, skipped

    def invoke(self, context, event):
        from ..motion_tensor.formats import clip_file_filter
        self.filter_glob = clip_file_filter()  # the core's format table, read when the browser opens
        return super().invoke(context, event)


def _batch_labels(scene, paths) -> list[dict]:
    """HDM05/CMU labels of the new clips, repetitions ranked among the scene's clips and these."""
    from ..motion_tensor.formats.naming import clip_labels

    known = [os.path.splitext(os.path.basename(c.source_path))[0] for c in scene.motion_tensor.clips]
    stems = [os.path.splitext(os.path.basename(p))[0] for p in paths]
    return clip_labels(known + stems)[len(known):]


def _new_clip(scene, motion, labels: dict):
    clip = scene.motion_tensor.clips.add()
    clip.name = motion.name
    for mode in ("actor", "style", "repetition"):
        setattr(clip, mode, str(labels.get(mode) or motion.labels.get(mode) or ""))
    return clip


def _key_clip(context, bridge, clip, motion, keyed):
    """Key ``keyed`` (``motion`` at the rate its keys go at) for ``clip`` (its own Action, rewritten,
    when it has one) on its skeleton's armature; the clip keeps ``motion``'s rate and frame count.

    Returns the armature when it had to be made.
    """
    skeleton = motion.skeleton
    obj = bridge.find_armature(skeleton, context.scene.objects)
    made = None
    if obj is None:
        obj = made = bridge.create_armature(context, skeleton, _armature_name(skeleton, motion))
    clip.action = bridge.write_action(obj, keyed, action=clip.action, name=clip.name)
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


def clip_timing(clip) -> str:
    """One line for the Clips panel: the capture's rate and length, and the rate its keys play at."""
    from ..motion_tensor.rates import same_rate
    from .bridge import FPS_PROPERTY
    captured = f"Captured at {clip.fps:.4g} fps, {clip.frames} frames"
    keyed = float(clip.action.get(FPS_PROPERTY, 0.0)) if clip.action is not None else 0.0
    if not keyed:
        return captured
    if same_rate(keyed, clip.fps):
        return captured + ", keyed frame for frame"
    return captured + f", keyed at {keyed:.4g} fps"


def active_clip_armature(context):
    from . import bridge
    obj = context.view_layer.objects.active
    return obj if bridge.is_motion_tensor_armature(obj) and obj.animation_data \
        and obj.animation_data.action else None


class NeedsClipArmature:
    """Operator mixin: available when the active object is a MotionTensor armature with an Action."""

    @classmethod
    def poll(cls, context):
        if active_clip_armature(context) is None:
            cls.poll_message_set("Make an armature imported by MotionTensor, with an Action, active")
            return False
        return True


class MOTION_TENSOR_OT_export_bvh(NeedsClipArmature, bpy.types.Operator, ExportHelper):
    """Export the active MotionTensor armature's Action as a BVH file"""

    bl_idname = "motion_tensor.export_bvh"
    bl_label = "Export BVH"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".bvh"
    filter_glob: StringProperty(default="*.bvh", options={'HIDDEN'})

    def execute(self, context):
        from ..motion_tensor.formats.bvh import save_bvh
        from . import bridge

        obj = active_clip_armature(context)
        with SceneChange(self, context, f"Cannot export {obj.name}") as change:
            path = output_path(self.filepath, self.filename_ext)
            motion = bridge.motion_from_action(obj)
            save_bvh(motion, path)
            self.report({'INFO'}, f"Wrote {motion.n_frames} frames of {motion.name!r} to {path}")
        return change.result


def menu_import(self, context):
    self.layout.operator(MOTION_TENSOR_OT_import_clips.bl_idname,
                         text="Mocap Clips for MotionTensor")


def menu_export(self, context):
    self.layout.operator(MOTION_TENSOR_OT_export_bvh.bl_idname, text="MotionTensor Clip (.bvh)")


classes = (
    MOTION_TENSOR_OT_import_clips,
    MOTION_TENSOR_OT_export_bvh,
)


def register():
    bpy.types.TOPBAR_MT_file_import.append(menu_import)
    bpy.types.TOPBAR_MT_file_export.append(menu_export)


def unregister():
    bpy.types.TOPBAR_MT_file_export.remove(menu_export)
    bpy.types.TOPBAR_MT_file_import.remove(menu_import)
