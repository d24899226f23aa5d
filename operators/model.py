"""Model operators: build, synthesize, compare, render, rate, save and load a motion model.

Operators stay thin: the core builds, decomposes and synthesizes;
:mod:`.scene_model` keeps the model in the .blend; :mod:`.bridge` keys
Motions on armatures.  The core is imported inside the functions that need
it, so registering the extension stays cheap.  Every operator works headless
(``blender --background`` or the ``bpy`` module): none needs an area, and
failures report the error and return ``{'CANCELLED'}`` before anything in
the scene has changed.
"""

from __future__ import annotations

import csv
import json
import os
import time

import bpy
from bpy.props import EnumProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from ..panels.properties import RATING_ITEMS
from . import render
from .scene_model import (
    ModelSnapshot, format_ranks, has_model, label_value, parse_ranks, scene_model, scene_ranks,
    set_weights, show_model, store_model, update_statistics, weights_name, weights_of, working_model)

#: Object custom property naming the part a display armature plays (original, reconstruction, synthesis).
ROLE_PROPERTY = "motion_tensor_role"
#: Action custom property holding the synthesis weights as JSON.
WEIGHTS_PROPERTY = "motion_tensor_weights"
#: Action custom property marking the Action the live sliders rewrite.
LIVE_PROPERTY = "motion_tensor_live"
#: Natural modes a model is built over, in axis order.
NATURAL_MODES = ("actor", "style", "repetition")
#: Display colours (linear RGBA) of the three parts of a comparison.
ROLE_COLORS = {
    "original": (0.18, 0.32, 0.80, 1.0),
    "reconstruction": (0.90, 0.35, 0.08, 1.0),
    "synthesis": (0.15, 0.62, 0.25, 1.0),
}
ROLE_NAMES = {"original": "MT Original", "reconstruction": "MT Reconstruction",
              "synthesis": "MT Synthesis"}
RATING_GRADES = {key: grade for grade, (key, _, _) in enumerate(RATING_ITEMS, start=1)}

# --- armatures for display: the synthesis target, the compared original and reconstruction ----

def _role_object(scene, role: str):
    return next((o for o in scene.objects if o.get(ROLE_PROPERTY) == role), None)


def _remove_armature(obj) -> None:
    for child in list(obj.children):
        mesh = child.data
        bpy.data.objects.remove(child)
        if mesh is not None and mesh.users == 0:
            bpy.data.meshes.remove(mesh)
    armature = obj.data
    bpy.data.objects.remove(obj)
    if armature.users == 0:
        bpy.data.armatures.remove(armature)


def _role_material(role: str):
    name = f"MotionTensor {role.title()}"
    material = bpy.data.materials.get(name) or bpy.data.materials.new(name)
    material.diffuse_color = ROLE_COLORS[role]
    return material


def _display_armature(context, role: str, skeleton, created: list):
    """The scene's armature for ``role`` on ``skeleton``, made (with boxes) when missing or mismatched."""
    from . import bridge
    obj = _role_object(context.scene, role)
    if obj is not None and obj.data.get(bridge.SKELETON_ID_PROPERTY) == bridge.skeleton_fingerprint(skeleton):
        return obj
    if obj is not None:
        _remove_armature(obj)
    obj = bridge.create_armature(context, skeleton, ROLE_NAMES[role])
    created.append(obj)
    obj[ROLE_PROPERTY] = role
    material = _role_material(role)
    render.add_bone_boxes(obj, material)
    obj.color = ROLE_COLORS[role]
    obj.data.show_bone_colors = True
    palette = {"original": 'THEME04', "reconstruction": 'THEME01', "synthesis": 'THEME03'}[role]
    for bone in obj.data.bones:
        bone.color.palette = palette
    return obj


def _discard(created: list) -> None:
    for obj in created:
        if obj.name in bpy.data.objects:
            _remove_armature(obj)


