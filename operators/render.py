"""The armatures MotionTensor shows (synthesis target, compared original and reconstruction) and their renders.

:func:`display_armature` makes the armature of a role with its colour;
armatures draw nothing in a render, so :func:`add_bone_boxes` gives each bone
a box skinned to it; :func:`render_panels` renders each object alone with
Workbench in a throw-away scene and tiles the panels into one PNG;
:func:`render_animation` renders the figures together over their whole clip
(H.264 video or a PNG sequence) with a ground plane, a caption under each
figure and a frame counter.  All of it works headless (no area, no window).
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import tempfile

import bpy
import numpy as np

from .bridge.armature import bone_matrices, built_for, create_armature
from .bridge.axes import to_blender_space
from .bridge.clip_actions import motion_from_action
from .bridge.timing import action_rate
from .names import CAPTION_PROPERTY, ROLE_PROPERTY
from .scene_change import remove_armature, scene_rate

__all__ = ["ROLE_PROPERTY", "role_object", "display_armature", "add_bone_boxes", "render_panels",
           "render_animation"]

#: Display colours (linear RGBA) and bone-colour palettes of the three parts of a comparison.
ROLE_COLORS = {
    "original": (0.18, 0.32, 0.80, 1.0),
    "reconstruction": (0.90, 0.35, 0.08, 1.0),
    "synthesis": (0.15, 0.62, 0.25, 1.0),
}
ROLE_PALETTES = {"original": 'THEME04', "reconstruction": 'THEME01', "synthesis": 'THEME03'}
ROLE_NAMES = {"original": "MT Original", "reconstruction": "MT Reconstruction",
              "synthesis": "MT Synthesis"}
#: One colour for every figure of a blind comparison: colour must not tell the original.
BLIND_COLOR = (0.42, 0.22, 0.55, 1.0)
#: The materials of the compared figures (removed with the comparison when nothing else uses them).
COMPARE_MATERIALS = ("MotionTensor Original", "MotionTensor Reconstruction", "MotionTensor Blind")
#: Opacity of the reconstruction overlaid on the original in a rendered video.
GHOST_ALPHA = 0.45
#: The camera looks this far down (radians), so the ground plane shows.
CAMERA_TILT = math.radians(12.0)
#: Caption letter height as a share of the picture's height (captions too wide for their figure's room
#: are scaled down).
CAPTION_SIZE = 0.045
#: Share of a caption's room left empty on either side, so neighbouring captions never touch.
CAPTION_GAP = 0.1


def caption_objects(scene) -> list:
    """The caption text objects of the scene's comparison."""
    return [obj for obj in scene.objects if obj.get(CAPTION_PROPERTY)]


def show_captions(scene, visible: bool) -> None:
    """Show or hide the comparison's captions in the viewport and renders."""
    for obj in caption_objects(scene):
        obj.hide_viewport = obj.hide_render = not visible


def remove_captions(scene) -> None:
    """Remove the comparison's caption objects with their text data."""
    for obj in caption_objects(scene):
        text = obj.data
        bpy.data.objects.remove(obj)
        if text is not None and text.users == 0:
            bpy.data.curves.remove(text)


def role_object(scene, role: str):
    """The scene's display armature for ``role``, or ``None``."""
    return next((o for o in scene.objects if o.get(ROLE_PROPERTY) == role), None)


def _role_material(role: str):
    name = f"MotionTensor {role.title()}"
    material = bpy.data.materials.get(name) or bpy.data.materials.new(name)
    material.diffuse_color = ROLE_COLORS[role]
    return material


def blind_material():
    """The one material of both figures of a blind pair."""
    material = bpy.data.materials.get(COMPARE_MATERIALS[-1]) or bpy.data.materials.new(COMPARE_MATERIALS[-1])
    material.diffuse_color = BLIND_COLOR
    return material


def display_armature(context, role: str, skeleton):
    """The scene's armature for ``role`` on ``skeleton``, made (with boxes) when missing or mismatched."""
    obj = role_object(context.scene, role)
    if obj is not None and built_for(obj, skeleton):
        return obj
    if obj is not None:
        remove_armature(obj)
    obj = create_armature(context, skeleton, ROLE_NAMES[role])
    obj[ROLE_PROPERTY] = role
    add_bone_boxes(obj, _role_material(role))
    obj.color = ROLE_COLORS[role]
    obj.data.show_bone_colors = True
    for bone in obj.data.bones:
        bone.color.palette = ROLE_PALETTES[role]
    return obj


