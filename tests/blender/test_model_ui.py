"""Model operators on real HDM05 clips: build, sliders, synthesis, persistence, comparison, ratings.

One small tensor (2 styles x 2 actors x 2 repetitions of grabHighR and
depositFloorR) is built once through the operators and saved as a .blend;
tests that need a fresh scene reopen that file, which exercises the model
packed inside the .blend at the same time.
"""

import csv
import hashlib
import json

import bpy
import numpy as np
import pytest

from blender_poses import evaluated_heads
from model_clips import CLIPS, import_clips, run_headless_script
from panel_layout import RecordingLayout
from rendered import figure, read_png

TOLERANCE = 1e-4


def core_synthesis(scene, model, weights):
    """The core's synthesis as the Synthesize operator and the live sliders ask for it
    (``operators.work.synthesis.keyed_synthesis``): on the target's skeleton, with the scene's Blend Timing."""
    timing = scene.motion_tensor.blend_timing and model.tensor.warp_times is not None
    return model.synthesize(weights, skeleton=model.tensor.reference_skeleton, timing=timing)


def expected_heads(bridge, obj, motion, frames):
    names = [b.name for b in obj.pose.bones]
    positions = motion.positions()[np.asarray(frames) - 1][:, [motion.skeleton.names.index(n) for n in names]]
    return bridge.to_blender_space(positions, motion.skeleton.up_axis) + np.array(obj.matrix_world.translation)


def test_build_fills_the_panel_state(scene, store):
    settings = scene.motion_tensor
    model = store.scene_model(scene)
    assert model.tensor.modes == ("frame", "dof", "actor", "style", "repetition")
    assert model.tensor.data.shape[1:] == (119, 2, 2, 2)
    assert settings.tensor_shape.startswith(f"frame {model.tensor.n_frames} x dof 119 x actor 2")
    assert [(r.name, r.maximum) for r in settings.mode_ranks] == list(model.ranks.items())
    assert {(w.mode, w.label): w.weight for w in settings.weights} == pytest.approx({
        ("actor", "bd"): 0.5, ("actor", "bk"): 0.5, ("style", "depositFloorR"): 0.5,
        ("style", "grabHighR"): 0.5, ("repetition", "1"): 0.5, ("repetition", "2"): 0.5})
    assert settings.e_total < 1e-6  # full rank
    assert settings.memory_percent > 100.0
    weight = settings.weights[0].bl_rna.properties["weight"]
    assert weight.soft_min < 0.0 and weight.soft_max > 1.0  # sliders reach into extrapolation
    assert weight.hard_min < weight.soft_min and weight.hard_max > weight.soft_max
    target = settings.target
    assert target is not None and target.animation_data.action is not None
    assert len(target.children) == 1 and target.children[0].type == 'MESH'  # boxes for rendering


def test_build_reports_missing_cells_and_changes_nothing(registered, mocap_dir):
    bpy.ops.wm.read_homefile(use_empty=True)
    clips = {style: files[:3] for style, files in CLIPS.items()}  # bk has one take of each style
    import_clips(mocap_dir, clips)
    bpy.context.scene.motion_tensor.repetitions = 'strict'
    before = (len(bpy.data.objects), len(bpy.data.actions), set(bpy.context.scene.keys()))
    with pytest.raises(RuntimeError, match=r"grid cells have no clip \(actor bk, style \w+, repetition 2"):
        bpy.ops.motion_tensor.build_model()
    assert (len(bpy.data.objects), len(bpy.data.actions), set(bpy.context.scene.keys())) == before
    assert not bpy.context.scene.motion_tensor.weights


