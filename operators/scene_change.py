"""The one way an operator changes the scene: all of it, or nothing and a report.

Every operator's ``execute`` runs its work inside :class:`SceneChange`::

    with SceneChange(self, context, "Cannot build the model") as change:
        ...                       # raise ValueError / LookupError / OSError to refuse
        self.report({'INFO'}, ...)
    return change.result

or, when one function of its work module does it all, :func:`run_change`::

    from .work import model
    return run_change(self, context, "Cannot build the model", model.build_model)

On entry it records the data-blocks that exist and snapshots the scene's
MotionTensor state (the packed model, sliders, ranks, the values of the
listed clips and their import warnings, panel values, the Retarget panel's target, bone map and values, scene timing); on one of those errors it removes
the data-blocks, clips and ratings that were added, puts the state back,
reports ``"<failure>: <error>"`` and ``result`` is ``{'CANCELLED'}``.
Data-blocks a failed change had already removed (a display armature
replaced for another skeleton) are not brought back.  Any other exception is a bug: the scene is
rolled back the same way and the exception propagates.
"""

from __future__ import annotations

import os
from contextlib import contextmanager

import bpy
from bpy.props import StringProperty

from .names import IMPORT_WARNING, MODEL_PROPERTY
from .packed_model import set_model_bytes

#: The first frame of every Action MotionTensor keys and of the scene ranges it sets.
FRAME_START = 1
#: What an operator refuses with (MotionTensorError is a ValueError, KeyError a LookupError).
REFUSALS = (ValueError, LookupError, OSError)
#: Data-blocks an operator may create, removed again on failure.
_CREATED_KINDS = ("objects", "armatures", "actions", "meshes", "curves", "materials", "images",
                  "cameras", "worlds", "scenes")
_TIMING = ("frame_start", "frame_end", "frame_current")
_RENDER_TIMING = ("fps", "fps_base")
_SLIDER_FIELDS = ("name", "mode", "label", "weight")
_RANK_FIELDS = ("name", "rank", "compare_rank", "maximum")
_BONE_PAIR_FIELDS = ("name", "target_bone", "how")


def remove_armature(obj) -> None:
    """Remove an armature object with its child objects, and their data when nothing else uses it."""
    for child in list(obj.children):
        data = child.data
        bpy.data.objects.remove(child)
        if isinstance(data, bpy.types.Mesh) and data.users == 0:
            bpy.data.meshes.remove(data)
    armature = obj.data
    bpy.data.objects.remove(obj)
    if armature is not None and armature.users == 0:
        bpy.data.armatures.remove(armature)


def output_location(filepath: str) -> tuple[str, bool]:
    """The absolute path an operator writes to (``//`` resolved against the .blend) and whether it
    names a folder (an existing one, or a path ending in a separator).  Refuses (ValueError) an
    empty path and ``//`` in an unsaved file."""
    text = filepath.strip()
    if not text:
        raise ValueError("no file given: set the file path")
    if text.startswith("//") and not bpy.data.filepath:
        raise ValueError(f"{text!r} is relative to the .blend file, which is not saved yet: save it "
                         "first or give a full path")
    path = os.path.abspath(bpy.path.abspath(text))
    return path, text.endswith(("/", os.sep)) or os.path.isdir(path)


def output_path(filepath: str, extension: str) -> str:
    """The absolute path of the file an operator writes (see :func:`output_location`), the
    extension added when missing; a folder is refused."""
    path, is_folder = output_location(filepath)
    if is_folder:
        raise ValueError(f"{path} is a folder: give a file name")
    return path if path.lower().endswith(extension) else path + extension


#: Blender 4.5 asks file-path properties that accept "//" to say so (older releases lack the flag).
BLEND_RELATIVE = {'PATH_SUPPORTS_BLEND_RELATIVE'} if bpy.app.version >= (4, 5, 0) else set()
#: The opt-out every operator that sets the scene's frame rate and range offers.
MATCH_SCENE_TIMING = {"name": "Match Scene Timing", "default": True,
                      "description": "Set the scene's frame rate and frame range to the result "
                                     "(off: the result is keyed at the scene's rate, resampled)"}


#: Synthesize's and Retarget's: they key at the scene's rate and only ever extend its range.
EXTEND_SCENE_RANGE = {"name": "Match Scene Timing", "default": True,
                      "description": "Extend the scene's frame range to the result's when it is longer "
                                     "(off: keep the range, and warn that playback and renders cut the result)"}


#: Retarget's, Synthesize's and Batch Retarget's: where the root's travel goes (motion_tensor.root_motion).
ROOT_MOTION = {"name": "Root Motion", "default": 'KEEP', "items": [
    ('KEEP', "Keep", "The root bone travels as captured"),
    ('IN_PLACE', "In Place", "Horizontal travel removed from the root, its height and heading kept: a loop "
                             "that walks on the spot, for engines that move the character"),
    ('OBJECT', "On the Object", "Horizontal travel and heading keyed on the armature object, the root bone "
                                "staying over it (root motion for game engines)")]}


