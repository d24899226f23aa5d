"""Analyse Clip, Transfer Style, Blend Timing and Show Confidence in Blender (issue 16, Blender)."""

import re

import bpy
import numpy as np
import pytest


def _activate(scene, name):
    clips = scene.motion_tensor.clips
    scene.motion_tensor.active_clip_index = [c.name for c in clips].index(name)
    return clips[scene.motion_tensor.active_clip_index]


def _set_sliders(scene, weights):
    for item in scene.motion_tensor.weights:
        if item.mode in weights:
            item["weight"] = weights[item.mode].get(item.label, 0.0)


def test_analyse_clip_shows_the_clips_weights_and_labels(scene):
    from panel_layout import draw_panels
    clip = _activate(scene, scene.motion_tensor.clips[2].name)
    assert bpy.ops.motion_tensor.analyse_clip() == {'FINISHED'}
    settings = scene.motion_tensor
    assert settings.analysis_clip == clip.name
    for mode in ("actor", "style", "repetition"):
        entries = {i.label: i.weight for i in settings.analysis if i.mode == mode}
        assert sum(entries.values()) == pytest.approx(1.0)
        assert entries[getattr(clip, mode)] == pytest.approx(1.0, abs=1e-6)   # a clip of the model
    # no made-up percentages: how often the model's own left-out takes with as close a call were right,
    # and a new clip is a new take, so its repetition is not one of the model's
    lines = settings.analysis_labels.split("; ")
    assert lines[2] == "repetition: not in the model (a new clip is a new take)" and "%" not in settings.analysis_labels
    for line, mode in zip(lines, ("actor", "style")):
        assert re.fullmatch(rf"{mode} {getattr(clip, mode)} \((\d+) of (\d+) left-out takes this close were right\)",
                            line), line
    drawn = draw_panels(("analysis",))
    assert ("operator", "motion_tensor.transfer_style") in drawn and ("prop", "weight") in drawn
    assert all(("label", line) in drawn for line in lines)


def test_analyse_without_an_active_clip_is_refused_and_changes_nothing(scene):
    scene.motion_tensor.active_clip_index = len(scene.motion_tensor.clips) + 3
    with pytest.raises(RuntimeError, match="Cannot analyse the clip: no active clip"):
        bpy.ops.motion_tensor.analyse_clip()
    assert len(scene.motion_tensor.analysis) == 0 and not scene.motion_tensor.analysis_clip


def test_transfer_style_writes_a_new_action_with_the_clips_timing_at_the_scenes_rate(scene, bridge, scene_change):
    clip = next(c for c in scene.motion_tensor.clips if c.style == "grabHighR")
    _activate(scene, clip.name)
    _set_sliders(scene, {"style": {"depositFloorR": 1.0}})
    n_actions = len(bpy.data.actions)
    assert bpy.ops.motion_tensor.transfer_style() == {'FINISHED'}
    assert len(bpy.data.actions) == n_actions + 1
    action = clip.armature.animation_data.action
    assert action != clip.action and "depositFloorR" in action.name
    moved = bridge.motion_from_action(clip.armature, action)
    # the clip's own length, keyed at the scene's rate (the clip's Action keeps its capture rate)
    original = bridge.motion_from_action(clip.armature, clip.action)
    assert moved.fps == scene_change.scene_rate(scene) != original.fps == clip.fps
    seconds = (original.n_frames - 1) / original.fps
    assert abs((moved.n_frames - 1) / moved.fps - seconds) <= 1 / moved.fps
    with pytest.raises(RuntimeError, match="Cannot transfer the style: modes"):
        bpy.ops.motion_tensor.transfer_style(modes="mood")


