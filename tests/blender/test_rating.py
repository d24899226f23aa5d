"""Blind rating sessions, rating sheets and the ratings CSV (issue 15 §2, Bad input, Done when)."""

import csv
import json

import bpy
import numpy as np
import pytest

from model_clips import EXAMPLES
from rendered import figure, video_frame

RANKS = "frame=12 dof=16; frame=32 dof=60; actor=1"


def _session(scene):
    return json.loads(scene.motion_tensor.rating_session)


def _figure_colours(scene):
    """The material each compared figure's boxes show (object-linked slots override the mesh's)."""
    roles = {o["motion_tensor_role"]: o for o in scene.objects if o.get("motion_tensor_role") in
             ("original", "reconstruction")}
    return {role: obj.children[0].material_slots[0].material.name for role, obj in roles.items()}


@pytest.fixture
def session(scene):
    clips = ", ".join(c.name for c in scene.motion_tensor.clips[:2])
    assert bpy.ops.motion_tensor.start_rating_session(clips=clips, ranks=RANKS, rater="ann", seed=7) == {'FINISHED'}
    return scene


def test_a_session_plans_every_pair_and_shows_the_first_blind(session):
    settings = session.motion_tensor
    data = _session(session)
    pairs = {(e["clip"], json.dumps(e["ranks"], sort_keys=True)) for e in data["entries"]}
    assert len(data["entries"]) == len(pairs) == 6 and data["rater"] == "ann" and data["blind"]
    assert {e["original_side"] for e in data["entries"]} == {"A", "B"}
    first = data["entries"][0]
    captions = {o["motion_tensor_caption"]: o.data.body for o in session.objects if o.get("motion_tensor_caption")}
    assert captions == {"original": first["original_side"],
                        "reconstruction": "B" if first["original_side"] == "A" else "A"}
    assert len(set(_figure_colours(session).values())) == 1  # colour does not tell the original
    original, reconstruction = (o for role in ("original", "reconstruction") for o in session.objects
                                if o.get("motion_tensor_role") == role)
    assert (original.location.x < reconstruction.location.x) == (first["original_side"] == "A")
    assert settings.compare_clip == first["clip"] and settings.rating_index == 0


def test_rating_moves_on_counts_seconds_and_survives_saving(session, tmp_path):
    assert bpy.ops.motion_tensor.rate_pair(rating='SATISFYING') == {'FINISHED'}
    assert bpy.ops.motion_tensor.rate_pair(rating='CANNOT_TELL') == {'FINISHED'}
    assert session.motion_tensor.rating_index == 2
    assert bpy.ops.motion_tensor.show_rating_pair(step=-1) == {'FINISHED'}
    assert session.motion_tensor.rating_index == 1
    with pytest.raises(RuntimeError, match="no pair 0: the session has pairs 1 to 6"):
        bpy.ops.motion_tensor.show_rating_pair(step=-2)
    blend = tmp_path / "rating.blend"
    assert bpy.ops.wm.save_as_mainfile(filepath=str(blend)) == {'FINISHED'}
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    entries = _session(bpy.context.scene)["entries"]
    assert [e["rating"] for e in entries[:3]] == ["SATISFYING", "CANNOT_TELL", None]
    assert all(e["seconds_watched"] > 0 for e in entries[:2])
    assert bpy.context.scene.motion_tensor.rating_index == 1


def test_export_writes_the_issue_columns_with_the_model_e_mot(session, tmp_path, registered):
    assert bpy.ops.motion_tensor.rate_pair(rating='EXCELLENT') == {'FINISHED'}
    path = tmp_path / "ratings.csv"
    assert bpy.ops.motion_tensor.export_ratings(filepath=str(path)) == {'FINISHED'}
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == ("rater", "clip", "ranks", "memory_percent", "e_mot", "original_side", "rating",
                              "seconds_watched")
    entries = _session(session)["entries"]
    assert [(r["clip"], r["original_side"]) for r in rows] == [(e["clip"], e["original_side"]) for e in entries]
    assert rows[0]["rating"] == "1" and rows[1]["rating"] == "" and rows[0]["rater"] == "ann"
    # E_mot of the last pair shown (the second, after rating the first) is what Compare showed
    assert float(rows[1]["e_mot"]) == pytest.approx(session.motion_tensor.compare_e_mot, rel=1e-5)
    assert 0 < float(rows[1]["memory_percent"]) < 100