def ensure_target(context, model, created: list):
    """The scene's synthesis target, made when none is set (or it was built for another skeleton)."""
    from . import bridge
    settings = context.scene.motion_tensor
    # Every synthesis is shown on one armature with the reference clip's bone lengths.
    skeleton = model.tensor.reference_skeleton
    target = settings.target
    if target is not None and target.data.get(bridge.SKELETON_ID_PROPERTY) == bridge.skeleton_fingerprint(skeleton):
        return target
    target = _display_armature(context, "synthesis", skeleton, created)
    settings.target = target
    return target


def synthesize_to(scene, target, action=None, name: str | None = None):
    """Synthesize the sliders' motion on ``target``: rewrite ``action`` in place, or make a new one."""
    from . import bridge
    model = working_model(scene)
    weights = weights_of(scene, model)
    motion = model.synthesize(weights, skeleton=model.tensor.reference_skeleton)
    # An existing Action with the same F-curves gets new key values in place (the live slider path).
    shown = target.animation_data.action if target.animation_data else None
    if action is None or action != shown or not bridge.overwrite_action_values(target, motion, action):
        action = bridge.write_action(target, motion, action=action, name=name or weights_name(weights))
    action[WEIGHTS_PROPERTY] = json.dumps({m: {str(k): v for k, v in e.items()} for m, e in weights.items()})
    return action, motion


def _live_action(target):
    """The Action the live sliders rewrite on ``target`` (kept when other Actions were shown)."""
    current = target.animation_data.action if target.animation_data else None
    if current is not None and current.get(LIVE_PROPERTY) == target.name:
        return current
    return next((a for a in bpy.data.actions if a.get(LIVE_PROPERTY) == target.name), None)


def synthesis_settings_changed(scene) -> None:
    """Update callback of the weights, ranks and live toggle: rewrite the live target's Action.

    Property updates cannot report to the user, so a failure is printed and
    the Action stays as it was.
    """
    settings = scene.motion_tensor
    if not settings.live or settings.target is None or not has_model(scene):
        return
    target = settings.target
    action = _live_action(target)
    try:
        if action is None:
            action, _ = synthesize_to(scene, target, name="MotionTensor Live")
            action[LIVE_PROPERTY] = target.name
        else:
            synthesize_to(scene, target, action=action)
    except (ValueError, LookupError) as error:
        print(f"MotionTensor: live synthesis failed: {error}")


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


class _NeedsModel:
    """Operator mixin: available once the scene holds a model."""

    @classmethod
    def poll(cls, context):
        if not has_model(context.scene):
            cls.poll_message_set("Build or load a model first")
            return False
        return True


# --- building ------------------------------------------------------------------------------------

def _label(text: str):
    text = text.strip()
    return int(text) if text.isdigit() else text


def _build_clips(scene):
    clips = [c for c in scene.motion_tensor.clips if c.select] or list(scene.motion_tensor.clips)
    return [c for c in clips if c.action is not None and c.armature is not None]


