"""Compare: a clip beside its reconstruction at reduced ranks, with captions, and its render.

Compare keys the clip's aligned original and its reconstruction on the two compare armatures
(:func:`..render.display_armature`) at the scene's frame rate (Match Scene Timing sets it to the
model's first), stores E_mot and captions each figure (text objects, toggled by Captions); Clear
Comparison removes everything Compare made.  Render Comparison writes H.264 video (``.mp4``), a
PNG sequence (a folder) or still panels original | reconstruction | synthesis (``.png``).  Rating
what is shown lives in :mod:`.rating`.
"""

from __future__ import annotations

import math
import os
import time

import bpy

from ...motion_tensor.tensor.metrics import e_mot
from ...motion_tensor.tensor.ranks import format_ranks, parse_rank_setting
from ..bridge.clip_actions import write_action
from ..bridge.timing import at_scene_rate
from .. import render
from ..names import CAPTION_PROPERTY, NATURAL_MODES, ROLE_PROPERTY
from ..packed_model import scene_model, scene_ranks, working_model
from ..scene_change import match_scene_timing, output_location, remove_armature
from ..weights import label_value
from .synthesis import ensure_target, keyed_synthesis

#: Height of the viewport captions' letters, metres.
CAPTION_HEIGHT = 0.08
#: When each scene's comparison was shown (time.monotonic), for the seconds a rater watched it.
shown_since: dict[int, float] = {}


def _compare_clip(scene, clip_index: int):
    clips = scene.motion_tensor.clips
    index = scene.motion_tensor.active_clip_index if clip_index < 0 else clip_index
    if not 0 <= index < len(clips):
        raise LookupError(f"clip index {index} is out of range for {len(clips)} clips")
    return clips[index]


def compare_cell(model, clip) -> dict:
    """The model's grid cell (labels as the model spells them) of a scene clip."""
    return {m: label_value(model, m, getattr(clip, m).strip()) for m in NATURAL_MODES}


def comparison_captions(settings, original_side: str | None = None) -> dict:
    """Role -> caption: the clip's name under the original, ranks, memory % and E_mot under the
    reconstruction (overlaid: one caption of all); in a blind pair only "A" and "B"."""
    if original_side is not None:
        return {"original": original_side, "reconstruction": "B" if original_side == "A" else "A"}
    clip, full = settings.compare_clip, {r.name: r.maximum for r in settings.mode_ranks}
    ranks = " ".join(item for item in settings.compare_ranks.split()
                     if int(item.split("=")[1]) < full.get(item.split("=")[0], 0)) or "full ranks"
    memory, error = f"{settings.compare_memory_percent:.1f} % memory", f"E_mot {settings.compare_e_mot:.2f}°"
    if settings.compare_display == 'OVERLAY':
        return {"original": f"{clip}\nsolid: original, ghost: {ranks}\n{memory}  ·  {error}"}
    # short lines, the clip named once: side by side, each caption has half the picture's width
    return {"original": f"{clip}\noriginal", "reconstruction": f"{ranks}\n{memory}\n{error}"}


def _caption(context, role: str, text: str, location) -> None:
    """A viewport caption for ``role``: a text object read from the front view (-Y)."""
    curve = bpy.data.curves.new(f"MT Caption {role.title()}", 'FONT')
    curve.body, curve.align_x, curve.align_y, curve.size = text, 'CENTER', 'TOP', CAPTION_HEIGHT
    obj = bpy.data.objects.new(curve.name, curve)
    context.scene.collection.objects.link(obj)
    obj[CAPTION_PROPERTY] = role
    obj.hide_select, obj.location, obj.rotation_euler = True, location, (math.pi / 2, 0.0, 0.0)
    obj.hide_viewport = obj.hide_render = not context.scene.motion_tensor.compare_captions