def test_single_ratings_export_with_the_issue_columns(scene, tmp_path):
    assert bpy.ops.motion_tensor.compare(clip_index=1, ranks="dof=8") == {'FINISHED'}
    assert bpy.ops.motion_tensor.rate_comparison(rating='SATISFYING', rater="bo") == {'FINISHED'}
    e_mot = scene.motion_tensor.compare_e_mot
    path = tmp_path / "ratings.csv"
    assert bpy.ops.motion_tensor.export_ratings(filepath=str(path)) == {'FINISHED'}
    with open(path, newline="", encoding="utf-8") as f:
        (row,) = list(csv.DictReader(f))
    assert (row["rater"], row["clip"], row["original_side"], row["rating"]) == \
        ("bo", scene.motion_tensor.clips[1].name, "A", "4")
    assert float(row["e_mot"]) == pytest.approx(e_mot, rel=1e-5) and "dof=8" in row["ranks"].split()


@pytest.mark.parametrize("arguments, message", [
    ({"ranks": "frame=12 frame=16"}, r"setting 1 'frame=12 frame=16' gives frame twice"),
    ({"ranks": "dof=16; dof=500"}, r"setting 2: rank dof=500 is out of range: dof takes 1 to 119"),
    ({"clips": "HDM_nobody_001"}, r"clip 'HDM_nobody_001' is not a recorded clip of the model"),
])
def test_bad_sessions_are_one_clear_report_and_change_nothing(scene, arguments, message):
    objects = len(bpy.data.objects)
    with pytest.raises(RuntimeError, match="Cannot start the rating session: " + message):
        bpy.ops.motion_tensor.start_rating_session(**{"ranks": RANKS, **arguments})
    assert not scene.motion_tensor.rating_session and len(bpy.data.objects) == objects


def test_a_sheet_with_unknown_columns_is_refused_and_the_session_kept(session, tmp_path):
    before = session.motion_tensor.rating_session
    sheet = tmp_path / "sheet.csv"
    sheet.write_text("rater,clip,ranks,memory_percent,e_mot,original_side,rating,seconds_watched,mood\n")
    with pytest.raises(RuntimeError, match=r"Cannot import the ratings: .*sheet.csv:1: unknown column 'mood'"):
        bpy.ops.motion_tensor.import_ratings(filepath=str(sheet))
    sheet.write_text("pair,rating,seconds_watched\n1,2,3\n7,1,1\n")
    with pytest.raises(RuntimeError, match=r"Cannot import the ratings: .*sheet.csv:3: pair 7 is not in the "
                                           r"session, which has pairs 1 to 6"):
        bpy.ops.motion_tensor.import_ratings(filepath=str(sheet))
    assert session.motion_tensor.rating_session == before


def test_a_sheet_is_joined_with_the_key_beside_its_folder_in_a_file_without_the_session(session, tmp_path):
    from motion_tensor.ratings import key_path
    planned = _session(session)
    folder = tmp_path / "for ann"
    folder.mkdir()
    key_path(folder).write_text(json.dumps(planned), encoding="utf-8")
    (folder / "sheet.csv").write_text("pair,rating,seconds_watched\n2,poor,4.5\n1,excellent,\n")
    session.motion_tensor.rating_session = ""
    with pytest.raises(RuntimeError, match=r"Cannot import the ratings: no rating session to join the sheet with.*"
                                           r"give the key"):
        bpy.ops.motion_tensor.import_ratings(filepath=str(tmp_path / "sheet.csv"))
    assert not session.motion_tensor.rating_session
    assert bpy.ops.motion_tensor.import_ratings(filepath=str(folder / "sheet.csv")) == {'FINISHED'}
    entries = _session(session)["entries"]
    assert [(e["clip"], e["original_side"], e["rating"]) for e in entries[:3]] == \
        [(p["clip"], p["original_side"], rating) for p, rating in zip(planned["entries"], ("EXCELLENT", "POOR", None))]
    assert entries[1]["seconds_watched"] == 4.5


def test_rendering_a_session_to_an_unwritable_folder_writes_nothing(session, tmp_path):
    blocker = tmp_path / "notes.txt"
    blocker.write_text("a file, not a folder")
    before = session.motion_tensor.rating_session
    with pytest.raises(RuntimeError, match=f"Cannot render the rating session: .*{blocker}"):
        bpy.ops.motion_tensor.render_rating_session(directory=str(blocker / "session"), resolution=64)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]
    assert session.motion_tensor.rating_session == before


