"""Rating reconstructions: single ratings of a comparison, blind A/B sessions, and the ratings CSV.

A session (the core's :class:`~motion_tensor.ratings.RatingSession`) lives in the scene as JSON
(``scene.motion_tensor.rating_session``), so it survives saving and reopening; ``rating_index``
is the pair shown, by :func:`.compare.show_comparison`, as "A" and "B" with the original's side
hidden.  The rater grades it on the paper's scale or says "cannot tell"; the seconds watched add
up.  Rated outside Blender, Render Rating Session gives the rater a folder of one video per pair and
a sheet of pair numbers only; the key (each pair's clip, ranks and original side) stays in the .blend
and in ``<folder>.key.json`` beside the folder, and Import Ratings joins the filled sheet with it.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from .compare import show_comparison, shown_since, video_job
from .packed_model import NeedsModel, scene_model
from .scene_change import MATCH_SCENE_TIMING, SceneChange, output_path
from .state import RATING_ITEMS, SESSION_RATING_ITEMS


def scene_session(scene):
    """The scene's rating session (LookupError when none was started)."""
    from ..motion_tensor.ratings import RatingSession
    text = scene.motion_tensor.rating_session
    if not text:
        raise LookupError("no rating session: start one first")
    return RatingSession.from_dict(json.loads(text), where=f"the rating session of scene {scene.name!r}")


def store_session(scene, session) -> None:
    scene.motion_tensor.rating_session = json.dumps(session.to_dict())


def session_status(scene) -> tuple[str, int, str] | None:
    """The Compare panel's ("7 / 24", pairs rated, the shown pair's rating or ""); None: no session."""
    if not scene.motion_tensor.rating_session:
        return None
    session = scene_session(scene)
    index = min(scene.motion_tensor.rating_index, len(session.entries) - 1)
    return session.progress(index), session.n_rated, session.entries[index].rating or ""


def _watched(scene) -> float:
    """Seconds since the comparison was shown; the clock restarts."""
    now = time.monotonic()
    since = shown_since.get(scene.as_pointer(), now)
    shown_since[scene.as_pointer()] = now
    return now - since


def show_pair(operator, context, session, index: int) -> None:
    """Show the session's pair ``index``: blind, the original on its hidden side."""
    from ..motion_tensor.ratings import format_ranks
    scene = context.scene
    entry = session.entries[index]
    clip = scene.motion_tensor.clips.get(entry.clip)
    if clip is None:
        raise LookupError(f"clip {entry.clip!r} of the rating session is not in the clip list: import it again")
    show_comparison(operator, context, clip, entry.ranks, entry.original_side if session.blind else None)
    scene.motion_tensor.rating_index = index
    operator.report({'INFO'}, f"Pair {session.progress(index)}: {entry.clip} at {format_ranks(entry.ranks)}")


class MOTION_TENSOR_OT_start_rating_session(NeedsModel, bpy.types.Operator):
    """Plan a rating session (every clip at every rank setting, in a seeded random order, the original
    shown as A or B at random) and show its first pair"""

    bl_idname = "motion_tensor.start_rating_session"
    bl_label = "Start Rating Session"
    bl_options = {'REGISTER', 'UNDO'}

    clips: StringProperty(name="Clips", description="Clip names separated by commas; empty: every clip of "
                                                    "the model")
    ranks: StringProperty(name="Ranks", default="frame=12 dof=16; frame=32 dof=60; actor=2",
                          description="Rank settings separated by ';' (modes not named keep full rank)")
    blind: BoolProperty(name="Blind", default=True, description="Show the original as A or B at random")
    rater: StringProperty(name="Rater", description="Who rates")
    seed: IntProperty(name="Seed", default=-1, min=-1, description="Seed of the order and sides; -1: random")
    match_scene_timing: BoolProperty(**MATCH_SCENE_TIMING)

    def execute(self, context):
        from ..motion_tensor.ratings import parse_rank_settings, rating_session
        scene = context.scene
        with SceneChange(self, context, "Cannot start the rating session") as change:
            model = scene_model(scene)
            clips = [c.strip() for c in self.clips.replace("\n", ",").split(",") if c.strip()] or None
            session = rating_session(clips, parse_rank_settings(self.ranks, model), blind=self.blind,
                                     seed=None if self.seed < 0 else self.seed, rater=self.rater, model=model)
            store_session(scene, session)
            show_pair(self, context, session, 0)
            self.report({'INFO'}, f"Rating session of {len(session.entries)} pairs (seed {session.seed})")
        return change.result


