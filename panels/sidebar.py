"""The "Motion Tensor" tab of the 3D View sidebar: clips, model, synthesis, comparison (draw only).

Every value shown lives in ``scene.motion_tensor`` (operators/state.py) or
the model packed in the scene (operators/packed_model.py), and every button
is an operator (operators/clips.py, model.py, synthesis.py, compare.py), so
all of it can be driven headless as well.
"""

import bpy

from ..operators.names import CONFIDENCE_PROPERTY
from ..operators.packed_model import has_model, unreadable_reason
from ..operators.state import RATING_ITEMS, SESSION_RATING_ITEMS
from ..operators.weights import outside_hull, zero_modes
from .lines import clip_origin, clip_timing, quality_line, rougher_than_clips, session_status


class MOTION_TENSOR_UL_clips(bpy.types.UIList):
    """Imported clips with their editable natural-mode labels."""

    bl_idname = "MOTION_TENSOR_UL_clips"

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        row.prop(item, "include", text="", icon='MOD_LATTICE')
        row.prop(item, "select", text="")
        row.label(text=item.name, icon='ACTION')
        row.prop(item, "actor", text="")
        row.prop(item, "style", text="")
        row.prop(item, "repetition", text="")


class MOTION_TENSOR_UL_ratings(bpy.types.UIList):
    """Stored ratings: clip, ranks, E_mot and the rater's judgement."""

    bl_idname = "MOTION_TENSOR_UL_ratings"

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        row.label(text=item.name)
        row.label(text=item.ranks)
        row.label(text=f"{item.e_mot:.2f}°")
        row.prop(item, "rating", text="")


class _MotionTensorPanel:
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Motion Tensor"


def _has_model(context) -> bool:
    return has_model(context.scene) and not unreadable_reason(context.scene)


class _ModelPanel(_MotionTensorPanel):
    """A panel shown once the scene holds a model it can read."""

    @classmethod
    def poll(cls, context):
        return _has_model(context)


class VIEW3D_PT_motion_tensor_clips(_MotionTensorPanel, bpy.types.Panel):
    bl_label = "Clips"

    def draw(self, context):
        settings = context.scene.motion_tensor
        layout = self.layout
        header = layout.row()
        for text in ("Clip", "Actor", "Style", "Repetition"):
            header.label(text=text)
        layout.template_list(MOTION_TENSOR_UL_clips.bl_idname, "", settings, "clips",
                             settings, "active_clip_index", rows=4)
        if 0 <= settings.active_clip_index < len(settings.clips):
            clip = settings.clips[settings.active_clip_index]
            layout.label(text=clip_origin(clip), icon='FILE' if not clip.source_action else 'ACTION')
            layout.label(text=clip_timing(clip, context.scene), icon='TIME')
        row = layout.row(align=True)
        row.operator("motion_tensor.import_clips", text="Import", icon='IMPORT')
        row.operator("motion_tensor.add_actions", text="Actions", icon='ACTION')
        row.operator("motion_tensor.set_labels", text="Labels", icon='SORTALPHA')
        row.operator("motion_tensor.remove_clip", text="", icon='REMOVE')
        row.operator("motion_tensor.clear_clips", text="", icon='X')


class VIEW3D_PT_motion_tensor_model(_MotionTensorPanel, bpy.types.Panel):
    bl_label = "Model"

    def draw(self, context):
        settings = context.scene.motion_tensor
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        column = layout.column()
        column.prop(settings, "representation")
        column.prop(settings, "layout")
        column.prop(settings, "features")
        column.prop_search(settings, "reference_clip", settings, "clips", text="Reference")
        column.prop(settings, "n_frames")
        column.prop(settings, "repetitions")
        if settings.repetitions == 'common':
            column.prop(settings, "fill")
        layout.operator("motion_tensor.build_model", icon='MOD_LATTICE')
        if unreadable_reason(context.scene):
            layout.label(text="The model packed in this file cannot be read: build it again", icon='ERROR')
        if not _has_model(context):
            return
        ranks = layout.column(align=True)
        ranks.label(text="Ranks")
        for item in settings.mode_ranks:
            row = ranks.row(align=True)
            row.prop(item, "rank", text=item.name.title())
            row.label(text=f"/ {item.maximum}")
        stats = layout.column(align=True)
        stats.label(text=f"Tensor: {settings.tensor_shape}")
        stats.label(text=f"Memory: {settings.memory_percent:.2f} %")
        stats.label(text=f"E_total: {settings.e_total:.3f}°")
        row = layout.row(align=True)
        row.operator("motion_tensor.save_model", icon='FILE_TICK')
        row.operator("motion_tensor.load_model", icon='FILE_FOLDER')


