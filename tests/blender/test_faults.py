"""Faults and bad input in Blender (issue 12 §4): damaged packed models, undo/redo with live sliders,
files that cannot be written."""

import errno
import os

import bpy
import numpy as np
import pytest

from panel_layout import draw_panels

TOLERANCE = 1e-4


def agreement(store, bridge, scene):
    """Largest rotation error between the live Action and the model at the sliders and ranks shown,
    synthesized as the live sliders ask for it (``operators.work.synthesis.keyed_synthesis``: the target's
    skeleton, the scene's Blend Timing)."""
    settings = scene.motion_tensor
    model = store.working_model(scene)
    weights = {}
    for item in settings.weights:
        label = next(value for value in model.tensor.labels[item.mode] if str(value) == item.label)
        weights.setdefault(item.mode, {})[label] = item.weight
    timing = settings.blend_timing and model.tensor.warp_times is not None
    expected = model.synthesize(weights, skeleton=model.tensor.reference_skeleton, timing=timing)
    keyed = bridge.motion_from_action(settings.target)
    assert keyed.n_frames == expected.n_frames
    return float(np.max(1.0 - np.abs(np.sum(keyed.rotations * expected.rotations, axis=-1))))


# --- a .blend whose packed model bytes are damaged --------------------------------------------

@pytest.fixture
def damaged_blend(scene, store, tmp_path):
    data = bytes(scene[store.MODEL_PROPERTY])
    store.set_model_bytes(scene, data[: len(data) // 2])  # truncated, the hash still the old one
    path = tmp_path / "damaged.blend"
    assert bpy.ops.wm.save_as_mainfile(filepath=str(path)) == {'FINISHED'}
    store._models.clear()
    store._working.clear()
    store._unreadable.clear()
    bpy.ops.wm.open_mainfile(filepath=str(path))
    return bpy.context.scene


def test_a_damaged_packed_model_is_named_in_the_panel(damaged_blend, store):
    drawn = draw_panels()
    assert ("label", "The model packed in this file cannot be read: build it again") in drawn
    assert not {"weight", "rank", "compare_rank"} & {name for kind, name in drawn if kind == "prop"}
    assert "not a readable" in store.unreadable_reason(damaged_blend)


@pytest.mark.parametrize("operator, arguments", [
    ("synthesize", {}), ("compare", {"clip_index": 0}), ("save_model", {"filepath": "/tmp/never.npz"})])
def test_operators_report_a_damaged_packed_model(damaged_blend, operator, arguments):
    assert getattr(bpy.ops.motion_tensor, operator).poll()
    with pytest.raises(RuntimeError, match="cannot be read.*build the model again") as refused:
        getattr(bpy.ops.motion_tensor, operator)(**arguments)
    assert "Traceback" not in str(refused.value)
    assert not os.path.exists("/tmp/never.npz")


def test_live_sliders_on_a_damaged_model_change_nothing_and_build_repairs_it(damaged_blend, store, bridge,
                                                                             capsys):
    settings = damaged_blend.motion_tensor
    action = settings.target.animation_data.action
    settings.live = True
    settings.weights[0].weight = 0.9
    assert "cannot be read" in capsys.readouterr().out  # printed: a property update cannot report
    assert settings.target.animation_data.action == action
    assert bpy.ops.motion_tensor.build_model() == {'FINISHED'}
    assert not store.unreadable_reason(damaged_blend)
    assert agreement(store, bridge, damaged_blend) < TOLERANCE


# --- undo and redo while live sliders are on --------------------------------------------------

def test_fifty_undo_redo_steps_keep_model_sliders_and_action_together(scene, store, bridge, registered):
    settings = scene.motion_tensor
    settings.live = True
    bpy.ops.ed.undo_push(message="live on")
    states = []
    for step in range(10):
        settings = bpy.context.scene.motion_tensor
        if step % 3 == 2:
            ranks = {r.name: r for r in settings.mode_ranks}
            ranks["dof"].rank = 20 + step
        else:
            style = {w.label: w for w in settings.weights if w.mode == "style"}
            style["grabHighR"].weight = step / 9
            style["depositFloorR"].weight = 1.0 - step / 9
        bpy.ops.ed.undo_push(message=f"step {step}")
        states.append([w.weight for w in settings.weights] + [r.rank for r in settings.mode_ranks])
    position = len(states) - 1
    # 50 steps back and forth: 4 undos, 4 redos, ..., turned round at the first and last state
    moves = [(-1 if (k // 4) % 2 == 0 else 1) for k in range(50)]
    for move in moves:
        if not 0 <= position + move < len(states):
            move = -move
        assert (bpy.ops.ed.undo if move < 0 else bpy.ops.ed.redo)() == {'FINISHED'}
        position += move
        scene = bpy.context.scene  # undo replaces the data: fetch everything again
        settings = scene.motion_tensor
        shown = [w.weight for w in settings.weights] + [r.rank for r in settings.mode_ranks]
        assert shown == pytest.approx(states[position])
        assert settings.live and registered.operators.packed_model.has_model(scene)
        assert agreement(store, bridge, scene) < TOLERANCE


# --- files that cannot be written ------------------------------------------------------------

def leftovers(folder):
    return sorted(p.name for p in folder.rglob("*") if p.name.endswith(".tmp"))


def no_space(_descriptor):
    raise OSError(errno.ENOSPC, "No space left on device")


@pytest.fixture
def rated_scene(scene):
    assert bpy.ops.motion_tensor.compare(clip_index=0, ranks="dof=8") == {'FINISHED'}
    assert bpy.ops.motion_tensor.rate_comparison(rating='GOOD') == {'FINISHED'}
    armature = scene.motion_tensor.clips[0].armature
    bpy.context.view_layer.objects.active = armature
    armature.animation_data.action = scene.motion_tensor.clips[0].action
    return scene


WRITERS = [("save_model", ".npz"), ("export_bvh", ".bvh"), ("export_ratings", ".csv")]


@pytest.mark.parametrize("operator, suffix", WRITERS)
def test_a_missing_folder_or_a_file_for_a_folder_is_one_clear_report(rated_scene, tmp_path, operator,
                                                                      suffix):
    blocker = tmp_path / "notes.txt"
    blocker.write_text("a file, not a folder")
    for target, reason in ((tmp_path / "missing" / f"out{suffix}", "does not exist"),
                           (blocker / f"out{suffix}", "is a file, not a folder")):
        with pytest.raises(RuntimeError) as refused:
            getattr(bpy.ops.motion_tensor, operator)(filepath=str(target))
        message = str(refused.value)
        assert str(target) in message and reason in message and "Errno" not in message, message
        assert message.count("\n") <= 1 and "Traceback" not in message
    assert leftovers(tmp_path) == [] and blocker.read_text() == "a file, not a folder"


@pytest.mark.parametrize("operator, suffix", WRITERS)
def test_a_device_failing_mid_write_leaves_the_old_file(rated_scene, tmp_path, operator, suffix,
                                                        monkeypatch):
    target = tmp_path / f"existing{suffix}"
    target.write_bytes(b"the previous contents")
    monkeypatch.setattr(os, "fsync", no_space)
    with pytest.raises(RuntimeError, match=f"{target}.*No space left on device") as refused:
        getattr(bpy.ops.motion_tensor, operator)(filepath=str(target))
    assert ".tmp" not in str(refused.value)
    assert target.read_bytes() == b"the previous contents"
    assert leftovers(tmp_path) == []


def test_packing_and_unpacking_the_model_needs_no_temporary_file(scene, store, monkeypatch):
    import tempfile

    def no_temporary_files(*args, **kwargs):
        raise AssertionError("a temporary file was made")

    for name in ("mkstemp", "mkdtemp", "NamedTemporaryFile", "TemporaryDirectory"):
        monkeypatch.setattr(tempfile, name, no_temporary_files)
    data = store.packed_bytes(scene)
    model = store.model_from_bytes(data)
    assert store.model_to_bytes(model) == data