class MOTION_TENSOR_OT_build_model(bpy.types.Operator):
    """Build the motion model from the scene's clips (the selected ones, or all): preprocess,
    time-warp to the reference, stack the tensor and decompose it by N-mode SVD"""

    bl_idname = "motion_tensor.build_model"
    bl_label = "Build Model"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        from ..motion_tensor.errors import MotionTensorError
        from ..motion_tensor.tensor import build_tensor
        from ..motion_tensor.tensor.model import MotionModel
        from . import bridge

        scene = context.scene
        settings = scene.motion_tensor
        clips = _build_clips(scene)
        if not clips:
            self.report({'ERROR'}, "No clips to build from: import clips first")
            return {'CANCELLED'}
        unlabelled = [c.name for c in clips if not all(getattr(c, m).strip() for m in NATURAL_MODES)]
        if unlabelled:
            self.report({'ERROR'}, f"Clips without actor/style/repetition labels: {', '.join(unlabelled)}")
            return {'CANCELLED'}
        names = [c.name for c in clips]
        reference = settings.reference_clip or names[0]
        if reference not in names:
            self.report({'ERROR'}, f"Reference clip {reference!r} is not among the clips built from")
            return {'CANCELLED'}
        started = time.perf_counter()
        window_manager = context.window_manager
        window_manager.progress_begin(0, len(clips) + 3)
        created = []
        snapshot = ModelSnapshot(scene)
        try:
            motions = []
            for done, clip in enumerate(clips):
                motion = bridge.motion_from_action(clip.armature, clip.action, name=clip.name)
                motion.labels = {m: _label(getattr(clip, m)) for m in NATURAL_MODES}
                motions.append(motion)
                window_manager.progress_update(done + 1)
            tensor = build_tensor(motions, modes=NATURAL_MODES, layout=settings.layout,
                                  representation=settings.representation, reference=names.index(reference),
                                  features=settings.features, n_frames=settings.n_frames or None,
                                  fill=None if settings.fill == 'none' else settings.fill)
            window_manager.progress_update(len(clips) + 1)
            model = MotionModel(tensor)
            window_manager.progress_update(len(clips) + 2)
            store_model(scene, model)
            show_model(scene, model)
            target = ensure_target(context, model, created)
            action, _ = synthesize_to(scene, target)
            bridge.set_scene_timing(scene, tensor.fps, tensor.n_frames)
            window_manager.progress_update(len(clips) + 3)
        except (MotionTensorError, ValueError, LookupError) as error:
            _discard(created)
            snapshot.restore()
            self.report({'ERROR'}, f"Cannot build the model: {error}")
            return {'CANCELLED'}
        finally:
            window_manager.progress_end()
        imputed = int((~tensor.observed).sum())
        self.report({'INFO'}, f"Built a {settings.tensor_shape} model from {len(clips)} clips"
                              + (f" ({imputed} cells imputed)" if imputed else "")
                              + f" in {time.perf_counter() - started:.2f} s; E_total {settings.e_total:.3f} deg"
                              f"; {action.name!r} on {target.name}")
        return {'FINISHED'}


class MOTION_TENSOR_OT_synthesize(_NeedsModel, bpy.types.Operator):
    """Synthesize a motion from the sliders' weights as a new Action on the target armature"""

    bl_idname = "motion_tensor.synthesize"
    bl_label = "Synthesize"
    bl_options = {'REGISTER', 'UNDO'}

    weights: StringProperty(
        name="Weights", options={'SKIP_SAVE'},
        description='Optional JSON such as {"style": {"grabHighR": 0.5, "depositFloorR": 0.5}}: sets '
                    'these sliders first (entries of a named mode not given get 0)')
    action_name: StringProperty(name="Action Name", options={'SKIP_SAVE'},
                                description="Name of the new Action (default: after the weights)")

    def execute(self, context):
        scene = context.scene
        created = []
        snapshot = ModelSnapshot(scene)
        try:
            given = json.loads(self.weights) if self.weights.strip() else None
            model = scene_model(scene)
            if given is not None:
                set_weights(scene, given)
            target = ensure_target(context, model, created)
            action, motion = synthesize_to(scene, target, name=self.action_name or None)
        except (ValueError, KeyError, LookupError) as error:  # json errors are ValueErrors
            _discard(created)
            snapshot.restore()
            self.report({'ERROR'}, f"Cannot synthesize: {error}")
            return {'CANCELLED'}
        self.report({'INFO'}, f"Synthesized {motion.n_frames} frames as {action.name!r} on {target.name}")
        return {'FINISHED'}


# --- comparison, rendering, rating ---------------------------------------------------------------

def _compare_clip(scene, clip_index: int):
    clips = scene.motion_tensor.clips
    index = scene.motion_tensor.active_clip_index if clip_index < 0 else clip_index
    if not 0 <= index < len(clips):
        raise LookupError(f"clip index {index} is out of range for {len(clips)} clips")
    return clips[index]


def compare_cell(model, clip) -> dict:
    """The model's grid cell (labels as the model spells them) of a scene clip."""
    return {m: label_value(model, m, getattr(clip, m).strip()) for m in NATURAL_MODES}