def show_comparison(operator, context, clip, ranks: dict, original_side: str | None = None):
    """Key the clip's aligned original and its reconstruction at ``ranks`` on the compare armatures,
    captioned; returns the armatures by role and E_mot.  ``original_side`` shows a blind pair: side
    by side, the original on side "A" (left) or "B" (right), one colour, captions "A" and "B" only."""
    scene, settings, full = context.scene, context.scene.motion_tensor, scene_model(context.scene)
    unknown = set(ranks) - set(full.ranks)
    if unknown:
        raise LookupError(f"ranks name modes {sorted(unknown)}; the model's modes are {list(full.ranks)}")
    model = working_model(scene, ranks)
    cell = compare_cell(full, clip)
    original, reconstruction = full.tensor.motion(cell), model.reconstruct(cell)
    error = e_mot(original, reconstruction)
    match_scene_timing(operator, scene, original.fps, original.n_frames)  # first: the keys take the rate
    objects = {}
    for role, motion, label in (("original", original, "original"),
                                ("reconstruction", reconstruction, format_ranks(model.ranks))):
        obj = render.display_armature(context, role, motion.skeleton)
        previous = obj.animation_data.action if obj.animation_data else None
        name = f"{clip.name} {label}"
        reuse = previous if previous is not None and previous.get(ROLE_PROPERTY) == role else None
        action = write_action(obj, at_scene_rate(motion, scene), action=reuse, name=name)
        action.name, action[ROLE_PROPERTY], objects[role] = name, role, obj
    blind = original_side is not None
    overlay = settings.compare_display == 'OVERLAY' and not blind
    offset = 0.0 if overlay else settings.compare_offset
    left, right = ("reconstruction", "original") if original_side == "B" else ("original", "reconstruction")
    objects[left].location, objects[right].location = (0.0, 0.0, 0.0), (offset, 0.0, 0.0)
    objects["reconstruction"].show_in_front = overlay
    for role, obj in objects.items():
        obj.data.show_bone_colors = not blind
        for boxes in obj.children:
            # Overlaid, the reconstruction's boxes are drawn as wires in front of the solid original.
            boxes.display_type = 'WIRE' if overlay and role == "reconstruction" else 'TEXTURED'
            boxes.show_in_front = overlay and role == "reconstruction"
            for slot in boxes.material_slots:  # blind: one colour; otherwise the role's, the mesh's own
                slot.link = 'OBJECT' if blind else 'DATA'
                slot.material = render.blind_material() if blind else slot.material
    settings.compare_clip, settings.compare_ranks = clip.name, format_ranks(model.ranks)
    settings.compare_e_mot, settings.compare_memory_percent = error, model.memory_percent()
    render.remove_captions(scene)
    floor = min(float(points[:, 2].min()) for points in render.world_points(objects.values())) - 0.05
    for role, text in comparison_captions(settings, original_side).items():
        _caption(context, role, text, (objects[role].location.x, -0.5, floor - 0.02))
    shown_since[scene.as_pointer()] = time.monotonic()
    return objects, error


def clear(operator, context) -> None:
    """Clear Comparison: :func:`clear_comparison`, reported."""
    clear_comparison(context.scene)
    operator.report({'INFO'}, "Removed the comparison")


def clear_comparison(scene) -> None:
    """Remove what Compare made: the compared armatures with their boxes, Actions and captions, their
    materials when nothing else uses them, and the comparison's values."""
    settings = scene.motion_tensor
    for role in ("original", "reconstruction"):
        obj = render.role_object(scene, role)
        if obj is not None:
            remove_armature(obj)
        for action in [a for a in bpy.data.actions if a.get(ROLE_PROPERTY) == role]:
            bpy.data.actions.remove(action)
    render.remove_captions(scene)
    for material in [m for m in bpy.data.materials if m.users == 0 and m.name in render.COMPARE_MATERIALS]:
        bpy.data.materials.remove(material)
    settings.compare_clip = settings.compare_ranks = ""
    settings.compare_e_mot = settings.compare_memory_percent = 0.0
    shown_since.pop(scene.as_pointer(), None)


def _parse_frames(text: str, scene, n_frames: int) -> list[int]:
    """Frame numbers from ``'1 40 80'`` (spaces or commas; empty: the current frame), each within the
    compared clip's 1..n_frames."""
    frames = [] if text.strip() else [scene.frame_current]
    for item in text.replace(",", " ").split():
        if not item.lstrip("-").isdigit():
            raise ValueError(f"frames {text[:40]!r}: expected whole frame numbers such as '1 40 80'")
        frames.append(int(item))
    outside = [f for f in frames if not 1 <= f <= n_frames]
    if outside:
        raise ValueError(f"frames {', '.join(map(str, outside[:5]))} are outside the compared clip's "
                         f"frames 1-{n_frames}")
    return frames