def test_blend_timing_lasts_the_weighted_mean_and_can_be_switched_off(scene, store, bridge):
    settings = scene.motion_tensor
    settings.blend_timing = True
    weights = {"style": {"grabHighR": 0.5, "depositFloorR": 0.5}}
    assert bpy.ops.motion_tensor.synthesize(weights='{"style": [0.5, 0.5]}') == {'FINISHED'}
    model = store.working_model(scene)
    rows = model.weight_rows(weights)
    cell_weights = np.einsum("i,j,k->ijk", *rows)
    expected = float((cell_weights * model.tensor.warp_times[-1]).sum() / cell_weights.sum())
    keyed = bridge.motion_from_action(settings.target)
    assert abs((keyed.n_frames - 1) / keyed.fps - expected) <= 0.1 * expected
    settings.blend_timing = False
    assert bpy.ops.motion_tensor.synthesize() == {'FINISHED'}
    assert bridge.motion_from_action(settings.target).n_frames == model.tensor.n_frames


@pytest.mark.parametrize("blend_timing", [False, True])
def test_show_confidence_keys_the_estimated_error_on_the_target(scene, bridge, blend_timing):
    settings = scene.motion_tensor
    settings.blend_timing = blend_timing
    assert bpy.ops.motion_tensor.synthesize(weights='{"actor": [1.5, -0.5]}') == {'FINISHED'}
    assert bpy.ops.motion_tensor.show_confidence() == {'FINISHED'}
    action = settings.target.animation_data.action
    channels, _ = bridge.action_channels(action)
    curve = channels.fcurves.find('["motion_tensor_confidence"]')
    keyed = bridge.motion_from_action(settings.target)
    assert curve is not None and len(curve.keyframe_points) == keyed.n_frames
    values = np.array([p.co[1] for p in curve.keyframe_points])
    assert np.all(values > 0) and np.all(values < 180)
    assert bpy.ops.motion_tensor.show_confidence() == {'FINISHED'}   # replaces its curve
    assert sum(fc.data_path == '["motion_tensor_confidence"]' for fc in channels.fcurves) == 1


def _estimated_error_curve(bridge, target):
    channels, _ = bridge.action_channels(target.animation_data.action)
    return channels.fcurves.find('["motion_tensor_confidence"]')


@pytest.mark.parametrize("blend_timing", [True, False])
def test_live_sliders_rewrite_the_estimated_error_in_place(scene, store, bridge, registered, blend_timing):
    from panel_layout import draw_panels
    confidence = registered.motion_tensor.analysis.confidence
    settings = scene.motion_tensor
    settings.blend_timing = blend_timing
    settings.live = True
    target = settings.target
    action = target.animation_data.action
    curve = _estimated_error_curve(bridge, target)
    first_bone_curve = bridge.action_channels(action)[0].fcurves[0]
    computed = len(store._leave_one_out)
    actor = {w.label: w for w in settings.weights if w.mode == "actor"}
    names = sorted(actor)
    means = []
    for first in (1.0, 0.5, 1.5):   # one-hot, inside the hull, extrapolating
        for name in names:
            actor[name].weight = {names[0]: first, names[1]: 1.0 - first}.get(name, 0.0)
        assert target.animation_data.action == action
        assert _estimated_error_curve(bridge, target) == curve   # the same F-curve, its keys rewritten
        assert bridge.action_channels(action)[0].fcurves[0] == first_bone_curve   # the bones' fast path kept
        model = store.working_model(scene)
        weights = {"actor": {registered.operators.weights.label_value(model, "actor", n): w.weight
                             for n, w in actor.items()}}
        expected_motion = model.synthesize(weights, skeleton=model.tensor.reference_skeleton,
                                           timing=blend_timing)
        timing = expected_motion.metadata.get("timing")
        expected = confidence(model, weights, store.leave_one_out_errors(scene, model),
                              frame_positions=timing.frame_positions if timing else None)
        keyed = np.array([p.co for p in curve.keyframe_points])
        np.testing.assert_array_equal(keyed[:, 0], 1 + np.arange(expected_motion.n_frames))
        np.testing.assert_allclose(keyed[:, 1], expected, rtol=1e-6)   # float32 keys
        assert {p.interpolation for p in curve.keyframe_points} == {'LINEAR'}
        assert settings.reliability_frames == expected_motion.n_frames and not settings.reliability_note
        assert settings.reliability_mean == pytest.approx(expected.mean(), rel=1e-6)
        assert settings.reliability_max == pytest.approx(expected.max(), rel=1e-6)
        means.append(settings.reliability_mean)
        drawn = draw_panels(("synthesis",))
        assert ("label", f"Estimated error: {expected.mean():.1f}° mean, {expected.max():.1f}° max per frame") \
            in drawn
        assert any(kind == "label" and "Actor weights extrapolate" in text for kind, text in drawn) \
            == (first > 1.0)
    assert means[2] > max(means[:2])   # extrapolation grows the estimate
    assert len(store._leave_one_out) == computed   # computed before the sliders moved, not per move


