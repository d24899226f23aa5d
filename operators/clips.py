"""Clip operators: import BVH / ASF+AMC clips, export BVH, edit labels, show physics features.

Operators stay thin: the core reads, writes and computes; :mod:`.bridge`
turns Motions into armatures and Actions and back.  Both are imported inside
``execute`` so that registering the extension stays cheap.  Every operator
runs headless (``bpy.ops.motion_tensor.import_clips(filepath=...)`` from a
``blender --background`` script or the ``bpy`` module): none needs an area.
"""

import os
import time

import bpy
from bpy.props import BoolProperty, CollectionProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

#: Custom properties the feature Empty carries, animated: COM acceleration per Blender axis (m/s^2).
COM_ACCELERATION_PROPERTIES = ("com_acceleration_x", "com_acceleration_y", "com_acceleration_z")


class _Batch:
    """Everything one import creates, so that a failure can remove exactly that."""

    def __init__(self, scene):
        self.clips = scene.motion_tensor.clips
        self.first_clip = len(self.clips)
        self.actions = []
        self.objects = []

    def discard_from(self, n_actions: int, n_objects: int) -> None:
        """Remove the actions and objects created after the given counts (a skipped file's)."""
        for action in self.actions[n_actions:]:
            bpy.data.actions.remove(action)
        for obj in self.objects[n_objects:]:
            armature = obj.data
            bpy.data.objects.remove(obj)
            bpy.data.armatures.remove(armature)
        del self.actions[n_actions:]
        del self.objects[n_objects:]

    def discard(self) -> None:
        while len(self.clips) > self.first_clip:
            self.clips.remove(len(self.clips) - 1)
        self.discard_from(0, 0)


def _file_paths(operator) -> list[str]:
    """The operator's files: ``files`` in ``directory`` (multi-select) or ``filepath``.

    Paths starting with ``//`` are relative to the .blend file, as elsewhere in Blender.
    """
    names = [f.name for f in operator.files if f.name]
    if names:
        return [bpy.path.abspath(os.path.join(operator.directory, n)) for n in names]
    return [bpy.path.abspath(operator.filepath)] if operator.filepath else []


def _armature_name(skeleton, motion) -> str:
    source = skeleton.metadata.get("source")
    return os.path.splitext(os.path.basename(source))[0] if source else motion.name


class MOTION_TENSOR_OT_import_clips(bpy.types.Operator, ImportHelper):
    """Import motion-capture clips (BVH, or AMC with their ASF skeleton): one Action per clip"""

    bl_idname = "motion_tensor.import_clips"
    bl_label = "Import Mocap Clips"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".bvh"
    filter_glob: StringProperty(default="*.bvh;*.amc", options={'HIDDEN'})
    files: CollectionProperty(type=bpy.types.OperatorFileListElement, options={'HIDDEN', 'SKIP_SAVE'})
    directory: StringProperty(subtype='DIR_PATH', options={'HIDDEN', 'SKIP_SAVE'})
    asf_path: StringProperty(
        name="ASF Skeleton", subtype='FILE_PATH',
        description="Skeleton of the AMC clips; when empty it is found by name "
                    "(HDM_<actor>.asf beside the clips or in ../asf, <subject>.asf for CMU)")
    skip_bad_files: BoolProperty(
        name="Skip Bad Files", default=False,
        description="Import the readable files and warn about the others, instead of cancelling")
    match_scene_timing: BoolProperty(
        name="Match Scene Timing", default=True,
        description="Set the scene's frame rate and frame range to the imported clips")

    def execute(self, context):
        from . import bridge

        paths = _file_paths(self)
        if not paths:
            self.report({'ERROR'}, "No files given: set 'filepath', or 'files' and 'directory'")
            return {'CANCELLED'}
        started = time.perf_counter()
        batch = _Batch(context.scene)
        labels = _batch_labels(context.scene, paths)
        skeletons = {}
        skipped = []
        window_manager = context.window_manager
        window_manager.progress_begin(0, len(paths))
        try:
            for done, (path, clip_labels) in enumerate(zip(paths, labels)):
                n_actions, n_objects = len(batch.actions), len(batch.objects)
                try:
                    motion = _read_clip(path, self.asf_path, skeletons)
                    _add_clip(context, batch, bridge, motion, path, clip_labels)
                except (ValueError, OSError) as error:  # MotionTensorError is a ValueError
                    batch.discard_from(n_actions, n_objects)
                    if not self.skip_bad_files:
                        batch.discard()
                        self.report({'ERROR'}, f"Cannot import {os.path.basename(path)}: {error}")
                        return {'CANCELLED'}
                    skipped.append(path)
                    self.report({'WARNING'}, f"Skipped {os.path.basename(path)}: {error}")
                window_manager.progress_update(done + 1)
        except BaseException:
            batch.discard()
            raise
        finally:
            window_manager.progress_end()
        clips = batch.clips[batch.first_clip:]
        if not clips:
            self.report({'ERROR'}, f"None of the {len(paths)} files could be imported")
            return {'CANCELLED'}
        if self.match_scene_timing:
            shown = [o.animation_data.action for o in {c.armature for c in clips}]
            rates = sorted({round(c.fps, 6) for c in clips})
            bridge.set_scene_timing(context.scene, clips[-1].fps,
                                    max(int(a.frame_range[1]) for a in shown))
            if len(rates) > 1:
                self.report({'WARNING'}, f"Clips have different frame rates {rates}; the scene "
                                         f"plays at {clips[-1].fps:g} fps")
        context.scene.motion_tensor.active_clip_index = len(batch.clips) - 1
        self.report({'INFO'}, f"Imported {len(clips)} clips on {len(batch.objects) or 'existing'} "
                              f"armature(s) in {time.perf_counter() - started:.2f} s"
                              + (f", skipped {len(skipped)}" if skipped else ""))
        return {'FINISHED'}

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "asf_path")
        layout.prop(self, "skip_bad_files")
        layout.prop(self, "match_scene_timing")