def render_target(filepath: str) -> str:
    """Where a render goes (see :func:`.scene_change.output_location`): a folder ends in ``os.sep``;
    other paths not ending in ``.mp4`` get ``.png``."""
    path, is_folder = output_location(filepath)
    if is_folder:
        return path + os.sep
    return path if path.lower().endswith((".mp4", ".png")) else path + ".png"


def compared_figures(scene) -> tuple[list[list], list[str]]:
    """The compared armatures by place (left to right; overlaid ones together) and their captions."""
    original, reconstruction = (render.role_object(scene, role) for role in ("original", "reconstruction"))
    if original is None or reconstruction is None:
        raise LookupError("nothing compared yet: run Compare first")
    captions = {obj[CAPTION_PROPERTY]: obj.data.body for obj in render.caption_objects(scene)}
    if "reconstruction" not in captions:
        return [[original, reconstruction]], [captions.get("original", "")]
    figures = sorted([original, reconstruction], key=lambda obj: obj.location.x)
    return [[obj] for obj in figures], [captions[obj[ROLE_PROPERTY]] for obj in figures]


def video_job(context, target: str, resolution: int, blind: bool = False):
    """(frames, render): the comparison over its whole clip to ``target`` (``.mp4`` or a folder);
    ``render(progress)`` returns what was written."""
    figures, captions = compared_figures(context.scene)
    height = resolution - resolution % 2  # H.264 takes even sizes only
    start, end = figures[0][0].animation_data.action.frame_range

    def run(progress):
        size = (2 * height, height)
        return f"{render.render_animation(context, figures, captions, target, size, blind, progress)} frames"
    return int(end - start) + 1, run


def _stills_job(context, path: str, frames: str, resolution: int):
    """(panels x frames, render): original | reconstruction | synthesis (overlaid: the two |
    synthesis) at ``frames`` into one PNG."""
    scene = context.scene
    figures, _ = compared_figures(scene)
    original, reconstruction = (render.role_object(scene, r) for r in ("original", "reconstruction"))
    first, last = original.animation_data.action.frame_range
    frames = _parse_frames(frames, scene, int(last - first) + 1)
    target = scene.motion_tensor.target
    if target is None or target.animation_data is None or target.animation_data.action is None:
        target = ensure_target(context, scene_model(scene))
        keyed_synthesis(scene, target)
    panels = [[original, reconstruction], [target]] if len(figures) == 1 else [[original], [reconstruction], [target]]

    def run(progress):
        os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
        render.render_panels(context, panels, path, frames, resolution, progress=progress)
        return f"{len(frames)} frame(s) x {len(panels)} panels"
    return len(panels) * len(frames), run


def compare(operator, context) -> None:
    """Compare: the clip (the operator's, else the active one) and its reconstruction at the operator's
    ranks (else the Compare panel's)."""
    scene = context.scene
    settings = scene.motion_tensor
    ranks = parse_rank_setting(operator.ranks, scene_model(scene)) if operator.ranks.strip() \
        else scene_ranks(scene, compare=True)
    clip = _compare_clip(scene, operator.clip_index)
    _, error = show_comparison(operator, context, clip, ranks)
    operator.report({'INFO'}, f"{clip.name} at {settings.compare_ranks} "
                              f"({settings.compare_memory_percent:.1f} % memory): E_mot {error:.3f} deg")


def render_comparison(operator, context) -> None:
    """Render Comparison: video, a PNG sequence or still panels of what Compare shows."""
    started = time.perf_counter()
    window_manager = context.window_manager
    path = render_target(operator.filepath)
    steps, run = _stills_job(context, path, operator.frames, operator.resolution) if path.endswith(".png") \
        else video_job(context, path, operator.resolution)
    window_manager.progress_begin(0, steps)
    try:
        shape = run(window_manager.progress_update)
    finally:
        window_manager.progress_end()
    operator.report({'INFO'}, f"Wrote {path}: {shape} in {time.perf_counter() - started:.2f} s")
