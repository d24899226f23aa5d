"""Synthesis and live sliders as a new user meets them (issue 17 #5-#8)."""


import bpy
import numpy as np
import pytest

TOLERANCE = 1e-4


def style_weights(scene):
    return {w.label: w.weight for w in scene.motion_tensor.weights if w.mode == "style"}


def test_weights_as_a_list_per_mode_in_slider_order(scene):
    order = [w.label for w in scene.motion_tensor.weights if w.mode == "style"]
    assert bpy.ops.motion_tensor.synthesize(weights='{"style": [0.25, 0.75]}') == {'FINISHED'}
    assert style_weights(scene) == pytest.approx(dict(zip(order, (0.25, 0.75))))


@pytest.mark.parametrize("weights, message", [
    ('{"style": 1}', r"weights for style: expected \{label: weight\} or a list of 2 weights"),
    ('{"style": [1, 2, 3]}', r"a list of 2 weights \(depositFloorR, grabHighR\), got \[1, 2, 3\]"),
    ('{"style": {"grabHighR": "lots"}}', r"style grabHighR must be a finite number, got \"lots\""),
    ('[0.5, 0.5]', r"expected a JSON object of modes"),
    ("{not json", r"weights are not valid JSON \(Expecting property name"),
    ("", None),
])
def test_bad_weights_are_reported_in_the_weights_terms(scene, weights, message):
    before = style_weights(scene)
    if message is None:
        assert bpy.ops.motion_tensor.synthesize(weights=weights) == {'FINISHED'}
        return
    with pytest.raises(RuntimeError, match=message) as refused:
        bpy.ops.motion_tensor.synthesize(weights=weights)
    assert "Traceback" not in str(refused.value)
    assert style_weights(scene) == before


def test_a_mode_with_all_weights_zero_is_refused_and_live_keeps_the_last_motion(scene, bridge, capsys):
    from panel_layout import draw_panels
    settings = scene.motion_tensor
    with pytest.raises(RuntimeError, match=r"all style weights are 0, which gives no motion"):
        bpy.ops.motion_tensor.synthesize(weights='{"style": [0, 0]}')
    settings.live = True
    style = [w for w in settings.weights if w.mode == "style"]
    style[0].weight = 0.0
    keyed = bridge.motion_from_action(settings.target).rotations  # style 1 at 0.5
    style[1].weight = 0.0
    assert "all style weights are 0" in capsys.readouterr().out
    np.testing.assert_array_equal(bridge.motion_from_action(settings.target).rotations, keyed)
    assert not np.allclose(keyed, [1.0, 0.0, 0.0, 0.0])  # not the rest pose
    assert ("label", "All style weights are 0: no motion to show; the target keeps its last one") in draw_panels()


def test_a_rebuild_with_live_on_refreshes_the_live_action_and_keeps_the_sliders(scene, store, bridge):
    settings = scene.motion_tensor
    settings.live = True
    live = settings.target.animation_data.action
    style = {w.label: w for w in settings.weights if w.mode == "style"}
    style["grabHighR"].weight, style["depositFloorR"].weight = 1.0, 0.0
    settings.n_frames = 40
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    assert style_weights(scene) == pytest.approx({"grabHighR": 1.0, "depositFloorR": 0.0})
    assert settings.target.animation_data.action == live
    keyed = bridge.motion_from_action(settings.target)
    model = store.scene_model(scene)
    assert model.tensor.n_frames == 40
    # as the live sliders ask for it (operators.work.synthesis.keyed_synthesis): the scene's Blend Timing
    timing = settings.blend_timing and model.tensor.warp_times is not None
    expected = model.synthesize({"style": {"grabHighR": 1.0, "depositFloorR": 0.0}},
                                skeleton=model.tensor.reference_skeleton, timing=timing)
    assert keyed.n_frames == expected.n_frames
    np.testing.assert_allclose(np.abs(np.sum(keyed.rotations * expected.rotations, axis=-1)), 1.0,
                               atol=TOLERANCE)