def test_leave_one_out_errors_are_computed_on_opening_and_on_a_live_rank_change(scene, store, built_blend):
    store._leave_one_out.clear()
    bpy.ops.wm.open_mainfile(filepath=str(built_blend))
    settings = bpy.context.scene.motion_tensor

    def key():
        model = store.working_model(bpy.context.scene)
        return settings.model_hash, tuple(sorted(model.ranks.items()))

    assert list(store._leave_one_out) == [key()]
    settings.live = True
    next(r for r in settings.mode_ranks if r.name == "frame").rank = 10
    assert list(store._leave_one_out)[-1] == key() and len(store._leave_one_out) == 2
    assert settings.reliability_frames and not settings.reliability_note


def test_a_model_without_an_estimate_says_why_and_keys_no_curve(scene, registered, bridge, monkeypatch):
    from panel_layout import draw_panels
    errors = registered.motion_tensor.errors
    settings = scene.motion_tensor
    settings.live = True
    live = settings.target.animation_data.action
    assert _estimated_error_curve(bridge, settings.target) is not None

    def no_estimate(scene_, model):
        raise errors.MotionTensorError("leave-one-out needs a natural mode with several entries")

    monkeypatch.setattr(registered.operators.work.synthesis, "leave_one_out_errors", no_estimate)
    next(w for w in settings.weights if w.mode == "style").weight = 0.8
    assert settings.target.animation_data.action == live
    assert _estimated_error_curve(bridge, settings.target) is None   # the last weights' curve is gone
    assert settings.reliability_frames == 0 and "several entries" in settings.reliability_note
    assert ("label", f"No estimated error: {settings.reliability_note}") in draw_panels(("synthesis",))


def test_the_readmes_blender_analysis_example_runs(scene, bridge):
    from pathlib import Path
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    section = readme.split("### Analyse a clip, transfer its style", 1)[1]
    example = section.split("In Blender the Analysis panel", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    n_actions = len(bpy.data.actions)
    exec(compile(example, "README.md", "exec"), {})
    settings = scene.motion_tensor
    assert settings.analysis_clip == settings.clips[0].name and len(bpy.data.actions) >= n_actions + 2
    channels, _ = bridge.action_channels(settings.target.animation_data.action)
    assert channels.fcurves.find('["motion_tensor_confidence"]') is not None


def test_add_to_model_folds_a_new_take_in_without_a_rebuild(scene, store, mocap_dir):
    from model_clips import import_clips
    import_clips(mocap_dir, {"grabHighR": ["HDM_bd_grabHighR_003_120.amc"]})
    clip = _activate(scene, next(c.name for c in scene.motion_tensor.clips if c.repetition == "3"))
    before = store.scene_model(scene)
    assert bpy.ops.motion_tensor.add_to_model() == {'FINISHED'}
    after = store.scene_model(scene)
    assert after.tensor.labels["repetition"] == [1, 2, 3]
    assert after.tensor.observed.sum() == before.tensor.observed.sum() + 1
    assert after.tensor.names[after.tensor.cell_index({"actor": "bd", "style": "grabHighR", "repetition": 3})] \
        == clip.name
    assert {w.label for w in scene.motion_tensor.weights if w.mode == "repetition"} == {"1", "2", "3"}
    with pytest.raises(RuntimeError, match="Cannot add the clip to the model: add: cell .* already holds"):
        bpy.ops.motion_tensor.add_to_model()