class MOTION_TENSOR_OT_show_rating_pair(bpy.types.Operator):
    """Show the session's next (or previous) pair"""

    bl_idname = "motion_tensor.show_rating_pair"
    bl_label = "Show Rating Pair"
    bl_options = {'REGISTER', 'UNDO'}

    step: IntProperty(name="Step", default=1, description="1: the next pair, -1: the previous one")
    match_scene_timing: BoolProperty(**MATCH_SCENE_TIMING)

    def execute(self, context):
        scene = context.scene
        with SceneChange(self, context, "Cannot show the pair") as change:
            session = scene_session(scene)
            index = scene.motion_tensor.rating_index + self.step
            if not 0 <= index < len(session.entries):
                raise LookupError(f"no pair {index + 1}: the session has pairs 1 to {len(session.entries)}")
            entry = session.entries[scene.motion_tensor.rating_index]
            entry.seconds_watched += _watched(scene)
            store_session(scene, session)
            show_pair(self, context, session, index)
        return change.result


class MOTION_TENSOR_OT_rate_pair(bpy.types.Operator):
    """Rate the pair shown on the paper's scale (or "cannot tell") and show the next one"""

    bl_idname = "motion_tensor.rate_pair"
    bl_label = "Rate Pair"
    bl_options = {'REGISTER', 'UNDO'}

    rating: EnumProperty(name="Rating", items=SESSION_RATING_ITEMS, default='GOOD',
                         description="The paper's scale, from excellent to poor, or cannot tell")
    match_scene_timing: BoolProperty(**MATCH_SCENE_TIMING)

    def execute(self, context):
        scene = context.scene
        with SceneChange(self, context, "Cannot rate the pair") as change:
            session = scene_session(scene)
            index = scene.motion_tensor.rating_index
            session.entries[index].rating = self.rating
            session.entries[index].seconds_watched += _watched(scene)
            store_session(scene, session)
            self.report({'INFO'}, f"Pair {session.progress(index)} rated; {session.n_rated} of "
                                  f"{len(session.entries)} rated")
            if index + 1 < len(session.entries):
                show_pair(self, context, session, index + 1)
        return change.result


class MOTION_TENSOR_OT_render_rating_session(NeedsModel, bpy.types.Operator):
    """Render the session for rating outside Blender: a folder for the rater with one video per pair
    (pair_01.mp4, ...) and a sheet of pair numbers to fill in; the key to the pairs goes beside the
    folder (<folder>.key.json), not in it"""

    bl_idname = "motion_tensor.render_rating_session"
    bl_label = "Render Rating Session"
    bl_options = {'REGISTER', 'UNDO'}  # it shows each pair in turn, the compare armatures change

    directory: StringProperty(name="Folder", subtype='DIR_PATH', description="The rater's folder to write into")
    resolution: IntProperty(name="Height", default=360, min=64, max=2160, description="Video height, pixels")
    match_scene_timing: BoolProperty(**MATCH_SCENE_TIMING)

    def invoke(self, context, event):
        context.window_manager.fileselect_add(self)
        return {'RUNNING_MODAL'}

    def execute(self, context):
        from ..motion_tensor.ratings import key_path, write_rating_sheet
        scene, window_manager = context.scene, context.window_manager
        started = time.perf_counter()
        with SceneChange(self, context, "Cannot render the rating session") as change:
            session, shown = scene_session(scene), scene.motion_tensor.rating_index
            if not self.directory.strip():
                raise ValueError("no folder given: set the folder")
            folder = os.path.abspath(bpy.path.abspath(self.directory))
            key = key_path(folder)
            os.makedirs(folder, exist_ok=True)
            scratch = tempfile.mkdtemp(prefix=".motion-tensor-session-", dir=folder)
            window_manager.progress_begin(0, len(session.entries))
            try:
                for k in range(len(session.entries)):
                    show_pair(self, context, session, k)
                    _, run = video_job(context, os.path.join(scratch, f"pair_{k + 1:02d}.mp4"), self.resolution,
                                       blind=session.blind)
                    run(None)
                    window_manager.progress_update(k + 1)
                write_rating_sheet(os.path.join(scratch, "sheet.csv"), session)
                session.save(key)  # first: without its key a rendered sheet could not be imported
                for name in sorted(n for n in os.listdir(scratch) if not n.startswith(".")):
                    os.replace(os.path.join(scratch, name), os.path.join(folder, name))
            finally:
                window_manager.progress_end()
                shutil.rmtree(scratch, ignore_errors=True)
            show_pair(self, context, session, shown)
            self.report({'INFO'}, f"Wrote {len(session.entries)} videos and sheet.csv for the rater to {folder}, "
                                  f"the key to {key} in {time.perf_counter() - started:.1f} s")
        return change.result