def show_comparison(context, clip, ranks: dict, created: list):
    """Key the clip's aligned original and its reconstruction at ``ranks`` on the compare armatures."""
    from ..motion_tensor.tensor.metrics import e_mot
    from . import bridge

    scene = context.scene
    settings = scene.motion_tensor
    full = scene_model(scene)
    unknown = set(ranks) - set(full.ranks)
    if unknown:
        raise KeyError(f"ranks name modes {sorted(unknown)}; the model's modes are {list(full.ranks)}")
    model = working_model(scene, ranks)
    cell = compare_cell(full, clip)
    original = full.tensor.motion(cell)
    reconstruction = model.reconstruct(cell)
    error = e_mot(original, reconstruction)
    objects = {}
    for role, motion, label in (("original", original, "original"),
                                ("reconstruction", reconstruction, format_ranks(model.ranks))):
        obj = _display_armature(context, role, motion.skeleton, created)
        previous = obj.animation_data.action if obj.animation_data else None
        name = f"{clip.name} {label}"
        reuse = previous if previous is not None and previous.get(ROLE_PROPERTY) == role else None
        action = bridge.write_action(obj, motion, action=reuse, name=name)
        action.name = name
        action[ROLE_PROPERTY] = role
        objects[role] = obj
    offset = settings.compare_offset if settings.compare_display == 'SIDE_BY_SIDE' else 0.0
    objects["original"].location = (0.0, 0.0, 0.0)
    objects["reconstruction"].location = (offset, 0.0, 0.0)
    overlay = settings.compare_display == 'OVERLAY'
    objects["reconstruction"].show_in_front = overlay
    for boxes in objects["reconstruction"].children:
        # Overlaid, the reconstruction's boxes are drawn as wires in front of the solid original.
        boxes.display_type = 'WIRE' if overlay else 'TEXTURED'
        boxes.show_in_front = overlay
    settings.compare_clip = clip.name
    settings.compare_ranks = format_ranks(model.ranks)
    settings.compare_e_mot = error
    settings.compare_memory_percent = model.memory_percent()
    bridge.set_scene_timing(scene, original.fps, original.n_frames)
    return objects, error


class MOTION_TENSOR_OT_compare(_NeedsModel, bpy.types.Operator):
    """Show a clip and its reconstruction at reduced ranks side by side (or overlaid), with E_mot"""

    bl_idname = "motion_tensor.compare"
    bl_label = "Compare"
    bl_options = {'REGISTER', 'UNDO'}

    clip_index: IntProperty(name="Clip", default=-1, min=-1,
                            description="Index of the clip in the clip list; -1: the active clip")
    ranks: StringProperty(name="Ranks", options={'SKIP_SAVE'},
                          description="Ranks such as 'frame=30 dof=26'; empty: the Compare panel's "
                                      "ranks (modes not named keep full rank)")

    def execute(self, context):
        from ..motion_tensor.errors import MotionTensorError
        scene = context.scene
        created = []
        try:
            ranks = parse_ranks(self.ranks) if self.ranks.strip() else scene_ranks(scene, compare=True)
            clip = _compare_clip(scene, self.clip_index)
            _, error = show_comparison(context, clip, ranks, created)
        except (MotionTensorError, ValueError, KeyError, LookupError) as error_:
            _discard(created)
            self.report({'ERROR'}, f"Cannot compare: {error_}")
            return {'CANCELLED'}
        settings = scene.motion_tensor
        self.report({'INFO'}, f"{clip.name} at {settings.compare_ranks} "
                              f"({settings.compare_memory_percent:.1f} % memory): E_mot {error:.3f} deg")
        return {'FINISHED'}


def _parse_frames(text: str, scene) -> list[int]:
    if not text.strip():
        return [scene.frame_current]
    frames = []
    for item in text.replace(",", " ").split():
        if not item.lstrip("-").isdigit():
            raise ValueError(f"frames {text!r}: expected whole frame numbers such as '1 40 80'")
        frames.append(int(item))
    return frames