def add_bone_boxes(obj, material=None):
    """A mesh of one box per bone, skinned to ``obj`` with an Armature modifier; returns it.

    Armatures draw nothing in a render; the boxes give Workbench something to
    shade.  Each box spans its bone from head to tail and is weighted fully
    to it, so the mesh follows the pose exactly.
    """
    bones = obj.data.bones
    n_bones = len(bones)
    matrices = bone_matrices(bones)
    lengths = np.array([b.length for b in bones])
    half_width = np.clip(0.12 * lengths, 0.012, 0.045)
    # corners in bone space: x and z across the bone, y along it (0 at the head, length at the tail)
    signs = np.array([[sx, sy, sz] for sy in (0, 1) for sz in (-1, 1) for sx in (-1, 1)], dtype=float)
    local = np.stack([signs[:, 0] * half_width[:, None], signs[:, 1] * lengths[:, None],
                      signs[:, 2] * half_width[:, None]], axis=-1)  # (B, 8, 3)
    corners = np.einsum("bij,bkj->bki", matrices[:, :3, :3], local) + matrices[:, None, :3, 3]
    cube = np.array([[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]])
    faces = (cube[None] + 8 * np.arange(n_bones)[:, None, None]).reshape(-1, 4)
    mesh = bpy.data.meshes.new(f"{obj.name} Boxes")
    mesh.from_pydata(corners.reshape(-1, 3).tolist(), [], faces.tolist())
    mesh.update()
    if material is not None:
        mesh.materials.append(material)
    boxes = bpy.data.objects.new(mesh.name, mesh)
    for collection in obj.users_collection:
        collection.objects.link(boxes)
    boxes.parent = obj
    boxes.hide_select = True
    for b, bone in enumerate(bones):
        boxes.vertex_groups.new(name=bone.name).add(list(range(8 * b, 8 * b + 8)), 1.0, 'REPLACE')
    modifier = boxes.modifiers.new("Armature", 'ARMATURE')
    modifier.object = obj
    return boxes


def world_points(objects) -> list[np.ndarray]:
    """Each object's joint positions over its whole Action, in world space (Blender axes), (F*J, 3)."""
    points = []
    for obj in objects:
        motion = motion_from_action(obj)
        local = to_blender_space(motion.positions(), motion.skeleton.up_axis).reshape(-1, 3)
        matrix = np.array(obj.matrix_world)
        points.append(local @ matrix[:3, :3].T + matrix[:3, 3])
    return points


def _read_png(path: str) -> np.ndarray:
    image = bpy.data.images.load(path)
    try:
        pixels = np.empty(image.size[0] * image.size[1] * 4, dtype=np.float32)
        image.pixels.foreach_get(pixels)
        return pixels.reshape(image.size[1], image.size[0], 4)
    finally:
        bpy.data.images.remove(image)


def _write_png(path: str, pixels: np.ndarray) -> None:
    """Write ``pixels`` (H, W, 4), bottom row first like Blender images, as an 8-bit RGB PNG."""
    height, width = pixels.shape[:2]
    image = bpy.data.images.new("MotionTensor Comparison", width, height, alpha=False)
    try:
        image.pixels.foreach_set(np.ascontiguousarray(pixels, dtype=np.float32).ravel())
        image.filepath_raw = path
        image.file_format = 'PNG'
        try:
            image.save()
        except RuntimeError as error:  # Blender's image writer says why only in its own words
            raise OSError(f"cannot write {path}: {str(error).strip()}") from None
    finally:
        bpy.data.images.remove(image)