def _read_clip(path: str, asf_path: str, skeletons: dict):
    """The Motion in ``path``; ASF skeletons are read once per batch."""
    from ..motion_tensor.formats import load, read_asf
    from ..motion_tensor.formats.asf_amc import find_skeleton

    if os.path.splitext(path)[1].lower() != ".amc":
        return load(path)
    asf = bpy.path.abspath(asf_path) if asf_path else str(find_skeleton(path))
    if asf not in skeletons:
        skeletons[asf] = read_asf(asf)
    return load(path, skeleton=skeletons[asf])


def _batch_labels(scene, paths) -> list[dict]:
    """HDM05/CMU labels of the new clips, repetitions ranked among the scene's clips and these."""
    from ..motion_tensor.formats.naming import clip_labels

    known = [os.path.splitext(os.path.basename(c.source_path))[0] for c in scene.motion_tensor.clips]
    stems = [os.path.splitext(os.path.basename(p))[0] for p in paths]
    return clip_labels(known + stems)[len(known):]


def _add_clip(context, batch: _Batch, bridge, motion, path: str, labels: dict) -> None:
    skeleton = motion.skeleton
    obj = bridge.find_armature(skeleton, context.scene.objects)
    if obj is None:
        obj = bridge.create_armature(context, skeleton, _armature_name(skeleton, motion))
        batch.objects.append(obj)
    action = bridge.write_action(obj, motion)
    batch.actions.append(action)
    clip = batch.clips.add()
    clip.name = action.name
    clip.action = action
    clip.armature = obj
    clip.actor = str(labels.get("actor") or motion.labels.get("actor") or "")
    clip.style = str(labels.get("style") or motion.labels.get("style") or "")
    clip.repetition = str(labels.get("repetition") or motion.labels.get("repetition") or "")
    clip.source_path = os.path.abspath(path)
    clip.fps = motion.fps
    clip.frames = motion.n_frames


def _active_motion_tensor_armature(context):
    from . import bridge
    obj = context.view_layer.objects.active
    return obj if bridge.is_motion_tensor_armature(obj) and obj.animation_data \
        and obj.animation_data.action else None


class _NeedsClipArmature:
    """Operator mixin: available when the active object is a MotionTensor armature with an Action."""

    @classmethod
    def poll(cls, context):
        if _active_motion_tensor_armature(context) is None:
            cls.poll_message_set("Make an armature imported by MotionTensor, with an Action, active")
            return False
        return True


class MOTION_TENSOR_OT_export_bvh(_NeedsClipArmature, bpy.types.Operator, ExportHelper):
    """Export the active MotionTensor armature's Action as a BVH file"""

    bl_idname = "motion_tensor.export_bvh"
    bl_label = "Export BVH"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".bvh"
    filter_glob: StringProperty(default="*.bvh", options={'HIDDEN'})

    def execute(self, context):
        from ..motion_tensor.formats.bvh import save_bvh
        from ..motion_tensor.errors import MotionTensorError
        from . import bridge

        obj = _active_motion_tensor_armature(context)
        try:
            motion = bridge.motion_from_action(obj)
            save_bvh(motion, self.filepath)
        except (MotionTensorError, OSError) as error:
            self.report({'ERROR'}, f"Cannot export {obj.name}: {error}")
            return {'CANCELLED'}
        self.report({'INFO'}, f"Wrote {motion.n_frames} frames of {motion.name!r} to {self.filepath}")
        return {'FINISHED'}


def _target_clips(scene, clip_index: int):
    clips = scene.motion_tensor.clips
    if clip_index >= 0:
        return [clips[clip_index]] if clip_index < len(clips) else []
    selected = [c for c in clips if c.select]
    if selected:
        return selected
    active = scene.motion_tensor.active_clip_index
    return [clips[active]] if 0 <= active < len(clips) else []