class MOTION_TENSOR_OT_render_comparison(_NeedsModel, bpy.types.Operator):
    """Render original | reconstruction | synthesis with Workbench into one PNG (one row per frame)"""

    bl_idname = "motion_tensor.render_comparison"
    bl_label = "Render Comparison"
    # Undoable: with no synthesis shown yet it makes the target armature and its Action.
    bl_options = {'REGISTER', 'UNDO'}

    filepath: StringProperty(name="File", subtype='FILE_PATH', default="//comparison.png",
                             description="PNG to write (// is the .blend's folder)")
    frames: StringProperty(name="Frames", default="",
                           description="Frames to render, e.g. '1 40 80'; empty: the current frame")
    resolution: IntProperty(name="Panel Size", default=360, min=64, max=4096,
                            description="Width and height of each panel in pixels")

    def invoke(self, context, event):
        context.window_manager.fileselect_add(self)
        return {'RUNNING_MODAL'}

    def execute(self, context):
        from ..motion_tensor.errors import MotionTensorError
        scene = context.scene
        settings = scene.motion_tensor
        started = time.perf_counter()
        path = bpy.path.abspath(self.filepath)
        if not path.lower().endswith(".png"):
            path += ".png"
        created = []
        try:
            frames = _parse_frames(self.frames, scene)
            original = _role_object(scene, "original")
            reconstruction = _role_object(scene, "reconstruction")
            if original is None or reconstruction is None:
                raise LookupError("nothing compared yet: run Compare first")
            target = settings.target
            if target is None or target.animation_data is None or target.animation_data.action is None:
                target = ensure_target(context, scene_model(scene), created)
                synthesize_to(scene, target)
            os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
            window_manager = context.window_manager
            window_manager.progress_begin(0, 3 * len(frames))
            try:
                render.render_panels(context, [original, reconstruction, target], path, frames, self.resolution,
                              progress=window_manager.progress_update)
            finally:
                window_manager.progress_end()
        except (MotionTensorError, ValueError, LookupError, OSError, RuntimeError) as error:
            _discard(created)
            self.report({'ERROR'}, f"Cannot render the comparison: {error}")
            return {'CANCELLED'}
        self.report({'INFO'}, f"Wrote {path}: {len(frames)} frame(s) x 3 panels in "
                              f"{time.perf_counter() - started:.2f} s")
        return {'FINISHED'}


class MOTION_TENSOR_OT_rate_comparison(bpy.types.Operator):
    """Store a rating of the compared reconstruction, with its ranks and E_mot"""

    bl_idname = "motion_tensor.rate_comparison"
    bl_label = "Rate Comparison"
    bl_options = {'REGISTER', 'UNDO'}

    rating: EnumProperty(name="Rating", items=RATING_ITEMS, default='GOOD',
                         description="The paper's scale, from excellent to poor")

    @classmethod
    def poll(cls, context):
        if not context.scene.motion_tensor.compare_ranks:
            cls.poll_message_set("Compare a clip first")
            return False
        return True

    def execute(self, context):
        settings = context.scene.motion_tensor
        clip = settings.clips.get(settings.compare_clip)
        item = settings.ratings.add()
        item.name = settings.compare_clip
        if clip is not None:
            item.actor, item.style, item.repetition = clip.actor, clip.style, clip.repetition
        item.ranks = settings.compare_ranks
        item.e_mot = settings.compare_e_mot
        item.memory_percent = settings.compare_memory_percent
        item.rating = self.rating
        settings.active_rating_index = len(settings.ratings) - 1
        self.report({'INFO'}, f"Rated {item.name} at {item.ranks} (E_mot {item.e_mot:.3f} deg): "
                              f"{bpy.types.UILayout.enum_item_name(item, 'rating', item.rating)}")
        return {'FINISHED'}


RATING_COLUMNS = ("clip", "actor", "style", "repetition", "ranks", "memory_percent", "e_mot_deg",
                  "rating", "grade")