def test_one_hot_sliders_reproduce_the_reconstruction(scene, bridge, store):
    # A cell's reconstruction has the reference clip's timing: so has the synthesis without Blend Timing.
    scene.motion_tensor.blend_timing = False
    model = store.scene_model(scene)
    for cell in ({"actor": "bd", "style": "grabHighR", "repetition": 1},
                 {"actor": "bk", "style": "depositFloorR", "repetition": 2}):
        weights = {mode: {label: 1.0} for mode, label in cell.items()}
        assert bpy.ops.motion_tensor.synthesize(weights=json.dumps(weights)) == {'FINISHED'}
        target = scene.motion_tensor.target
        keyed = bridge.motion_from_action(target)
        reconstruction = model.reconstruct(cell)
        assert target.animation_data.action.name == f"Synth {cell['actor']} | {cell['style']} | {cell['repetition']}"
        dots = np.abs(np.sum(keyed.rotations * reconstruction.rotations, axis=-1))
        np.testing.assert_allclose(dots, 1.0, atol=TOLERANCE)
        np.testing.assert_allclose(keyed.root_translation, reconstruction.root_translation, atol=TOLERANCE)


def test_synthesized_pose_equals_core_synthesis(scene, bridge, store, names):
    weights = {"style": {"grabHighR": 0.7, "depositFloorR": 0.3}, "actor": {"bd": 1.2, "bk": -0.2}}
    assert bpy.ops.motion_tensor.synthesize(weights=json.dumps(weights)) == {'FINISHED'}
    target = scene.motion_tensor.target
    model = store.scene_model(scene)
    assert scene.motion_tensor.blend_timing  # the default: the blend's own duration
    motion = core_synthesis(scene, model, weights)
    frames = [1, motion.n_frames // 3, motion.n_frames // 2, motion.n_frames]
    heads = evaluated_heads(target, frames)
    np.testing.assert_allclose(heads, expected_heads(bridge, target, motion, frames), atol=TOLERANCE)
    stored = json.loads(target.animation_data.action[names.WEIGHTS_PROPERTY])
    assert stored["style"] == pytest.approx({"depositFloorR": 0.3, "grabHighR": 0.7})


def test_live_sliders_after_reopening_rewrite_the_action_in_place(scene, ops, bridge, store, registered):
    settings = scene.motion_tensor
    # the caches were emptied before reopening: the model was decoded from the .blend's bytes
    assert list(store._models) == [settings.model_hash]
    settings.live = True
    action = settings.target.animation_data.action
    assert action.get(registered.operators.names.LIVE_PROPERTY)
    style = {w.label: w for w in settings.weights if w.mode == "style"}
    style["grabHighR"].weight = 1.0
    style["depositFloorR"].weight = 0.0
    assert settings.target.animation_data.action == action  # rewritten, not replaced
    keyed = bridge.motion_from_action(settings.target)
    expected = core_synthesis(scene, store.scene_model(scene), {"style": {"grabHighR": 1.0, "depositFloorR": 0.0}})
    assert keyed.n_frames == expected.n_frames
    np.testing.assert_allclose(np.abs(np.sum(keyed.rotations * expected.rotations, axis=-1)), 1.0,
                               atol=TOLERANCE)
    # the pose on screen follows without a frame change: the rewrite tags the depsgraph
    frame = 20
    bpy.context.scene.frame_set(frame)
    style["grabHighR"].weight = 0.0
    style["depositFloorR"].weight = 1.0
    evaluated = settings.target.evaluated_get(bpy.context.evaluated_depsgraph_get())
    heads = np.array([b.head for b in evaluated.pose.bones])[None] + np.array(settings.target.matrix_world.translation)
    model = store.scene_model(scene)
    deposit = core_synthesis(scene, model, {"style": {"grabHighR": 0.0, "depositFloorR": 1.0}})
    np.testing.assert_allclose(heads, expected_heads(bridge, settings.target, deposit, [frame]), atol=TOLERANCE)
    # Synthesize shows a new Action; live sliders go back to their own one
    assert bpy.ops.motion_tensor.synthesize() == {'FINISHED'}
    assert settings.target.animation_data.action != action
    style["grabHighR"].weight = 0.0
    assert settings.target.animation_data.action == action
    assert sum(1 for a in bpy.data.actions if a.get(registered.operators.names.LIVE_PROPERTY)) == 1
    # a rank change goes through the same path, with the truncated model
    ranks = {r.name: r for r in settings.mode_ranks}
    ranks["dof"].rank = 12
    truncated = core_synthesis(scene, store.scene_model(scene).truncate({"dof": 12}),
                               {"style": {"grabHighR": 0.0, "depositFloorR": 1.0}})
    keyed = bridge.motion_from_action(settings.target)
    assert keyed.n_frames == truncated.n_frames
    np.testing.assert_allclose(np.abs(np.sum(keyed.rotations * truncated.rotations, axis=-1)), 1.0,
                               atol=TOLERANCE)


def test_compare_shows_original_and_reconstruction_with_e_mot(scene, render, registered, store):
    e_mot = registered.motion_tensor.tensor.metrics.e_mot
    settings = scene.motion_tensor
    assert bpy.ops.motion_tensor.compare(clip_index=2, ranks="frame=10 dof=20") == {'FINISHED'}
    clip = settings.clips[2]
    model = store.scene_model(scene)
    cell = {"actor": clip.actor, "style": clip.style, "repetition": int(clip.repetition)}
    expected = e_mot(model.tensor.motion(cell), model.truncate({"frame": 10, "dof": 20}).reconstruct(cell))
    assert settings.compare_e_mot == pytest.approx(expected, rel=1e-5)
    assert settings.compare_e_mot > 0.5
    assert settings.compare_ranks == "frame=10 dof=20 actor=2 style=2 repetition=2"
    original = render.role_object(scene, "original")
    reconstruction = render.role_object(scene, "reconstruction")
    assert reconstruction.location.x - original.location.x == pytest.approx(settings.compare_offset)
    settings.compare_display = 'OVERLAY'
    assert bpy.ops.motion_tensor.compare(clip_index=2) == {'FINISHED'}  # the panel's ranks: full
    assert reconstruction.location.x == original.location.x
    assert reconstruction.children[0].display_type == 'WIRE' and reconstruction.show_in_front
    assert settings.compare_e_mot < 1e-4
    with pytest.raises(RuntimeError, match="rank"):
        bpy.ops.motion_tensor.compare(clip_index=2, ranks="dof=500")


def test_render_comparison_panels(scene, tmp_path):
    assert bpy.ops.motion_tensor.compare(clip_index=0) == {'FINISHED'}
    full = tmp_path / "full.png"
    assert bpy.ops.motion_tensor.render_comparison(filepath=str(full), frames="30", resolution=96) == {'FINISHED'}
    assert bpy.ops.motion_tensor.compare(clip_index=0, ranks="frame=4 dof=6") == {'FINISHED'}
    truncated = tmp_path / "truncated.png"
    assert bpy.ops.motion_tensor.render_comparison(filepath=str(truncated), frames="1 30",
                                                   resolution=96) == {'FINISHED'}
    image = read_png(full)
    assert image.shape == (96, 3 * 96, 3)
    original, reconstruction, synthesis = (figure(p) for p in np.split(image, 3, axis=1))
    assert original.mean() > 0.01 and synthesis.mean() > 0.01  # figures, not blank panels
    assert np.mean(original != reconstruction) < 0.002  # full rank: the same pose
    image = read_png(truncated)
    assert image.shape == (2 * 96, 3 * 96, 3)
    frame_30 = image[:96]  # Blender images are bottom-up: the last row rendered is frame 30
    original, reconstruction, _ = (figure(p) for p in np.split(frame_30, 3, axis=1))
    assert np.mean(original != reconstruction) > 0.01
    first_original = figure(np.split(image[96:], 3, axis=1)[0])
    assert np.mean(first_original != original) > 0.01  # each row shows its own frame
    assert bpy.context.scene.frame_current == 1  # the user's frame is restored


def test_render_comparison_needs_a_comparison(scene, tmp_path):
    before = len(bpy.data.objects), len(bpy.data.scenes)
    with pytest.raises(RuntimeError, match="Compare first"):
        bpy.ops.motion_tensor.render_comparison(filepath=str(tmp_path / "x.png"))
    assert (len(bpy.data.objects), len(bpy.data.scenes)) == before
    assert not (tmp_path / "x.png").exists()


def test_ratings_export_to_csv(scene, tmp_path):
    settings = scene.motion_tensor
    with pytest.raises(RuntimeError, match="Compare a clip first"):
        bpy.ops.motion_tensor.rate_comparison(rating='GOOD')
    assert bpy.ops.motion_tensor.compare(clip_index=1, ranks="dof=8") == {'FINISHED'}
    assert bpy.ops.motion_tensor.rate_comparison(rating='SATISFYING') == {'FINISHED'}
    first = settings.compare_e_mot
    assert bpy.ops.motion_tensor.compare(clip_index=1, ranks="dof=60") == {'FINISHED'}
    assert bpy.ops.motion_tensor.rate_comparison(rating='VERY_GOOD') == {'FINISHED'}
    path = tmp_path / "ratings.csv"
    assert bpy.ops.motion_tensor.export_ratings(filepath=str(path)) == {'FINISHED'}
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["rater", "clip", "ranks", "memory_percent", "e_mot", "original_side",
                             "rating", "seconds_watched"]
    assert [(r["clip"], r["ranks"].split()[1], r["rating"], r["original_side"]) for r in rows] == [
        (settings.clips[1].name, "dof=8", "4", "A"),
        (settings.clips[1].name, "dof=60", "2", "A")]
    assert float(rows[0]["e_mot"]) == pytest.approx(first, rel=1e-5)
    assert float(rows[0]["e_mot"]) > float(rows[1]["e_mot"])


def test_save_and_load_model_files(scene, tmp_path, store):
    path = tmp_path / "model.npz"
    assert bpy.ops.motion_tensor.save_model(filepath=str(path)) == {'FINISHED'}
    digest = scene.motion_tensor.model_hash
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a model")
    n_objects = len(bpy.data.objects)
    with pytest.raises(RuntimeError, match="not a readable .npz"):
        bpy.ops.motion_tensor.load_model(filepath=str(bad))
    assert scene.motion_tensor.model_hash == digest and len(bpy.data.objects) == n_objects
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    assert bpy.ops.motion_tensor.load_model(filepath=str(path)) == {'FINISHED'}
    loaded = store.scene_model(scene)
    assert np.array_equal(loaded.tensor.data, store._models[digest].tensor.data)
    assert scene.motion_tensor.target is not None and len(scene.motion_tensor.weights) == 6
    assert bpy.ops.motion_tensor.synthesize(weights='{"actor": {"bk": 1}}') == {'FINISHED'}
    assert scene.motion_tensor.target.animation_data.action.name.startswith("Synth bk")


def test_sidebar_panels_draw_the_scene_state(scene):
    assert bpy.ops.motion_tensor.compare(clip_index=0, ranks="dof=8") == {'FINISHED'}
    drawn = []
    for name in ("clips", "model", "synthesis", "compare"):
        panel = getattr(bpy.types, f"VIEW3D_PT_motion_tensor_{name}")
        assert panel.bl_category == "Motion Tensor" and panel.bl_region_type == 'UI'
        assert not hasattr(panel, "poll") or panel.poll(bpy.context)
        panel.draw(type("Panel", (), {"layout": RecordingLayout(drawn)})(), bpy.context)
    props = [name for kind, name in drawn if kind == "prop"]
    assert props.count("weight") == 6 and props.count("rank") == 5 and props.count("compare_rank") == 5
    assert {"target", "live", "representation", "layout", "features", "fill"} <= set(props)
    operators = {name for kind, name in drawn if kind == "operator"}
    assert {"motion_tensor.import_clips", "motion_tensor.build_model", "motion_tensor.synthesize",
            "motion_tensor.compare", "motion_tensor.render_comparison", "motion_tensor.rate_comparison",
            "motion_tensor.export_ratings", "motion_tensor.save_model", "motion_tensor.load_model"} <= operators
    assert ("label", "E_total: 0.000°") in drawn
    assert ("prop_search", "reference_clip") in drawn  # the reference clip of the warping
    settings = scene.motion_tensor
    assert ("label", f"Tensor: {settings.tensor_shape}") in drawn
    assert ("label", f"Memory: {settings.memory_percent:.2f} %") in drawn
    for item in settings.mode_ranks:  # every rank shows its maximum
        assert ("label", f"/ {item.maximum}") in drawn
    for item in scene.motion_tensor.clips[:1]:
        row = RecordingLayout(drawn)
        bpy.types.MOTION_TENSOR_UL_clips.draw_item(None, bpy.context, row, None, item, 0, None, "")
    assert [name for kind, name in drawn[-4:] if kind == "prop"] == ["actor", "style", "repetition"]


EXAMPLES = __import__("pathlib").Path(__file__).parent / "examples"


@pytest.fixture
def clip_folder(mocap_dir, tmp_path):
    """One folder holding the 8 test clips, with their actors' ASF files beside them."""
    folder = tmp_path / "clips"
    folder.mkdir()
    for style, files in CLIPS.items():
        for name in files:
            (folder / name).symlink_to(mocap_dir / "hdm05" / "cut_amc" / style / name)
    for actor in ("bd", "bk"):
        (folder / f"HDM_{actor}.asf").symlink_to(mocap_dir / "hdm05" / "cut_amc" / "asf" / f"HDM_{actor}.asf")
    return folder


def test_readme_headless_script_runs(registered, clip_folder, tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    run_headless_script(clip_folder, out, monkeypatch)
    printed = capsys.readouterr().out
    assert "model frame" in printed and "E_mot" in printed
    assert (out / "compare.png").stat().st_size > 1000
    bpy.ops.wm.open_mainfile(filepath=str(out / "motion_model.blend"))
    settings = bpy.context.scene.motion_tensor
    assert len(settings.clips) == 8 and settings.target.animation_data.action.name.startswith("Synth")
    assert bpy.ops.motion_tensor.synthesize(weights='{"actor": {"bd": 1}}') == {'FINISHED'}


def test_readme_core_script_runs(clip_folder, tmp_path):
    import subprocess
    import sys
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, str(EXAMPLES / "core_api.py"), str(clip_folder), str(out)],
                            cwd=EXAMPLES.parents[2], capture_output=True, text=True,
                            env={**__import__("os").environ, "PYTHONPATH": str(EXAMPLES.parents[2])})
    assert result.returncode == 0, result.stderr
    assert "% memory: E_total" in result.stdout
    assert (out / "style_blend.bvh").read_text().startswith("HIERARCHY")
    assert (out / "motion_model.npz").stat().st_size > 10_000