@contextlib.contextmanager
def _staging(context, parts, fps: float):
    """A throw-away Workbench scene with an orthographic camera holding ``parts``; yields (scene, camera).

    What it made is removed afterwards and the parts' render visibility,
    display type and material slots are put back, so the user's scene is
    left as it was.
    """
    made = {kind: {i.as_pointer() for i in getattr(bpy.data, kind)} for kind in _STAGED_KINDS}
    user_scene, user_frame = context.scene, context.scene.frame_current
    saved = [(part, part.hide_render, part.display_type,
              [(slot.link, slot.material) for slot in part.material_slots]) for part in parts]
    scene = bpy.data.scenes.new("MotionTensor Render")
    camera = bpy.data.objects.new("MotionTensor Camera", bpy.data.cameras.new("MotionTensor Camera"))
    try:
        camera.data.type = 'ORTHO'
        camera.data.clip_end = 1000.0
        scene.collection.objects.link(camera)
        scene.camera = camera
        scene.world = bpy.data.worlds.new("MotionTensor Render World")
        scene.world.color = (0.9, 0.9, 0.9)
        render = scene.render
        render.engine = 'BLENDER_WORKBENCH'
        render.resolution_percentage = 100
        scene.view_settings.view_transform = 'Standard'
        scene.display.shading.light = 'STUDIO'
        scene.display.shading.color_type = 'MATERIAL'
        render.fps = max(1, int(round(fps)))
        render.fps_base = render.fps / fps
        for part in parts:
            scene.collection.objects.link(part)
        yield scene, camera
    finally:
        user_scene.frame_set(user_frame)
        for part, hide_render, display_type, slots in saved:
            part.hide_render, part.display_type = hide_render, display_type
            for slot, (link, material) in zip(part.material_slots, slots):
                slot.link, slot.material = link, material
        bpy.data.scenes.remove(scene)
        created = [i for kind in _STAGED_KINDS for i in getattr(bpy.data, kind)
                   if i.as_pointer() not in made[kind]]
        bpy.data.batch_remove(created)


_STAGED_KINDS = ("objects", "cameras", "worlds", "meshes", "curves", "materials")


def _set_file_format(settings, file_format: str) -> None:
    if hasattr(settings, "media_type"):  # Blender 5.0 sorts formats by media type
        settings.media_type = 'VIDEO' if file_format == 'FFMPEG' else 'IMAGE'
    settings.file_format = file_format


def render_panels(context, panels, filepath: str, frames: list[int], resolution: int,
                  progress=None) -> None:
    """Render each panel's objects alone with Workbench, frame by frame, into one PNG: a row per frame.

    ``panels`` lists the objects of each panel (e.g. ``[[original,
    reconstruction], [synthesis]]`` overlaid).  Every panel shares the
    orthographic camera placement relative to its first object, so identical
    motions give identical panels.  A panel of one object shows it solid;
    objects sharing a panel keep their viewport display (the overlaid
    reconstruction's wires).
    """
    objects = [obj for panel in panels for obj in panel]
    # armature space: every panel is framed relative to its own first object
    local = np.concatenate([points - np.array(obj.matrix_world.translation)
                            for obj, points in zip(objects, world_points(objects))])
    low, high = local.min(axis=0), local.max(axis=0)
    center = (low + high) / 2.0
    extent = float(max(high[0] - low[0], high[2] - low[2], 0.5)) * 1.15
    parts = [part for obj in objects for part in [obj] + list(obj.children)]
    rows = []
    with _staging(context, parts, scene_rate(context.scene)) as (scene, camera), \
            tempfile.TemporaryDirectory(prefix="motion-tensor-render-") as folder:
        camera.data.ortho_scale = extent
        camera.rotation_euler = (math.pi / 2, 0.0, 0.0)  # looking along +Y, Z up
        render = scene.render
        render.resolution_x = render.resolution_y = resolution
        _set_file_format(render.image_settings, 'PNG')
        render.image_settings.color_mode = 'RGB'
        alone = {obj for panel in panels if len(panel) == 1 for obj in panel}
        for part in parts:
            if part.type == 'MESH' and part.parent in alone:
                part.display_type = 'TEXTURED'
        for frame in frames:
            # Objects shared with the user's scene are posed at that scene's frame when rendering.
            context.scene.frame_set(frame)
            scene.frame_set(frame)
            row = []
            for k, panel in enumerate(panels):
                for other in parts:
                    other.hide_render = other not in panel and other.parent not in panel
                location = np.array(panel[0].matrix_world.translation)
                camera.location = tuple(location + center + np.array([0.0, -20.0, 0.0]))
                render.filepath = os.path.join(folder, f"panel_{frame}_{k}.png")
                bpy.ops.render.render(write_still=True, scene=scene.name)
                row.append(_read_png(render.filepath))
                if progress is not None:
                    progress(len(rows) * len(panels) + k + 1)
            rows.append(np.concatenate(row, axis=1))
    # Blender images start at the bottom row: the first frame goes last to end up on top.
    _write_png(filepath, np.concatenate(rows[::-1], axis=0))