def test_live_sliders_with_blend_timing_change_the_length_and_keep_the_curves(scene, store, bridge):
    settings = scene.motion_tensor
    assert settings.blend_timing  # the default
    settings.live = True
    action = settings.target.animation_data.action
    style = {w.label: w for w in settings.weights if w.mode == "style"}
    channels, _ = bridge.action_channels(action)
    hidden = channels.fcurves[5]
    hidden.hide = True  # the user's own setting on a curve, e.g. hidden in the Graph Editor
    lengths = set()
    for grab in (1.0, 0.0, 0.5):
        style["grabHighR"].weight, style["depositFloorR"].weight = grab, 1.0 - grab
        assert settings.target.animation_data.action == action
        keyed = bridge.motion_from_action(settings.target)
        model = store.scene_model(scene)
        # as the live sliders ask for it (operators.work.synthesis.keyed_synthesis)
        expected = model.synthesize({"style": {"grabHighR": grab, "depositFloorR": 1.0 - grab}},
                                    skeleton=model.tensor.reference_skeleton, timing=True)
        assert keyed.n_frames == expected.n_frames
        assert (action.frame_start, action.frame_end) == (1, expected.n_frames)
        np.testing.assert_allclose(np.abs(np.sum(keyed.rotations * expected.rotations, axis=-1)), 1.0,
                                   atol=TOLERANCE)
        channels, _ = bridge.action_channels(action)
        assert {len(fc.keyframe_points) for fc in channels.fcurves} == {expected.n_frames}
        assert {k.interpolation for fc in channels.fcurves for k in fc.keyframe_points} == {'LINEAR'}
        lengths.add(expected.n_frames)
    assert len(lengths) == 3  # the styles last differently: every move changed the key count
    assert [fc.hide for fc in channels.fcurves].count(True) == 1 and channels.fcurves[5].hide  # same curves


def test_rebuilding_reuses_the_action_it_showed(scene):
    settings = scene.motion_tensor
    n_actions = len(bpy.data.actions)
    shown = settings.target.animation_data.action
    for n_frames in (30, 50, 0):
        settings.n_frames = n_frames
        assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    assert len(bpy.data.actions) == n_actions
    assert settings.target.animation_data.action == shown and shown.name.startswith("Synth")


def test_synthesize_after_build_rewrites_builds_action_instead_of_a_dot_001(scene):
    settings = scene.motion_tensor
    built = settings.target.animation_data.action
    names = sorted(a.name for a in bpy.data.actions)
    assert bpy.ops.motion_tensor.synthesize() == {'FINISHED'}  # the sliders as Build left them: the mean
    assert sorted(a.name for a in bpy.data.actions) == names and settings.target.animation_data.action == built
    assert not any(a.name.endswith(".001") for a in bpy.data.actions)
    labels = [item.label for item in settings.weights if item.mode == "style"]
    assert bpy.ops.motion_tensor.synthesize(weights=f'{{"style": {{"{labels[0]}": 1}}}}') == {'FINISHED'}
    other = settings.target.animation_data.action
    assert other != built and len(bpy.data.actions) == len(names) + 1  # other weights: an Action of their own
    assert bpy.ops.motion_tensor.synthesize(weights=f'{{"style": {{"{labels[0]}": 1}}}}') == {'FINISHED'}
    assert settings.target.animation_data.action == other and len(bpy.data.actions) == len(names) + 1


def test_opening_a_blend_decodes_its_model_before_the_first_slider_moves(scene, store, built_blend):
    store._models.clear()
    store._working.clear()
    bpy.ops.wm.open_mainfile(filepath=str(built_blend))
    assert store.decode_on_load in bpy.app.handlers.load_post
    assert list(store._models) == [bpy.context.scene.motion_tensor.model_hash]


def test_a_rebuild_after_all_zero_sliders_starts_that_mode_from_the_mean(scene):
    for item in scene.motion_tensor.weights:
        if item.mode == "style":
            item["weight"] = 0.0
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    assert style_weights(scene) == pytest.approx({"grabHighR": 0.5, "depositFloorR": 0.5})