def test_undo_and_redo_keep_model_and_sliders_together(scene, bridge, store, registered):
    bpy.ops.ed.undo_push(message="quaternion model")
    quaternion_hash = scene.motion_tensor.model_hash
    bpy.context.scene.motion_tensor.representation = 'euler'
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    bpy.ops.ed.undo_push(message="euler model")
    euler_hash = bpy.context.scene.motion_tensor.model_hash
    assert euler_hash != quaternion_hash
    # the rebuilt model's bytes replaced the first ones whole: decode them without the cache
    packed = bytes(bpy.context.scene[registered.operators.names.MODEL_PROPERTY])
    assert hashlib.sha1(packed).hexdigest() == euler_hash
    assert store.model_from_bytes(packed).tensor.n_dofs == 62
    for step, expected_hash, expected_dofs in ((bpy.ops.ed.undo, quaternion_hash, 119),
                                               (bpy.ops.ed.redo, euler_hash, 62)):
        assert step() == {'FINISHED'}
        scene = bpy.context.scene  # undo replaces the data: fetch everything again
        settings = scene.motion_tensor
        assert settings.model_hash == expected_hash
        assert hashlib.sha1(bytes(scene[registered.operators.names.MODEL_PROPERTY])).hexdigest() == expected_hash
        model = store.scene_model(scene)
        assert model.tensor.n_dofs == expected_dofs
        assert [r.maximum for r in settings.mode_ranks if r.name == "dof"] == [expected_dofs]
        settings.live = True
        style = {w.label: w for w in settings.weights if w.mode == "style"}
        style["grabHighR"].weight, style["depositFloorR"].weight = 1.0, 0.0
        keyed = bridge.motion_from_action(settings.target)
        expected = core_synthesis(scene, model, {"style": {"grabHighR": 1.0, "depositFloorR": 0.0}})
        assert keyed.n_frames == expected.n_frames
        np.testing.assert_allclose(np.abs(np.sum(keyed.rotations * expected.rotations, axis=-1)), 1.0,
                                   atol=TOLERANCE)
        settings.live = False