def test_the_compare_panel_shows_the_session_progress_scale_and_buttons(session):
    from panel_layout import draw_panels
    assert bpy.ops.motion_tensor.rate_pair(rating='GOOD') == {'FINISHED'}
    drawn = draw_panels(("compare",))
    assert ("label", "Pair 2 / 6   (1 rated)") in drawn
    operators = [name for kind, name in drawn if kind == "operator"]
    assert operators.count("motion_tensor.rate_pair") == 7  # six grades and "cannot tell"
    assert operators.count("motion_tensor.show_rating_pair") == 2
    assert {"motion_tensor.render_rating_session", "motion_tensor.import_ratings",
            "motion_tensor.clear_comparison"} <= set(operators)


def test_the_readme_rating_script_renders_rates_exports_and_analyses_a_blind_session(clean_scene, tmp_path,
                                                                                      monkeypatch):
    import runpy
    out = tmp_path / "out"
    monkeypatch.setattr("sys.argv", ["blender", "--background", "--python", "rating_session.py", "--", str(out)])
    runpy.run_path(str(EXAMPLES / "rating_session.py"), run_name="__main__")
    # the rater's folder: the videos and a sheet of pair numbers, nothing that tells a pair's clip, ranks or side
    assert sorted(p.name for p in (out / "session").iterdir()) == [f"pair_{k:02d}.mp4" for k in range(1, 7)] \
        + ["sheet.csv"]
    with open(out / "session" / "sheet.csv", newline="", encoding="utf-8") as f:
        sheet = list(csv.reader(f))
    assert sheet == [["pair", "rating", "seconds_watched"]] + [[str(k), "", ""] for k in range(1, 7)]
    session = json.loads((out / "session.key.json").read_text())  # the key, beside the folder
    assert session == _session(bpy.context.scene) | {"entries": session["entries"]}
    entries = session["entries"]
    assert len(entries) == 6 and session["blind"] and len({e["clip"] for e in entries}) == 2
    assert sorted(e["original_side"] for e in entries) == ["A", "A", "A", "B", "B", "B"]
    n_frames = bpy.context.scene.frame_end - bpy.context.scene.frame_start + 1
    videos = sorted((out / "session").glob("pair_*.mp4"))
    assert [v.name for v in videos] == [f"pair_{k:02d}.mp4" for k in range(1, 7)]
    for video in videos:
        clip = bpy.data.movieclips.load(str(video))
        assert clip.frame_duration == n_frames and tuple(clip.size) == (192, 96)
        bpy.data.movieclips.remove(clip)
    picture = video_frame(videos[0], n_frames // 2, tmp_path)
    halves = [picture[:, :96], picture[:, 96:]]
    colours = [half[figure(half) & (half.max(axis=-1) - half.min(axis=-1) > 0.0)].mean(axis=0) for half in halves]
    assert np.abs(colours[0] - colours[1]).max() < 0.08  # A and B look alike: one colour for both
    with open(out / "ratings.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert [(r["clip"], r["original_side"]) for r in rows] == [(e["clip"], e["original_side"]) for e in entries]
    assert all(float(r["e_mot"]) > 0 and r["rating"] in {"1", "3", "5"} and r["rater"] == "demo" for r in rows)
    markdown = (out / "ratings.md").read_text()
    assert "| frame=6 dof=6 |" in markdown and "Spearman" in markdown


def test_readme_shows_the_rating_script():
    readme = (EXAMPLES.parents[2] / "README.md").read_text(encoding="utf-8")
    text = (EXAMPLES / "rating_session.py").read_text(encoding="utf-8")
    assert text[text.index("import csv"):] in readme, "README's copy of rating_session.py is out of date"


def test_the_rating_items_are_the_core_scale(registered):
    ratings = registered.motion_tensor.ratings
    assert registered.operators.state.RATING_ITEMS == [
        (key, name, f"{description} (grade {grade})")
        for grade, (key, name, description) in enumerate(ratings.RATING_SCALE, start=1)]
    assert registered.operators.state.SESSION_RATING_ITEMS[-1] == ratings.CANNOT_TELL