def _mode_columns(layout, items):
    """Each item with its natural mode's column: one titled box per mode, in the items' order."""
    columns = {}
    for item in items:
        if item.mode not in columns:
            columns[item.mode] = layout.box().column(align=True)
            columns[item.mode].label(text=item.mode.title())
        yield columns[item.mode], item


class VIEW3D_PT_motion_tensor_synthesis(_ModelPanel, bpy.types.Panel):
    bl_label = "Synthesis"

    def draw(self, context):
        settings = context.scene.motion_tensor
        layout = self.layout
        row = layout.row()
        row.prop(settings, "target")
        row.prop(settings, "live", toggle=True, icon='PLAY' if not settings.live else 'PAUSE')
        for column, item in _mode_columns(layout, settings.weights):
            column.prop(item, "weight", text=item.label, slider=True)
        modes = dict.fromkeys(w.mode for w in settings.weights)
        sliders = {mode: {w.label: w.weight for w in settings.weights if w.mode == mode} for mode in modes}
        zero = zero_modes(sliders)
        for mode in zero:
            layout.label(text=f"All {mode} weights are 0: no motion to show; the target keeps its last one",
                         icon='ERROR')
        if settings.live_note and not zero:  # why the last change left the live target (or its rig) as it was
            layout.label(text=settings.live_note[:1].upper() + settings.live_note[1:], icon='ERROR')
        layout.prop(settings, "blend_timing")
        layout.operator("motion_tensor.synthesize", icon='ACTION_TWEAK')
        _draw_estimated_error(layout, settings, outside_hull(sliders))
        layout.operator("motion_tensor.show_confidence", icon='GRAPH')
        _draw_quality(layout, context.scene)


def _draw_quality(layout, scene) -> None:
    """The target's quality in one line, and how it is rougher than the model's clips when it is."""
    line = quality_line(scene)
    if not line:
        return
    box = layout.box().column(align=True)
    box.label(text=line, icon='IPO_EASE_IN_OUT')
    rougher = rougher_than_clips(scene)
    if rougher:
        box.label(text="Rougher than its clips:", icon='ERROR')
        for figure in rougher:
            box.label(text=figure)


def _draw_estimated_error(layout, settings, extrapolated: list[str]) -> None:
    """The target synthesis' estimated error (mean, max over its frames) and whether the sliders extrapolate."""
    box = layout.box().column(align=True)
    if extrapolated:
        box.label(text=f"{' and '.join(extrapolated).title()} weights extrapolate: the estimate grows",
                  icon='ERROR')
    if settings.reliability_note:
        box.label(text=f"No estimated error: {settings.reliability_note}", icon='INFO')
    elif settings.reliability_frames:
        box.label(text=f"Estimated error: {settings.reliability_mean:.1f}° mean, "
                       f"{settings.reliability_max:.1f}° max per frame", icon='GRAPH')
        box.label(text=f"(leave-one-out; the target's {CONFIDENCE_PROPERTY} curve)")


class VIEW3D_PT_motion_tensor_analysis(_ModelPanel, bpy.types.Panel):
    bl_label = "Analysis"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        settings = context.scene.motion_tensor
        layout = self.layout
        row = layout.row(align=True)
        row.operator("motion_tensor.analyse_clip", icon='VIEWZOOM')
        row.operator("motion_tensor.transfer_style", icon='MOD_DATA_TRANSFER')
        layout.operator("motion_tensor.add_to_model", icon='ADD')
        if not settings.analysis_clip:
            return
        layout.label(text=f"{settings.analysis_clip}:")
        for line in settings.analysis_labels.split("; "):  # one mode a line: each says how far to trust it
            layout.label(text=line)
        for column, item in _mode_columns(layout, settings.analysis):
            row = column.row()
            row.enabled = False   # bars to read, not sliders to drag
            row.prop(item, "weight", text=item.label, slider=True)


class VIEW3D_PT_motion_tensor_compare(_ModelPanel, bpy.types.Panel):
    bl_label = "Compare"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        settings = context.scene.motion_tensor
        layout = self.layout
        clips = settings.clips
        active = settings.active_clip_index
        layout.label(text=f"Clip: {clips[active].name}" if 0 <= active < len(clips) else "Clip: none",
                     icon='ACTION')
        ranks = layout.column(align=True)
        for item in settings.mode_ranks:
            row = ranks.row(align=True)
            row.prop(item, "compare_rank", text=item.name.title())
            row.label(text=f"/ {item.maximum}")
        row = layout.row(align=True)
        row.prop(settings, "compare_display", expand=True)
        if settings.compare_display == 'SIDE_BY_SIDE':
            layout.prop(settings, "compare_offset")
        layout.operator("motion_tensor.compare", icon='ARMATURE_DATA')
        _draw_rating_session(layout, context.scene)
        if not settings.compare_ranks:
            return
        row = layout.row(align=True)
        row.prop(settings, "compare_captions")
        row.operator("motion_tensor.clear_comparison", icon='X')
        result = layout.column(align=True)
        result.label(text=f"{settings.compare_clip} at {settings.compare_ranks}")
        result.label(text=f"E_mot: {settings.compare_e_mot:.3f}°   Memory: "
                          f"{settings.compare_memory_percent:.2f} %")
        layout.operator("motion_tensor.render_comparison", icon='RENDER_STILL')
        grid = layout.grid_flow(columns=3, align=True)
        for key, name, _ in RATING_ITEMS:
            grid.operator("motion_tensor.rate_comparison", text=name).rating = key
        layout.template_list(MOTION_TENSOR_UL_ratings.bl_idname, "", settings, "ratings",
                             settings, "active_rating_index", rows=3)
        layout.operator("motion_tensor.export_ratings", icon='EXPORT')