def test_model_settings_offer_the_core_choices(registered):
    core = registered.motion_tensor
    importlib = __import__("importlib")
    features = importlib.import_module(core.__name__ + ".physics.features")
    build = importlib.import_module(core.__name__ + ".tensor.build")
    properties = bpy.context.scene.motion_tensor.bl_rna.properties
    assert {i.identifier for i in properties["features"].enum_items} == set(features.FEATURE_PRESETS) | {"auto"}
    assert properties["features"].default == "auto"
    assert {i.identifier for i in properties["representation"].enum_items} == set(build.REPRESENTATIONS)
    assert {i.identifier for i in properties["layout"].enum_items} == set(build.TECHNICAL_MODES)


def test_readme_shows_the_tested_scripts():
    readme = (EXAMPLES.parents[2] / "README.md").read_text(encoding="utf-8")
    for name, first_line in (("headless_blender.py", "import json"), ("core_api.py", "import sys")):
        text = (EXAMPLES / name).read_text(encoding="utf-8")
        body = text[text.index(first_line):]
        assert body in readme, f"README's copy of {name} is out of date"


def test_failed_rebuild_keeps_the_model_and_sliders(scene):
    settings = scene.motion_tensor
    before = (settings.model_hash, settings.tensor_shape, [(w.name, w.weight) for w in settings.weights],
              len(bpy.data.objects), len(bpy.data.actions), settings.target.name)
    settings.clips[1].repetition = settings.clips[0].repetition  # two clips in one grid cell
    with pytest.raises(RuntimeError, match="one motion per cell"):
        bpy.ops.motion_tensor.build_model()
    assert (settings.model_hash, settings.tensor_shape, [(w.name, w.weight) for w in settings.weights],
            len(bpy.data.objects), len(bpy.data.actions), settings.target.name) == before