def file_kind(extension: str) -> type:
    """Operator mixin for ImportHelper and ExportHelper: files ending in ``extension`` (".npz"), the
    only ones the file browser lists."""
    # Spelled out: this module's annotations are strings (``from __future__``) that Blender evaluates
    # in the module, where a class body's ``extension`` would not be found.
    return type("FileKind", (), {"filename_ext": extension, "__annotations__": {
        "filter_glob": StringProperty(default="*" + extension, options={'HIDDEN'})}})


class OpensFileBrowser:
    """Operator mixin: invoking it opens the file browser on its ``filepath`` or ``directory`` first."""

    def invoke(self, context, event):
        context.window_manager.fileselect_add(self)
        return {'RUNNING_MODAL'}


def scene_rate(scene) -> float:
    """The scene's frame rate, ``render.fps / render.fps_base``."""
    return scene.render.fps / scene.render.fps_base


def set_scene_timing(scene, fps: float | None, n_frames: int | None) -> None:
    """Scene frame rate (``render.fps / render.fps_base``) and frame range ``1 .. n_frames``; None
    keeps either."""
    if fps is not None:
        scene.render.fps = max(1, int(round(fps)))
        scene.render.fps_base = scene.render.fps / fps
    if n_frames is not None:
        scene.frame_start = FRAME_START
        scene.frame_end = FRAME_START + max(n_frames - 1, 1)


def _timing(scene) -> str:
    return f"{scene_rate(scene):.4g} fps, frames {scene.frame_start}-{scene.frame_end}"


def match_scene_timing(operator, scene, fps: float, n_frames: int) -> None:
    """Set the scene's rate and range when the operator's Match Scene Timing is on, and say so."""
    if operator.match_scene_timing:
        change_scene_timing(operator, scene, fps, n_frames, "untick Match Scene Timing to keep it")


def change_scene_timing(operator, scene, fps: float | None, n_frames: int | None, remedy: str) -> None:
    """Set the scene's rate and range (None keeps either) and, when they changed, say so and ``remedy``."""
    with reported_timing(operator, scene, remedy):
        set_scene_timing(scene, fps, n_frames)


@contextmanager
def reported_timing(operator, scene, remedy: str):
    """Say once, with ``remedy``, how the scene's rate and range changed inside the block (nothing when
    they did not)."""
    before = _timing(scene)
    yield
    if _timing(scene) != before:
        operator.report({'INFO'}, f"Scene timing set to {_timing(scene)} (was {before}); {remedy}")


def action_frames(action) -> tuple[int, int]:
    """The first and last frame of ``action``'s keys (its frame range)."""
    first, last = action.frame_range
    return int(round(first)), int(round(last))


def fit_scene_range(operator, scene, action) -> None:
    """After keying ``action`` for the user to play: when the scene's frame range cuts it, extend the range
    (the operator's Match Scene Timing on) and say so, or warn (off): playback, renders and exports of the
    scene range would lose its end without a word."""
    first, last = action_frames(action)
    if scene.frame_start <= first and scene.frame_end >= last:
        return
    was = f"frames {scene.frame_start}-{scene.frame_end}"
    if operator.match_scene_timing:
        scene.frame_start, scene.frame_end = min(scene.frame_start, first), max(scene.frame_end, last)
        operator.report({'INFO'}, f"Scene frame range extended to {scene.frame_start}-{scene.frame_end} for "
                                  f"{action.name!r} (was {was}); untick Match Scene Timing to keep it")
    else:
        operator.report({'WARNING'}, f"{action.name!r} has frames {first}-{last}, the scene plays {was}: "
                                     "playback and renders cut it; tick Match Scene Timing or set the "
                                     "scene's frame range")


def _interface_advice(error: BaseException) -> str | None:
    """The remedy in the extension's terms for core errors whose advice names Python arguments."""
    from ..motion_tensor.errors import MissingCellsError, MissingSkeletonError
    if isinstance(error, MissingSkeletonError):
        return "choose its skeleton with the import's 'ASF Skeleton' option"
    if isinstance(error, MissingCellsError):
        return "import the missing takes, or set Repetitions to Common or All, Imputed"
    return None


def error_text(error: BaseException) -> str:
    """An exception as a sentence for the user: no quotes around KeyError texts, paths named, the
    core's advice in the terms of the extension's interface."""
    if isinstance(error, KeyError) and error.args:
        return str(error.args[0])
    if isinstance(error, OSError) and not isinstance(error, ValueError) and error.strerror:
        name = error.filename if error.filename is not None else ""
        return f"{error.strerror}: {name}" if name else error.strerror
    advice = _interface_advice(error)
    # The core's text ends with its own advice (error.advice); the interface's replaces it.
    return str(error) if advice is None else str(error).removesuffix(error.advice) + advice