class MOTION_TENSOR_OT_import_ratings(bpy.types.Operator, ImportHelper):
    """Take the ratings of a filled sheet (or a ratings CSV) into the rating session, joined with its key"""

    bl_idname = "motion_tensor.import_ratings"
    bl_label = "Import Ratings"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".csv"
    filter_glob: StringProperty(default="*.csv", options={'HIDDEN'})
    key: StringProperty(name="Key", subtype='FILE_PATH',
                        description="The session's key file (<folder>.key.json, written by Render Rating "
                                    "Session); empty: the scene's rating session, else the key beside the "
                                    "sheet's folder")

    def execute(self, context):
        from ..motion_tensor.ratings import import_ratings, key_path, load_session
        scene = context.scene
        with SceneChange(self, context, "Cannot import the ratings") as change:
            sheet = os.path.abspath(bpy.path.abspath(self.filepath))
            beside = key_path(os.path.dirname(sheet))
            if self.key.strip():
                session = load_session(os.path.abspath(bpy.path.abspath(self.key)))
            elif scene.motion_tensor.rating_session:
                session = scene_session(scene)
            elif beside.is_file():
                session = load_session(beside)
            else:
                raise LookupError(f"no rating session to join the sheet with: start one, or give the key "
                                  f"file Render Rating Session wrote ({beside.name} beside the rater's folder)")
            session = import_ratings(session, sheet)
            store_session(scene, session)
            self.report({'INFO'}, f"{session.n_rated} of {len(session.entries)} pairs rated")
        return change.result


class MOTION_TENSOR_OT_rate_comparison(bpy.types.Operator):
    """Store a rating of the compared reconstruction, with its ranks and E_mot"""

    bl_idname = "motion_tensor.rate_comparison"
    bl_label = "Rate Comparison"
    bl_options = {'REGISTER', 'UNDO'}

    rating: EnumProperty(name="Rating", items=RATING_ITEMS, default='GOOD',
                         description="The paper's scale, from excellent to poor")
    rater: StringProperty(name="Rater", description="Who rates")

    @classmethod
    def poll(cls, context):
        if not context.scene.motion_tensor.compare_ranks:
            cls.poll_message_set("Compare a clip first")
            return False
        return True

    def execute(self, context):
        settings = context.scene.motion_tensor
        with SceneChange(self, context, "Cannot rate the comparison") as change:
            clip = settings.clips.get(settings.compare_clip)
            item = settings.ratings.add()
            item.name = settings.compare_clip
            if clip is not None:
                item.actor, item.style, item.repetition = clip.actor, clip.style, clip.repetition
            item.ranks = settings.compare_ranks
            item.e_mot = settings.compare_e_mot
            item.memory_percent = settings.compare_memory_percent
            item.rating, item.rater = self.rating, self.rater
            item.seconds_watched = _watched(context.scene)
            settings.active_rating_index = len(settings.ratings) - 1
            self.report({'INFO'}, f"Rated {item.name} at {item.ranks} (E_mot {item.e_mot:.3f} deg): "
                                  f"{bpy.types.UILayout.enum_item_name(item, 'rating', item.rating)}")
        return change.result


def rating_rows(scene) -> list:
    """The ratings CSV's rows: the session's pairs (memory and E_mot measured on the model), then
    the single ratings of comparisons."""
    from ..motion_tensor.ratings import RatingRow, parse_rank_setting, session_rows
    rows = session_rows(scene_session(scene), scene_model(scene)) if scene.motion_tensor.rating_session else []
    for r in scene.motion_tensor.ratings:
        rows.append(RatingRow(r.rater, r.name, parse_rank_setting(r.ranks), r.memory_percent, r.e_mot,
                              r.original_side or None, r.rating, r.seconds_watched))
    return rows


class MOTION_TENSOR_OT_export_ratings(bpy.types.Operator, ExportHelper):
    """Write the ratings to CSV (rater, clip, ranks, memory %, E_mot, original side, rating, seconds
    watched): the session's pairs, rated or not, and the single ratings"""

    bl_idname = "motion_tensor.export_ratings"
    bl_label = "Export Ratings"
    bl_options = {'REGISTER'}

    filename_ext = ".csv"
    filter_glob: StringProperty(default="*.csv", options={'HIDDEN'})

    def execute(self, context):
        from ..motion_tensor.ratings import write_ratings_csv
        with SceneChange(self, context, "Cannot export the ratings") as change:
            path = output_path(self.filepath, self.filename_ext)
            rows = rating_rows(context.scene)
            if not rows:
                raise LookupError("no ratings to export: compare a clip and rate it, or start a rating session")
            write_ratings_csv(path, rows)
            self.report({'INFO'}, f"Wrote {len(rows)} ratings to {path}")
        return change.result


classes = (
    MOTION_TENSOR_OT_start_rating_session,
    MOTION_TENSOR_OT_show_rating_pair,
    MOTION_TENSOR_OT_rate_pair,
    MOTION_TENSOR_OT_render_rating_session,
    MOTION_TENSOR_OT_import_ratings,
    MOTION_TENSOR_OT_rate_comparison,
    MOTION_TENSOR_OT_export_ratings,
)