def _data_counts():
    return {name: len(getattr(bpy.data, name)) for name in
            ("objects", "armatures", "actions", "meshes", "materials", "scenes", "images")}


@pytest.mark.parametrize("operator, arguments, message", [
    ("synthesize", {"weights": '{"actor": {"zz": 1}}'}, "no entries"),
    ("synthesize", {"weights": "{not json"}, "Cannot synthesize"),
    ("compare", {"clip_index": 99}, "out of range"),
    ("compare", {"ranks": "dof=500"}, "rank"),
    ("compare", {"ranks": "dof=many"}, "whole number"),
    ("load_model", {"filepath": "/nonexistent-folder/missing.npz"}, "cannot read"),
    ("save_model", {"filepath": "/nonexistent-folder/model.npz"}, "Cannot save"),
    ("render_comparison", {"filepath": "/nonexistent-folder/x.png"}, "Compare first"),
])
def test_failed_model_operators_cancel_and_leave_the_data_alone(scene, operator, arguments, message):
    settings = scene.motion_tensor
    before = (_data_counts(), settings.model_hash, [(w.name, w.weight) for w in settings.weights],
              settings.target.name, settings.target.animation_data.action.name)
    with pytest.raises(RuntimeError, match=message):
        getattr(bpy.ops.motion_tensor, operator)(**arguments)
    assert (_data_counts(), settings.model_hash, [(w.name, w.weight) for w in settings.weights],
            settings.target.name, settings.target.animation_data.action.name) == before


def test_failed_render_after_a_comparison_leaves_the_data_alone(scene, tmp_path):
    assert bpy.ops.motion_tensor.compare(clip_index=0, ranks="dof=8") == {'FINISHED'}
    before = _data_counts()
    blocker = tmp_path / "file"
    blocker.write_text("a file where the output folder should be")
    with pytest.raises(RuntimeError, match="Cannot render"):
        bpy.ops.motion_tensor.render_comparison(filepath=str(blocker / "x.png"), resolution=64)
    assert _data_counts() == before
