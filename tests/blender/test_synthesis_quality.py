"""What the animator sees in the Synthesis panel (issue 21 §5): the target's quality in one line, and a
warning when a blend is rougher than its clips."""

import importlib
import re

import bpy
import numpy as np
import pytest

from panel_layout import draw_panels


def quality_labels():
    """The Synthesis panel's labels from its quality line on (it is drawn last)."""
    labels = [text for kind, text in draw_panels(("synthesis",)) if kind == "label"]
    first = [k for k, text in enumerate(labels) if text.startswith("Max pop ")]
    return labels[first[0]:] if first else []


def test_the_panel_shows_the_targets_quality_in_the_scenes_units(scene, registered, bridge):
    settings = scene.motion_tensor
    assert bpy.ops.motion_tensor.synthesize(weights='{"style": [0.5, 0.5]}') == {'FINISHED'}
    keyed = bridge.motion_from_action(settings.target)  # the motion the target shows, read back
    quality = importlib.import_module(registered.__name__ + ".motion_tensor").motion_quality(keyed)
    # the keys are float32: the figures of the motion read back agree to their precision
    assert settings.quality_frames == keyed.n_frames
    assert settings.quality_max_pop == pytest.approx(quality.max_pop, abs=1e-3)
    assert settings.quality_toe_speed == pytest.approx(quality.toe_speed_low, abs=1e-4)
    assert settings.quality_lowest_toe == pytest.approx(quality.min_toe_height, abs=1e-5)
    assert scene.unit_settings.system == 'METRIC' and scene.unit_settings.scale_length == 1.0
    line, = quality_labels()
    assert line == (f"Max pop {settings.quality_max_pop:.1f}°/frame, toe speed near floor "
                    f"{settings.quality_toe_speed:.2f} m/s, lowest toe {100 * settings.quality_lowest_toe:.1f} cm")
    assert re.fullmatch(r"Max pop \d+\.\d°/frame, toe speed near floor \d\.\d\d m/s, lowest toe -?\d+\.\d cm",
                        line)
    scene.unit_settings.system = 'IMPERIAL'  # the same figures in the scene's units
    imperial, = quality_labels()
    assert imperial.startswith(line.split(",")[0]) and "cm" not in imperial and " m/s" not in imperial
    assert '"/s' in imperial or "'/s" in imperial or "thou/s" in imperial


def test_a_blend_rougher_than_its_clips_is_warned_about_and_a_clip_is_not(scene):
    settings = scene.motion_tensor
    assert all(item.rank == item.maximum for item in settings.mode_ranks)  # Build's full ranks
    clip = '{"actor": {"bk": 1}, "style": {"depositFloorR": 1}, "repetition": {"1": 1}}'
    assert bpy.ops.motion_tensor.synthesize(weights=clip) == {'FINISHED'}
    # the roughest clip (bk's repaired take 7: its foot turns 37°/frame at 30 fps) is no rougher than itself
    assert settings.quality_max_pop == settings.clips_max_pop > 30.0
    assert len(quality_labels()) == 1
    means = '"actor": [0.5, 0.5], "repetition": [0.5, 0.5]'
    for style in ('{"grabHighR": 1}', '[0.5, 0.5]'):  # the blends within the clips are as smooth as they
        assert bpy.ops.motion_tensor.synthesize(weights=f'{{{means}, "style": {style}}}') == {'FINISHED'}
        assert len(quality_labels()) == 1, style
    # extrapolated beyond the clips, the blend turns joints faster than any of them
    assert bpy.ops.motion_tensor.synthesize(
        weights=f'{{{means}, "style": {{"grabHighR": 1.5, "depositFloorR": -0.5}}}}') == {'FINISHED'}
    line, warning, *figures = quality_labels()
    assert settings.quality_max_pop > 1.2 * settings.clips_max_pop and warning == "Rougher than its clips:"
    assert figures[:2] == [f"max pop {settings.quality_max_pop:.1f}°/frame (clips ≤ {settings.clips_max_pop:.1f})",
                           f"p99 pop {settings.quality_p99_pop:.1f}°/frame (clips ≤ {settings.clips_p99_pop:.1f})"]


def test_the_live_slider_keeps_the_quality_line_current(scene):
    settings = scene.motion_tensor
    settings.live = True
    style = {w.label: w for w in settings.weights if w.mode == "style"}
    style["grabHighR"].weight, style["depositFloorR"].weight = 1.5, -0.5
    assert settings.quality_max_pop > 1.2 * settings.clips_max_pop
    assert quality_labels()[1] == "Rougher than its clips:"
    style["grabHighR"].weight, style["depositFloorR"].weight = 0.5, 0.5
    assert len(quality_labels()) == 1


def test_a_bvh_rig_without_toe_or_hinge_joints_says_n_a(registered, mocap_dir):
    """Issue 21: bvh-toolbox's walk ends its legs at the feet (no toe joints, no 1-DOF joints) and its
    lowest foot point stays 6 cm above the floor: no toe speed near floor to show."""
    bpy.ops.wm.read_homefile(use_empty=True)
    assert bpy.ops.motion_tensor.import_clips(
        filepath=str(mocap_dir / "bvh_fixtures" / "bvh-toolbox" / "walk01.bvh")) == {'FINISHED'}
    settings = bpy.context.scene.motion_tensor
    clip, = settings.clips
    clip.actor, clip.style, clip.repetition = "walker", "walk", "1"
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    assert np.isnan(settings.quality_toe_speed)
    line, = quality_labels()
    assert re.fullmatch(r"Max pop \d+\.\d°/frame, toe speed near floor n/a, lowest toe \d+\.\d cm", line)


def test_the_clips_figures_are_kept_with_the_file_and_measured_again_for_another_timing(scene, ops,
                                                                                        monkeypatch):
    settings = scene.motion_tensor
    kept = settings.clips_quality_of
    assert kept.startswith(settings.model_hash)  # measured by Build, saved with the file
    synthesized = []
    at_scene_rate = ops.synthesis_at_scene_rate
    monkeypatch.setattr(ops, "synthesis_at_scene_rate", lambda *args: synthesized.append(args) or at_scene_rate(*args))
    assert bpy.ops.motion_tensor.synthesize() == {'FINISHED'}
    assert len(synthesized) == 1 and settings.clips_quality_of == kept  # the target only: no clip again
    settings.blend_timing = False
    assert bpy.ops.motion_tensor.synthesize() == {'FINISHED'}
    assert len(synthesized) == 2 + 8 and settings.clips_quality_of.endswith("timing False")