def _material(name: str, color) -> bpy.types.Material:
    material = bpy.data.materials.new(name)
    material.diffuse_color = color
    return material


def _frame_figures(scene, camera, figures, captions, size) -> None:
    """Place the tilted orthographic camera so every figure stays in the picture for the whole clip,
    with room for the captions below; add the ground plane and one caption under each figure."""
    width, height = size
    rotation = np.array([[1.0, 0.0, 0.0], [0.0, math.sin(CAMERA_TILT), -math.cos(CAMERA_TILT)],
                         [0.0, math.cos(CAMERA_TILT), math.sin(CAMERA_TILT)]])  # about X by 90° - tilt
    across, up, view = rotation[:, 0], rotation[:, 1], -rotation[:, 2]
    points = [np.concatenate(world_points(objects)) for objects in figures]
    every = np.concatenate(points)
    u, v, depth = every @ across, every @ up, every @ view
    n_lines = max(caption.count("\n") + 1 for caption in captions)
    band = (1.3 * n_lines + 1.0) * CAPTION_SIZE  # the captions' share of the picture's height
    visible = max((np.ptp(u) * 1.1 + 0.2) * height / width, (np.ptp(v) * 1.1 + 0.2) / (1.0 - band))
    top = v.max() + 0.06 * visible
    middle_u, middle_v = (u.min() + u.max()) / 2.0, top - visible / 2.0
    camera.data.ortho_scale = visible * max(width, height) / height
    camera.rotation_euler = (math.pi / 2 - CAMERA_TILT, 0.0, 0.0)
    origin = middle_u * across + middle_v * up + (depth.min() - 30.0) * view
    camera.location = tuple(origin)
    ground = bpy.data.meshes.new("MotionTensor Ground")
    floor = every[:, 2].min() - 0.05
    # as wide as the picture, from well in front of the figures to 2 m behind them: a floor below a horizon
    wide, front, back = camera.data.ortho_scale, every[:, 1].min() - 40.0, every[:, 1].max() + 2.0
    corners = [(middle_u + x * wide, y, floor) for x, y in ((-1, front), (1, front), (1, back), (-1, back))]
    ground.from_pydata(corners, [], [(0, 1, 2, 3)])
    ground.materials.append(_material("MotionTensor Ground", (0.8, 0.8, 0.8, 1.0)))
    scene.collection.objects.link(bpy.data.objects.new("MotionTensor Ground", ground))
    ink = _material("MotionTensor Caption", (0.005, 0.005, 0.006, 1.0))
    labels, centres = [], []
    for figure_points, caption in zip(points, captions):
        text = bpy.data.curves.new("MotionTensor Caption", 'FONT')
        text.body, text.align_x, text.align_y = caption, 'CENTER', 'TOP'
        text.size = CAPTION_SIZE * visible * (2.0 if n_lines == 1 else 1.0)  # a lone letter (A, B) larger
        text.materials.append(ink)
        label = bpy.data.objects.new("MotionTensor Caption", text)
        centre_u = (figure_points @ across).min() / 2.0 + (figure_points @ across).max() / 2.0
        # In front of everything, just past the camera's near plane: nothing hides a caption.
        place = origin + (centre_u - middle_u) * across + (v.min() - 0.02 * visible - middle_v) * up + view
        label.location, label.rotation_euler = tuple(place), camera.rotation_euler
        scene.collection.objects.link(label)
        labels.append(label)
        centres.append(centre_u - middle_u)
    _fit_captions(scene, labels, centres, camera.data.ortho_scale * min(1.0, width / height))


