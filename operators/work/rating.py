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

from ...motion_tensor.ratings import (
    RatingRow, RatingSession, format_ranks, import_ratings, key_path, load_session, parse_rank_setting,
    parse_rank_settings, rating_session, session_rows, write_rating_sheet, write_ratings_csv,
)
from ..packed_model import scene_model
from ..scene_change import output_path
from .compare import show_comparison, shown_since, video_job


def scene_session(scene):
    """The scene's rating session (LookupError when none was started)."""
    text = scene.motion_tensor.rating_session
    if not text:
        raise LookupError("no rating session: start one first")
    return RatingSession.from_dict(json.loads(text), where=f"the rating session of scene {scene.name!r}")


def store_session(scene, session) -> None:
    scene.motion_tensor.rating_session = json.dumps(session.to_dict())


def _watched(scene) -> float:
    """Seconds since the comparison was shown; the clock restarts."""
    now = time.monotonic()
    since = shown_since.get(scene.as_pointer(), now)
    shown_since[scene.as_pointer()] = now
    return now - since


def show_pair(operator, context, session, index: int) -> None:
    """Show the session's pair ``index``: blind, the original on its hidden side."""
    scene = context.scene
    entry = session.entries[index]
    clip = scene.motion_tensor.clips.get(entry.clip)
    if clip is None:
        raise LookupError(f"clip {entry.clip!r} of the rating session is not in the clip list: import it again")
    show_comparison(operator, context, clip, entry.ranks, entry.original_side if session.blind else None)
    scene.motion_tensor.rating_index = index
    operator.report({'INFO'}, f"Pair {session.progress(index)}: {entry.clip} at {format_ranks(entry.ranks)}")


def rating_rows(scene) -> list:
    """The ratings CSV's rows: the session's pairs (memory and E_mot measured on the model), then
    the single ratings of comparisons."""
    rows = session_rows(scene_session(scene), scene_model(scene)) if scene.motion_tensor.rating_session else []
    for r in scene.motion_tensor.ratings:
        rows.append(RatingRow(r.rater, r.name, parse_rank_setting(r.ranks), r.memory_percent, r.e_mot,
                              r.original_side or None, r.rating, r.seconds_watched))
    return rows


def start_session(operator, context) -> None:
    """Plan a rating session (every clip at every rank setting, in a seeded random order, the original"""
    scene = context.scene
    model = scene_model(scene)
    clips = [c.strip() for c in operator.clips.replace("\n", ",").split(",") if c.strip()] or None
    session = rating_session(clips, parse_rank_settings(operator.ranks, model), blind=operator.blind,
                             seed=None if operator.seed < 0 else operator.seed, rater=operator.rater, model=model)
    store_session(scene, session)
    show_pair(operator, context, session, 0)
    operator.report({'INFO'}, f"Rating session of {len(session.entries)} pairs (seed {session.seed})")


def show_next_pair(operator, context) -> None:
    """Show the session's next (or previous) pair"""
    scene = context.scene
    session = scene_session(scene)
    index = scene.motion_tensor.rating_index + operator.step
    if not 0 <= index < len(session.entries):
        raise LookupError(f"no pair {index + 1}: the session has pairs 1 to {len(session.entries)}")
    entry = session.entries[scene.motion_tensor.rating_index]
    entry.seconds_watched += _watched(scene)
    store_session(scene, session)
    show_pair(operator, context, session, index)


def rate_pair(operator, context) -> None:
    """Rate the pair shown on the paper's scale (or "cannot tell") and show the next one"""
    scene = context.scene
    session = scene_session(scene)
    index = scene.motion_tensor.rating_index
    session.entries[index].rating = operator.rating
    session.entries[index].seconds_watched += _watched(scene)
    store_session(scene, session)
    operator.report({'INFO'}, f"Pair {session.progress(index)} rated; {session.n_rated} of "
                              f"{len(session.entries)} rated")
    if index + 1 < len(session.entries):
        show_pair(operator, context, session, index + 1)


def render_session(operator, context) -> None:
    """Render the session for rating outside Blender: a folder for the rater with one video per pair"""
    scene, window_manager = context.scene, context.window_manager
    started = time.perf_counter()
    session, shown = scene_session(scene), scene.motion_tensor.rating_index
    if not operator.directory.strip():
        raise ValueError("no folder given: set the folder")
    folder = os.path.abspath(bpy.path.abspath(operator.directory))
    key = key_path(folder)
    os.makedirs(folder, exist_ok=True)
    scratch = tempfile.mkdtemp(prefix=".motion-tensor-session-", dir=folder)
    window_manager.progress_begin(0, len(session.entries))
    try:
        for k in range(len(session.entries)):
            show_pair(operator, context, session, k)
            _, run = video_job(context, os.path.join(scratch, f"pair_{k + 1:02d}.mp4"), operator.resolution,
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
    show_pair(operator, context, session, shown)
    operator.report({'INFO'}, f"Wrote {len(session.entries)} videos and sheet.csv for the rater to {folder}, "
                              f"the key to {key} in {time.perf_counter() - started:.1f} s")


def import_sheet(operator, context) -> None:
    """Take the ratings of a filled sheet (or a ratings CSV) into the rating session, joined with its key"""
    scene = context.scene
    sheet = os.path.abspath(bpy.path.abspath(operator.filepath))
    beside = key_path(os.path.dirname(sheet))
    if operator.key.strip():
        session = load_session(os.path.abspath(bpy.path.abspath(operator.key)))
    elif scene.motion_tensor.rating_session:
        session = scene_session(scene)
    elif beside.is_file():
        session = load_session(beside)
    else:
        raise LookupError(f"no rating session to join the sheet with: start one, or give the key "
                          f"file Render Rating Session wrote ({beside.name} beside the rater's folder)")
    session = import_ratings(session, sheet)
    store_session(scene, session)
    operator.report({'INFO'}, f"{session.n_rated} of {len(session.entries)} pairs rated")


def rate_comparison(operator, context) -> None:
    """Store a rating of the compared reconstruction, with its ranks and E_mot"""
    settings = context.scene.motion_tensor
    clip = settings.clips.get(settings.compare_clip)
    item = settings.ratings.add()
    item.name = settings.compare_clip
    if clip is not None:
        item.actor, item.style, item.repetition = clip.actor, clip.style, clip.repetition
    item.ranks = settings.compare_ranks
    item.e_mot = settings.compare_e_mot
    item.memory_percent = settings.compare_memory_percent
    item.rating, item.rater = operator.rating, operator.rater
    item.seconds_watched = _watched(context.scene)
    settings.active_rating_index = len(settings.ratings) - 1
    operator.report({'INFO'}, f"Rated {item.name} at {item.ranks} (E_mot {item.e_mot:.3f} deg): "
                              f"{bpy.types.UILayout.enum_item_name(item, 'rating', item.rating)}")


def export_ratings(operator, context) -> None:
    """Write the ratings to CSV (rater, clip, ranks, memory %, E_mot, original side, rating, seconds"""
    path = output_path(operator.filepath, operator.filename_ext)
    rows = rating_rows(context.scene)
    if not rows:
        raise LookupError("no ratings to export: compare a clip and rate it, or start a rating session")
    write_ratings_csv(path, rows)
    operator.report({'INFO'}, f"Wrote {len(rows)} ratings to {path}")