class MOTION_TENSOR_OT_export_ratings(bpy.types.Operator, ExportHelper):
    """Write the stored ratings to CSV (clip, labels, ranks, memory %, E_mot, rating, grade 1-6)"""

    bl_idname = "motion_tensor.export_ratings"
    bl_label = "Export Ratings"
    bl_options = {'REGISTER'}

    filename_ext = ".csv"
    filter_glob: StringProperty(default="*.csv", options={'HIDDEN'})

    def execute(self, context):
        ratings = context.scene.motion_tensor.ratings
        if not len(ratings):
            self.report({'ERROR'}, "No ratings to export: compare a clip and rate it first")
            return {'CANCELLED'}
        path = bpy.path.abspath(self.filepath)
        try:
            with open(path + ".part", "w", newline="", encoding="utf-8") as f:
                writer = csv.writer(f)
                writer.writerow(RATING_COLUMNS)
                for r in ratings:
                    writer.writerow([r.name, r.actor, r.style, r.repetition, r.ranks,
                                     f"{r.memory_percent:.4f}", f"{r.e_mot:.6f}",
                                     r.rating.lower(), RATING_GRADES[r.rating]])
            os.replace(path + ".part", path)
        except OSError as error:
            self.report({'ERROR'}, f"Cannot write {path}: {error}")
            return {'CANCELLED'}
        self.report({'INFO'}, f"Wrote {len(ratings)} ratings to {path}")
        return {'FINISHED'}


# --- model files ---------------------------------------------------------------------------------

class MOTION_TENSOR_OT_save_model(_NeedsModel, bpy.types.Operator, ExportHelper):
    """Save the scene's motion model as a .npz model file"""

    bl_idname = "motion_tensor.save_model"
    bl_label = "Save Model"
    bl_options = {'REGISTER'}

    filename_ext = ".npz"
    filter_glob: StringProperty(default="*.npz", options={'HIDDEN'})

    def execute(self, context):
        from ..motion_tensor.errors import MotionTensorError
        path = bpy.path.abspath(self.filepath)
        try:
            scene_model(context.scene).save(path)
        except (MotionTensorError, OSError) as error:
            self.report({'ERROR'}, f"Cannot save the model to {path}: {error}")
            return {'CANCELLED'}
        self.report({'INFO'}, f"Saved the model to {path}")
        return {'FINISHED'}


class MOTION_TENSOR_OT_load_model(bpy.types.Operator, ImportHelper):
    """Load a .npz model file into the scene (packed into the .blend), with its sliders"""

    bl_idname = "motion_tensor.load_model"
    bl_label = "Load Model"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".npz"
    filter_glob: StringProperty(default="*.npz", options={'HIDDEN'})

    def execute(self, context):
        from ..motion_tensor.errors import MotionTensorError
        from ..motion_tensor.tensor.model import load_model
        from . import bridge

        scene = context.scene
        path = bpy.path.abspath(self.filepath)
        created = []
        snapshot = ModelSnapshot(scene)
        try:
            model = load_model(path)
            store_model(scene, model)
            show_model(scene, model)
            target = ensure_target(context, model, created)
            synthesize_to(scene, target)
            bridge.set_scene_timing(scene, model.tensor.fps, model.tensor.n_frames)
        except (MotionTensorError, OSError, ValueError, LookupError) as error:
            _discard(created)
            snapshot.restore()
            self.report({'ERROR'}, f"Cannot load the model {path}: {error}")
            return {'CANCELLED'}
        self.report({'INFO'}, f"Loaded {scene.motion_tensor.tensor_shape} from {path}")
        return {'FINISHED'}


classes = (
    MOTION_TENSOR_OT_build_model,
    MOTION_TENSOR_OT_synthesize,
    MOTION_TENSOR_OT_compare,
    MOTION_TENSOR_OT_render_comparison,
    MOTION_TENSOR_OT_rate_comparison,
    MOTION_TENSOR_OT_export_ratings,
    MOTION_TENSOR_OT_save_model,
    MOTION_TENSOR_OT_load_model,
)