def _fit_captions(scene, labels, centres, picture_width: float) -> None:
    """Scale the captions down, all alike, until each fits between its neighbours' and the picture's
    edges (a caption is centred under its figure; ``centres`` across the picture from its middle)."""
    scene.view_layers[0].update()  # the text objects' sizes are known once evaluated
    widths = [label.dimensions.x for label in labels]
    order = np.argsort(centres)
    room = []
    for k, at in enumerate(order):
        left = centres[at] + picture_width / 2.0 if k == 0 else (centres[at] - centres[order[k - 1]]) / 2.0
        right = picture_width / 2.0 - centres[at] if k == len(order) - 1 \
            else (centres[order[k + 1]] - centres[at]) / 2.0
        room.append(2.0 * min(left, right) * (1.0 - CAPTION_GAP))
    scale = min([1.0] + [space / widths[at] for at, space in zip(order, room) if widths[at] > 0])
    for label in labels:
        label.data.size *= max(scale, 0.0)


def render_animation(context, figures, captions, target: str, size: tuple[int, int], blind: bool = False,
                     progress=None) -> int:
    """Render the figures' whole clip together: H.264 ``.mp4`` at ``target``, or PNG frames in the
    folder ``target`` (a path ending in a separator); returns the number of frames.

    ``figures`` lists the armatures shown at one place (overlaid ones together:
    the first opaque, the others translucent ghosts); ``captions`` one text per
    figure, shown under it.  ``blind`` draws every figure in one colour.  The
    clip's frame range and rate are those of the first armature's Action; a
    frame counter is burnt in.  The frames are rendered into a hidden folder
    beside ``target`` and moved there when complete, so a failure leaves
    nothing half-written.
    """
    first = figures[0][0].animation_data.action
    start, end = (int(round(f)) for f in first.frame_range)
    fps = action_rate(first)
    objects = [obj for figure in figures for obj in figure]
    parts = [part for obj in objects for part in [obj] + list(obj.children)]
    video = not target.endswith(os.sep)
    folder = os.path.dirname(target) if video else target.rstrip(os.sep)
    os.makedirs(folder, exist_ok=True)
    scratch = tempfile.mkdtemp(prefix=".motion-tensor-render-", dir=folder)

    def frame_done(scene, _depsgraph=None):
        if progress is not None:
            progress(scene.frame_current - start + 1)

    try:
        with _staging(context, parts, fps) as (scene, camera):
            scene.frame_start, scene.frame_end = start, end
            render = scene.render
            render.resolution_x, render.resolution_y = size
            _frame_figures(scene, camera, figures, captions, size)
            neutral = _material("MotionTensor Blind", BLIND_COLOR) if blind else None
            ghost_color = BLIND_COLOR if blind else ROLE_COLORS["reconstruction"]
            ghost = _material("MotionTensor Ghost", ghost_color[:3] + (GHOST_ALPHA,))
            for figure in figures:
                for k, obj in enumerate(figure):
                    for boxes in obj.children:
                        boxes.display_type = 'TEXTURED'
                        material = ghost if k else neutral
                        for slot in boxes.material_slots if material is not None else ():
                            slot.link, slot.material = 'OBJECT', material
            render.use_stamp = True
            for name in [n for n in dir(render) if n.startswith("use_stamp_") and n != "use_stamp_labels"]:
                setattr(render, name, name == "use_stamp_frame")
            render.stamp_font_size = max(12, size[1] // 24)
            settings = render.image_settings
            if video:
                _set_file_format(settings, 'FFMPEG')
                render.ffmpeg.format, render.ffmpeg.codec = 'MPEG4', 'H264'
                render.ffmpeg.constant_rate_factor = 'HIGH'
            else:
                _set_file_format(settings, 'PNG')
                settings.color_mode = 'RGB'
            render.filepath = os.path.join(scratch, "frame_" if not video else "video_")
            bpy.app.handlers.render_post.append(frame_done)
            try:
                bpy.ops.render.render(animation=True, scene=scene.name)
            finally:
                bpy.app.handlers.render_post.remove(frame_done)
        written = sorted(os.listdir(scratch))
        if video:
            os.replace(os.path.join(scratch, written[0]), target)
        else:
            for name in written:
                os.replace(os.path.join(scratch, name), os.path.join(folder, name))
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return end - start + 1