def _draw_rating_session(layout, scene) -> None:
    """The blind rating session: start, progress "7 / 24", the scale, previous / next, files."""
    box = layout.box()
    box.operator("motion_tensor.start_rating_session", icon='HIDE_ON')
    status = session_status(scene)
    if status is None:
        return
    progress, n_rated, rating = status
    box.label(text=f"Pair {progress}   ({n_rated} rated)" + (f": {rating.replace('_', ' ').lower()}" if rating else ""))
    grid = box.grid_flow(columns=3, align=True)
    for key, name, _ in SESSION_RATING_ITEMS:
        grid.operator("motion_tensor.rate_pair", text=name).rating = key
    row = box.row(align=True)
    row.operator("motion_tensor.show_rating_pair", text="Previous", icon='TRIA_LEFT').step = -1
    row.operator("motion_tensor.show_rating_pair", text="Next", icon='TRIA_RIGHT').step = 1
    row = box.row(align=True)
    row.operator("motion_tensor.render_rating_session", icon='RENDER_ANIMATION')
    row.operator("motion_tensor.import_ratings", icon='IMPORT')


# --- Retarget (operators/retarget/) ---

class MOTION_TENSOR_UL_bone_map(bpy.types.UIList):
    """The bone map: source joint -> target bone (editable); unmapped joints flagged."""

    bl_idname = "MOTION_TENSOR_UL_bone_map"

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        row.alert = not item.target_bone
        row.label(text=item.name, icon='BONE_DATA' if item.target_bone else 'ERROR')
        target = context.scene.motion_tensor.retarget.target
        if target is not None:
            row.prop_search(item, "target_bone", target.data, "bones", text="")
        else:
            row.prop(item, "target_bone", text="")


class VIEW3D_PT_motion_tensor_retarget(_MotionTensorPanel, bpy.types.Panel):
    bl_label = "Retarget"

    def draw(self, context):
        settings = context.scene.motion_tensor.retarget
        layout = self.layout
        layout.prop(settings, "target")
        layout.prop(settings, "fix_feet")
        layout.prop(settings, "rigify_ik")
        row = layout.row(align=True)
        row.operator("motion_tensor.find_bone_map", icon='BONE_DATA')
        row.operator("motion_tensor.load_bone_map", text="Load", icon='IMPORT')
        row.operator("motion_tensor.save_bone_map", text="Save", icon='EXPORT')
        if len(settings.bone_map):
            unmapped = sum(not pair.target_bone for pair in settings.bone_map)
            layout.label(text=f"{len(settings.bone_map) - unmapped} mapped, {unmapped} unmapped")
            layout.template_list("MOTION_TENSOR_UL_bone_map", "", settings, "bone_map", settings,
                                 "active_pair_index", rows=6)
        if settings.feet_summary:
            layout.label(text=settings.feet_summary[:1].upper() + settings.feet_summary[1:])
        row = layout.row()
        row.enabled = settings.target is not None
        retarget = row.operator("motion_tensor.retarget", icon='ARMATURE_DATA')
        retarget.fix_feet, retarget.rigify_ik = settings.fix_feet, settings.rigify_ik
        row.operator("motion_tensor.export_retarget_bvh", text="Export BVH", icon='EXPORT')
        batch = layout.row()
        batch.enabled = settings.target is not None
        batch.operator("motion_tensor.batch_retarget", text="Batch Retarget a Folder", icon='FILE_FOLDER'
                       ).fix_feet = settings.fix_feet


classes = (
    MOTION_TENSOR_UL_clips,
    MOTION_TENSOR_UL_ratings,
    VIEW3D_PT_motion_tensor_clips,
    VIEW3D_PT_motion_tensor_model,
    VIEW3D_PT_motion_tensor_synthesis,
    VIEW3D_PT_motion_tensor_analysis,
    VIEW3D_PT_motion_tensor_compare,
    MOTION_TENSOR_UL_bone_map,
    VIEW3D_PT_motion_tensor_retarget,
)