def _scalar_names(group) -> list[str]:
    return [p.identifier for p in group.bl_rna.properties
            if p.identifier != "rna_type" and p.type not in ('COLLECTION', 'POINTER')]


def _rows(collection, fields) -> list[tuple]:
    return [tuple(getattr(item, f) for f in fields) for item in collection]


def _put_rows(collection, fields, rows) -> None:
    collection.clear()
    for row in rows:
        item = collection.add()
        for field, value in zip(fields, row):
            item[field] = value  # ID properties: no update callback per restored item


class SceneChange:
    """Context manager: the operator's change happens whole, or is rolled back and reported."""

    def __init__(self, operator, context, failure: str):
        self.operator, self.scene, self.failure = operator, context.scene, failure
        self.result = {'FINISHED'}

    def __enter__(self):
        scene, settings = self.scene, self.scene.motion_tensor
        self._existing = {kind: {i.as_pointer() for i in getattr(bpy.data, kind)} for kind in _CREATED_KINDS}
        self._model = bytes(scene[MODEL_PROPERTY]) if MODEL_PROPERTY in scene else None
        self._values = {name: getattr(settings, name) for name in _scalar_names(settings)}
        self._target = settings.target
        self._sliders = _rows(settings.weights, _SLIDER_FIELDS)
        self._ranks = _rows(settings.mode_ranks, _RANK_FIELDS)
        self._clips = [({name: getattr(c, name) for name in _scalar_names(c) + ["action", "armature"]},
                        c.get(IMPORT_WARNING)) for c in settings.clips]
        self._n_ratings = len(settings.ratings)
        retarget = settings.retarget
        self._retarget = ({name: getattr(retarget, name) for name in _scalar_names(retarget)},
                          retarget.target, _rows(retarget.bone_map, _BONE_PAIR_FIELDS))
        self._timing = ([getattr(scene, n) for n in _TIMING], [getattr(scene.render, n) for n in _RENDER_TIMING])
        return self

    def __exit__(self, kind, error, traceback) -> bool:
        if error is None:
            return False
        self.roll_back()
        if not isinstance(error, REFUSALS):
            return False
        self.operator.report({'ERROR'}, f"{self.failure}: {error_text(error)}")
        self.result = {'CANCELLED'}
        return True

    def roll_back(self) -> None:
        """Remove the data-blocks created since entry and put the snapshot back."""
        created = [i for kind in _CREATED_KINDS for i in getattr(bpy.data, kind)
                   if i.as_pointer() not in self._existing[kind]]
        scene, settings = self.scene, self.scene.motion_tensor
        if created:
            bpy.data.batch_remove(created)
        set_model_bytes(scene, self._model)
        for name, value in self._values.items():
            if name != "live" and getattr(settings, name) != value:
                setattr(settings, name, value)
        _put_rows(settings.weights, _SLIDER_FIELDS, self._sliders)
        _put_rows(settings.mode_ranks, _RANK_FIELDS, self._ranks)
        self._put_clips(settings.clips)
        while len(settings.ratings) > self._n_ratings:
            settings.ratings.remove(len(settings.ratings) - 1)
        try:
            alive = self._target is None or self._target.name in bpy.data.objects
        except ReferenceError:  # the failed operation removed it
            alive = False
        settings.target = self._target if alive else None
        self._put_retarget(settings.retarget)
        settings["live"] = self._values["live"]
        frames, rates = self._timing
        for owner, names, values in ((scene.render, _RENDER_TIMING, rates), (scene, _TIMING, frames)):
            for name, value in zip(names, values):
                if getattr(owner, name) != value:
                    setattr(owner, name, value)

    def _put_retarget(self, retarget) -> None:
        values, target, pairs = self._retarget
        for name, value in values.items():
            if getattr(retarget, name) != value:
                setattr(retarget, name, value)
        _put_rows(retarget.bone_map, _BONE_PAIR_FIELDS, pairs)
        try:
            alive = target is None or target.name in bpy.data.objects
        except ReferenceError:
            alive = False
        retarget.target = target if alive else None

    def _put_clips(self, clips) -> None:
        while len(clips) > len(self._clips):
            clips.remove(len(clips) - 1)
        for clip, (values, warning) in zip(clips, self._clips):
            if warning is None:
                clip.pop(IMPORT_WARNING, None)
            else:
                clip[IMPORT_WARNING] = warning
            for name, value in values.items():
                try:
                    if getattr(clip, name) != value:
                        setattr(clip, name, value)
                except ReferenceError:  # a pointer to a data-block removed above
                    setattr(clip, name, None)


def run_change(operator, context, failure: str, work) -> set[str]:
    """``work(operator, context)`` as one :class:`SceneChange`: the operator's result,
    ``{'CANCELLED'}`` with ``"<failure>: <error>"`` reported when the work refuses."""
    with SceneChange(operator, context, failure) as change:
        work(operator, context)
    return change.result
