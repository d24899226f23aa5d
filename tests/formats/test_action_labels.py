"""Labels from an Action's name (issue 26 §1, core half): what add_actions gives a clip."""

from __future__ import annotations

from pathlib import PurePosixPath

import pytest

from motion_tensor.formats.naming import action_labels, clip_labels

# How Blender names the Action of an imported clip file with stem S: its BVH importer takes the
# stem as it is; its FBX importer "<object>|<stack>" or "<object>|<stack>|<layer>", the stack of a
# file Blender's FBX exporter wrote being "<object>|<action>"; a second import gets ".001".
BLENDER_NAMES = {
    "bvh": lambda stem: stem,
    "fbx": lambda stem: f"Armature|{stem}",
    "fbx_layer": lambda stem: f"Armature|Armature|{stem}|BaseLayer",
    "copy": lambda stem: f"{stem}.001",
}


@pytest.mark.parametrize("importer", sorted(BLENDER_NAMES))
def test_actions_named_after_manifest_clips_get_the_files_labels(manifest, importer):
    stems = [PurePosixPath(row["path"]).stem for row in manifest
             if row["path"].endswith((".amc", ".bvh")) and "bvh_fixtures" not in row["path"]]
    assert len(stems) > 50
    names = [BLENDER_NAMES[importer](stem) for stem in stems]
    assert action_labels(names) == clip_labels(stems)
    assert any(labels["dataset"] == "CMU" for labels in action_labels(names))


def test_new_takes_rank_after_the_clips_already_there():
    known = ["HDM_bk_grabHighR_005_120", "Armature|HDM_bk_grabHighR_006_120"]
    labels = action_labels(["HDM_bk_grabHighR_009_120", "HDM_bk_grabHighR_007_120.001"], known)
    assert [entry["repetition"] for entry in labels] == [4, 3]
    assert all(entry["actor"] == "bk" and entry["style"] == "grabHighR" for entry in labels)


@pytest.mark.parametrize("name, style", [
    ("Walk", "Walk"), ("Walk.001", "Walk"), ("Armature|mixamo.com|Layer0", "Armature|mixamo.com|Layer0"),
    ("walk01", "walk01"), ("  idle  ", "idle"),
])
def test_other_names_are_the_style_with_the_rest_left_to_the_user(name, style):
    assert action_labels([name]) == [{"style": style}]


def test_a_label_typed_as_text_is_the_models_own_else_a_number_or_the_text():
    """The one text -> label conversion (Build's clip labels, Analyse's new cell, take order)."""
    from motion_tensor.formats.naming import label_from_text
    assert label_from_text(" 3 ") == 3 and label_from_text("bd") == "bd"
    assert label_from_text("02", known=["01", "02"]) == "02"  # CMU subjects stay as written
    assert label_from_text("2", known=[1, 2]) == 2 and label_from_text("3", known=[1, 2]) == 3
    assert label_from_text("²") == "²"  # str.isdigit takes it; int() does not