class MOTION_TENSOR_OT_set_labels(bpy.types.Operator):
    """Set actor, style and repetition labels of the selected clips (empty fields stay unchanged)"""

    bl_idname = "motion_tensor.set_labels"
    bl_label = "Set Clip Labels"
    bl_options = {'REGISTER', 'UNDO'}

    clip_index: IntProperty(
        name="Clip", default=-1, min=-1,
        description="Index of the clip to label; -1 labels the selected clips (or the active one)")
    actor: StringProperty(name="Actor")
    style: StringProperty(name="Style")
    repetition: StringProperty(name="Repetition")

    def invoke(self, context, event):
        clips = _target_clips(context.scene, self.clip_index)
        if clips:
            self.actor, self.style, self.repetition = clips[0].actor, clips[0].style, clips[0].repetition
        return context.window_manager.invoke_props_dialog(self)

    def execute(self, context):
        clips = _target_clips(context.scene, self.clip_index)
        if not clips:
            self.report({'ERROR'}, "No clip to label: select clips or give clip_index")
            return {'CANCELLED'}
        for clip in clips:
            for label in ("actor", "style", "repetition"):
                value = getattr(self, label).strip()
                if value:
                    setattr(clip, label, value)
        self.report({'INFO'}, f"Labelled {len(clips)} clip(s)")
        return {'FINISHED'}


class MOTION_TENSOR_OT_show_features(_NeedsClipArmature, bpy.types.Operator):
    """Show the whole-body centre of mass as an animated Empty, with its acceleration as F-curves.

    In the Graph Editor the Empty's com_acceleration_z curve is the paper's
    Figure 1: flight phases sit at -9.81 m/s^2.
    """

    bl_idname = "motion_tensor.show_features"
    bl_label = "Show Physics Features"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        from ..motion_tensor.errors import MotionTensorError
        from ..motion_tensor.physics import center_of_mass, com_acceleration
        from . import bridge

        obj = _active_motion_tensor_armature(context)
        action = obj.animation_data.action
        try:
            motion = bridge.motion_from_action(obj)
            up_axis = motion.skeleton.up_axis
            com = bridge.to_blender_space(center_of_mass(motion).body, up_axis)
            acceleration = bridge.to_blender_space(com_acceleration(motion), up_axis)
        except MotionTensorError as error:
            self.report({'ERROR'}, f"Cannot compute features of {action.name}: {error}")
            return {'CANCELLED'}
        name = f"{action.name} COM"
        empty = bpy.data.objects.get(name)
        created = empty is None or empty.type != 'EMPTY'
        if created:
            empty = bpy.data.objects.new(name, None)
            empty.empty_display_type = 'SPHERE'
            empty.empty_display_size = 0.05
            (context.collection or context.scene.collection).objects.link(empty)
        # Parented to the armature, so the COM follows wherever the armature is placed.
        empty.parent = obj
        empty.matrix_parent_inverse.identity()
        for prop, values in zip(COM_ACCELERATION_PROPERTIES, acceleration.T):
            empty[prop] = 0.0
            empty.id_properties_ui(prop).update(description="Centre-of-mass acceleration (m/s^2)",
                                                subtype='ACCELERATION')
        curves = [("location", i, "Center of Mass", com[:, i]) for i in range(3)]
        curves += [(f'["{prop}"]', 0, "COM Acceleration", values)
                   for prop, values in zip(COM_ACCELERATION_PROPERTIES, acceleration.T)]
        previous = empty.animation_data.action if empty.animation_data else None
        try:
            bridge.write_object_curves(empty, curves, motion.fps, action=previous,
                                       name=f"{action.name} features")
        except BaseException:
            if created:
                bpy.data.objects.remove(empty)
            raise
        self.report({'INFO'}, f"{name}: {motion.n_frames} frames of centre of mass and acceleration; "
                              f"lowest vertical acceleration {acceleration[:, 2].min():.2f} m/s^2")
        return {'FINISHED'}


def menu_import(self, context):
    self.layout.operator(MOTION_TENSOR_OT_import_clips.bl_idname,
                         text="Mocap Clips for MotionTensor (.bvh, .amc)")


def menu_export(self, context):
    self.layout.operator(MOTION_TENSOR_OT_export_bvh.bl_idname, text="MotionTensor Clip (.bvh)")


classes = (
    MOTION_TENSOR_OT_import_clips,
    MOTION_TENSOR_OT_export_bvh,
    MOTION_TENSOR_OT_set_labels,
    MOTION_TENSOR_OT_show_features,
)


def register():
    bpy.types.TOPBAR_MT_file_import.append(menu_import)
    bpy.types.TOPBAR_MT_file_export.append(menu_export)


def unregister():
    bpy.types.TOPBAR_MT_file_export.remove(menu_export)
    bpy.types.TOPBAR_MT_file_import.remove(menu_import)
