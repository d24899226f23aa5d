"""Projection, classification, style transfer and timing blends (issue 16 §1-§3)."""

import copy
import io

import numpy as np
import pytest

from motion_tensor import load_many
from motion_tensor.preprocess import resample
from motion_tensor.analysis import (add, classification_checks, classify, confidence, leave_one_out_errors,
                                    prepare_clip, project, projected_weights, transfer)
from motion_tensor.errors import MotionTensorError
from motion_tensor.rotations import quat_angle
from motion_tensor.synthetic import synthetic_motions
from motion_tensor.tensor import MotionModel, Preparation, build_tensor, e_mot, load_model
from motion_tensor.tensor.timing import TIMING_STRETCH, blended_timing, retime, source_frames
from motion_tensor.tensor.metrics import per_frame_error
from tolerances import EPS, angle_tolerance, full_rank_tolerance

CLASSES = ("grabHighR", "depositFloorR")


# -- synthetic (no data needed) ------------------------------------------------------


@pytest.fixture(scope="module")
def synthetic_model():
    return MotionModel(build_tensor(synthetic_motions(n_actors=3, n_styles=2, n_repetitions=2),
                                    align=None))


@pytest.mark.parametrize("method", ["joint", "alternating"])
def test_a_recorded_cell_projects_onto_its_labels(synthetic_model, method):
    tensor = synthetic_model.tensor
    for cell in tensor.cells():
        labels = tensor.cell_labels(cell)
        weights = project(synthetic_model, tensor.motion(cell), method=method)
        for mode, label in labels.items():
            assert weights[mode][label] == pytest.approx(1.0, abs=1e-6)
            assert sum(weights[mode].values()) == pytest.approx(1.0, abs=1e-12)
        assert dict(classify(synthetic_model, tensor.motion(cell))) == labels


def test_projection_of_a_blend_recovers_its_weights(synthetic_model):
    blend = {"actor": [0.2, 0.5, 0.3], "style": [0.7, 0.3], "repetition": [1.0, 0.0]}
    data = synthetic_model.synthesize_data(blend)
    rows = projected_weights(synthetic_model, data, "alternating")
    for row, mode in zip(rows, synthetic_model.tensor.natural_modes):
        np.testing.assert_allclose(row, blend[mode], atol=1e-6)


def test_bad_arguments_name_what_was_expected(synthetic_model):
    clip = synthetic_model.tensor.motion((0, 0, 0))
    with pytest.raises(MotionTensorError, match="projection method"):
        project(synthetic_model, clip, method="nearest")
    with pytest.raises(MotionTensorError, match="classify by"):
        classify(synthetic_model, clip, by="votes")
    with pytest.raises(MotionTensorError, match="natural modes"):
        transfer(synthetic_model, clip, {"mood": {"happy": 1.0}})
    with pytest.raises(MotionTensorError, match=r"\(60, 119\)"):
        projected_weights(synthetic_model, np.zeros((3, 119)))


def test_retime_plays_frames_at_their_times():
    clip = synthetic_motions(n_actors=1, n_styles=1, n_repetitions=1)[0]
    slow = retime(clip, 2.0 * np.arange(clip.n_frames) / clip.fps)
    assert slow.n_frames == 2 * (clip.n_frames - 1) + 1 and slow.fps == clip.fps
    np.testing.assert_allclose(slow.root_translation[::2], clip.root_translation, atol=1e-12)
    with pytest.raises(MotionTensorError, match="non-decreasing"):
        retime(clip, -np.arange(clip.n_frames, dtype=float))


def test_a_resampled_motion_knows_which_source_frames_it_plays():
    """At another rate a motion's frames play fractional source frames; a retimed motion's are composed."""
    clip = synthetic_motions(n_actors=1, n_styles=1, n_repetitions=1)[0]
    at_24 = resample(clip, fps=24)
    np.testing.assert_allclose(source_frames(at_24, clip.fps), np.arange(at_24.n_frames) * clip.fps / 24)
    assert "timing" not in at_24.metadata
    slow = retime(clip, 2.0 * np.arange(clip.n_frames) / clip.fps)   # frame k plays frame k / 2
    slow_24 = resample(slow, fps=24)
    assert len(source_frames(slow_24, clip.fps)) == slow_24.n_frames
    np.testing.assert_allclose(source_frames(slow_24, clip.fps), np.arange(slow_24.n_frames) * clip.fps / 48,
                               atol=1e-12)
    np.testing.assert_array_equal(source_frames(slow, clip.fps), slow.metadata["timing"].frame_positions)


def test_a_timing_blend_that_only_runs_backwards_takes_its_weights_sizes(synthetic_model):
    tensor = copy.copy(synthetic_model.tensor)
    tensor.warp_times = synthetic_model.tensor.warp_times.copy()
    tensor.warp_times[:, :, 1] *= 2.0   # the second style twice as slow as the first
    rows = synthetic_model.weight_rows({"style": [0.5, -0.4998]})   # total 2e-4: 0.5 t - 0.9996 t
    curve = blended_timing(tensor, rows)
    np.testing.assert_array_equal(curve, blended_timing(tensor, [np.abs(row) for row in rows]))
    assert curve[-1] > 0 and np.all(np.diff(curve) >= 0)


def test_model_files_keep_the_warping_curves_and_old_ones_say_to_rebuild(synthetic_model):
    buffer = io.BytesIO()
    synthetic_model.save(buffer)
    buffer.seek(0)
    loaded = load_model(buffer)
    np.testing.assert_array_equal(loaded.tensor.warp_times, synthetic_model.tensor.warp_times)
    # new clips get repaired too
    assert loaded.tensor.preparation == Preparation(align=None, features="full", repair_glitches=True)
    arrays = synthetic_model._arrays()
    del arrays["warp_times"]
    old = io.BytesIO()
    np.savez(old, **arrays)
    old.seek(0)
    legacy = load_model(old)
    assert legacy.synthesize({"style": {"grab": 1.0}}).n_frames == synthetic_model.tensor.n_frames
    with pytest.raises(MotionTensorError, match="keeps no warping paths.*rebuild"):
        legacy.synthesize({"style": {"grab": 1.0}}, timing=True)


# -- real clips -------------------------------------------------------------------


@pytest.fixture(scope="module")
def clips(mocap_dir):
    return [m for c in CLASSES for m in load_many(mocap_dir / "hdm05" / "cut_amc" / c)
            if m.labels["repetition"] <= 3]


@pytest.fixture(scope="module")
def model(clips):
    """Two classes x 5 actors x repetitions 1-2; repetition 3 of every cell is left out."""
    return MotionModel(build_tensor([m for m in clips if m.labels["repetition"] <= 2]))


@pytest.fixture(scope="module")
def left_out(clips):
    return [m for m in clips if m.labels["repetition"] == 3]


def test_left_out_clips_are_classified(model, left_out):
    results = [classify(model, m) for m in left_out]
    assert all(r["style"] == m.labels["style"] for r, m in zip(results, left_out))
    actors = sum(r["actor"] == m.labels["actor"] for r, m in zip(results, left_out))
    assert actors >= 0.8 * len(left_out)
    assert all(0.0 <= c <= 1.0 for r in results for c in r.confidence.values())


def test_classification_confidence_is_what_left_out_takes_bear_out(model, left_out):
    """A confidence is the share of the model's own takes, left out and classified with as close a
    call, that were named right: checked against takes the model never saw, it does not overstate."""
    checks = classification_checks(model)
    n_cells = int(model.tensor.observed.sum())
    assert checks.new_take_mode == "repetition" and sorted(checks.margins) == ["actor", "style"]
    assert all(len(checks.margins[m]) == len(checks.right[m]) == n_cells for m in checks.margins)
    results = [classify(model, m, checks=checks) for m in left_out]
    for mode in ("actor", "style"):
        shares, right = [], 0
        for result, clip in zip(results, left_out):
            assert result.not_in_model == ("repetition",) and "repetition" not in result.checked
            close = checks.margins[mode] <= result.confidence[mode] + 1e-12
            expected = (int(checks.right[mode][close].sum()), int(close.sum())) if close.any() else None
            assert result.checked[mode] == expected
            if expected is not None:
                shares.append(expected[0] / expected[1])
                right += result[mode] == clip.labels[mode]
        print(f"{mode}: {right} of {len(shares)} left-out takes right, expected {sum(shares):.2f} "
              f"from the checks")
        assert shares and sum(shares) <= right   # calibrated: not more confident than the takes bear out
    # the margin alone (the old "confidence") says 0.11 to 0.86 for actors that were all named right
    with pytest.raises(MotionTensorError, match="classifying by 'weights'"):
        classify(model, left_out[0], by="error", checks=checks)


def test_one_take_per_cell_checks_nothing(synthetic_model):
    tensor = synthetic_model.tensor
    single = MotionModel(build_tensor([tensor.motion(c) for c in tensor.cells() if c[-1] == 0], align=None))
    checks = classification_checks(single)
    assert all(len(v) == 0 for v in checks.margins.values())
    result = classify(single, tensor.motion((1, 0, 1)), checks=checks)
    assert set(result.checked.values()) == {None} and result.not_in_model == ("repetition",)


def test_a_recorded_clip_is_prepared_as_its_cell_and_transferred_to_itself(model, clips):
    clip = next(m for m in clips if m.labels["repetition"] == 1 and m.labels["actor"] == "dg")
    cell = {m: clip.labels[m] for m in model.tensor.natural_modes}
    data, times = prepare_clip(model.tensor, clip)
    np.testing.assert_array_equal(data, model.tensor.cell_data(cell))
    np.testing.assert_array_equal(times, model.tensor.warp_times[(slice(None),) + model.tensor.cell_index(cell)])
    same = transfer(model, clip, {"style": {clip.labels["style"]: 1.0}}, as_clip=False)
    recorded = model.tensor.motion(cell)
    tolerance = full_rank_tolerance(model.tensor.data)   # the full-rank model's own E_mot bound
    assert e_mot(recorded, same) <= angle_tolerance(tolerance, 1.0 - tolerance)


def test_transfer_moves_a_left_out_clip_to_the_other_style(model, left_out):
    tensor = model.tensor
    own_errors, nearest_errors, start_angles = [], [], []
    for clip in left_out:
        actor, style = clip.labels["actor"], clip.labels["style"]
        other = next(s for s in tensor.labels["style"] if s != style)
        prepared = tensor.to_motion(prepare_clip(tensor, clip)[0], clip.skeleton)
        own = transfer(model, clip, {"style": {style: 1.0}}, as_clip=False)
        own_errors.append(e_mot(prepared, own))
        nearest_errors.append(min(e_mot(prepared, tensor.motion({"actor": actor, "style": style,
                                                                    "repetition": r})) for r in (1, 2)))
        moved = transfer(model, clip, {"style": {other: 1.0}}, as_clip=False)
        to_other = np.mean([e_mot(moved, tensor.motion({"actor": actor, "style": other, "repetition": r}))
                            for r in (1, 2)])
        to_own = np.mean([e_mot(moved, tensor.motion({"actor": actor, "style": style, "repetition": r}))
                          for r in (1, 2)])
        assert to_other < to_own, clip.name
        timed = transfer(model, clip, {"style": {other: 1.0}})
        duration = (clip.n_frames - 1) / clip.fps
        assert abs((timed.n_frames - 1) / timed.fps - duration) <= 1.0 / timed.fps, clip.name
        # where the clip starts, facing its way (the model's frame starts at the origin)
        np.testing.assert_allclose(timed.root_translation[0], clip.root_translation[0], atol=0.15)
        start_angles.append(quat_angle(timed.rotations[0, 0], clip.rotations[0, 0], degrees=True))
    # the model's version of a clip it has not seen is closer than its nearest recorded repetition
    assert np.mean(own_errors) < np.mean(nearest_errors)
    # the clip's heading restored (the clips face every way; in the model's frame they all face +x)
    assert np.mean(start_angles) < 15.0


def test_a_transfer_has_the_clips_rate_and_compares_with_it_as_at_the_tensors(model, left_out):
    tensor = model.tensor
    for clip in left_out[::3]:
        other = next(s for s in tensor.labels["style"] if s != clip.labels["style"])
        weights = {"style": {other: 1.0}}
        timed = transfer(model, clip, weights)
        assert timed.fps == clip.fps and abs(timed.n_frames - clip.n_frames) <= 1, clip.name
        ratio = int(clip.fps / tensor.fps)
        assert ratio == clip.fps / tensor.fps > 1   # HDM05's 120 Hz: every 4th frame is a frame at 30 Hz
        n = min(timed.n_frames, clip.n_frames)
        errors = per_frame_error(clip[:n], timed[:n])
        coarse_clip, coarse = resample(clip, fps=tensor.fps), transfer(model, clip, weights, fps=tensor.fps)
        assert coarse.fps == tensor.fps
        m = len(errors[::ratio])
        assert coarse_clip.n_frames == coarse.n_frames == m, clip.name
        at_tensor_rate = e_mot(coarse_clip[:m], coarse[:m])
        # Both rates evaluate one curve (a slerp between the model's frames) on one clock: the 30 Hz
        # frames are every ratio-th frame, up to the rounding of the frame positions (ulps of F).
        np.testing.assert_allclose(errors[::ratio][:m], per_frame_error(coarse_clip[:m], coarse[:m]),
                                   rtol=0, atol=angle_tolerance(tensor.n_frames * EPS))
        # Block k (frames ratio*k ..) differs from its first frame's error by at most its steps; the
        # blocks weigh ratio / n each but the last, a shorter one, which moves the mean by at most the
        # weights' deviation from 1 / m times the coarse errors' spread about their mean.
        coarse_errors = errors[::ratio][:m]
        block_weights = np.diff(np.r_[np.arange(0, n, ratio)[:m], n]) / n
        bound = (ratio - 1) * np.abs(np.diff(errors)).mean() + np.abs(block_weights - 1 / m).sum() * \
            np.abs(coarse_errors - coarse_errors.mean()).max()
        assert abs(errors.mean() - at_tensor_rate) <= bound, clip.name
        assert bound < 0.1 * at_tensor_rate, clip.name   # the comparison is the same, not merely bounded


@pytest.mark.parametrize("weights", [
    {"style": {"grabHighR": 0.5, "depositFloorR": 0.5}, "actor": {"bk": 1.0}},
    {"actor": {"bd": 0.5, "mm": 0.5}, "style": {"depositFloorR": 1.0}},
    {"actor": {"tr": 0.3, "bk": 0.7}, "style": {"grabHighR": 0.25, "depositFloorR": 0.75},
     "repetition": {1: 1.0}},
])
def test_timing_blends_last_the_weighted_mean_duration(model, weights):
    tensor = model.tensor
    rows = model.weight_rows(weights)
    cell_weights = np.einsum("i,j,k->ijk", *rows)
    durations = tensor.warp_times[-1]
    expected = float((cell_weights * durations).sum() / cell_weights.sum())
    assert durations[cell_weights > 0].max() > 1.1 * durations[cell_weights > 0].min()  # not trivial
    blend = model.synthesize(weights, timing=True)
    assert abs((blend.n_frames - 1) / blend.fps - expected) <= 0.1 * expected
    np.testing.assert_allclose(blended_timing(tensor, rows)[-1], expected, rtol=1e-12)
    plain = model.synthesize(weights)
    assert plain.n_frames == tensor.n_frames


def test_timing_of_nearly_cancelling_weights_stays_within_the_recordings_stretched(model):
    tensor = model.tensor
    durations = (tensor.warp_times[-1] - tensor.warp_times[0]).ravel()
    for depositing in (-0.4998, -0.499, -0.49):  # totals of 2e-4 .. 1e-2: a tiny divisor
        rows = model.weight_rows({"style": {"grabHighR": 0.5, "depositFloorR": depositing}})
        curve = blended_timing(tensor, rows)
        assert durations.min() / TIMING_STRETCH <= curve[-1] <= durations.max() * TIMING_STRETCH
        assert np.all(np.diff(curve) >= 0)


def test_timing_of_cancelling_weights_is_their_sizes_blend(model):
    tensor = model.tensor
    cancelling = model.weight_rows({"style": {"grabHighR": 0.5, "depositFloorR": -0.5}})
    sizes = model.weight_rows({"style": {"grabHighR": 0.5, "depositFloorR": 0.5}})
    assert np.einsum("i,j,k->ijk", *cancelling).sum() == 0.0
    np.testing.assert_array_equal(blended_timing(tensor, cancelling), blended_timing(tensor, sizes))
    blend = model.synthesize({"style": {"grabHighR": 0.5, "depositFloorR": -0.5}}, timing=True)
    assert blend.n_frames == model.synthesize({"style": {"grabHighR": 0.5, "depositFloorR": 0.5}},
                                              timing=True).n_frames
    with pytest.raises(MotionTensorError, match="every cell weight is 0"):
        blended_timing(tensor, model.weight_rows({"style": {"grabHighR": 0.0, "depositFloorR": 0.0}}))


# -- confidence and fold-in (§4, §5) ------------------------------------------------


def test_confidence_is_the_leave_one_out_error_and_grows_outside_the_hull(model, clips):
    three = MotionModel(build_tensor(clips))   # repetitions 1-3: leaving 3 out gives ``model``
    errors = leave_one_out_errors(three)
    tensor = three.tensor
    cell = {"actor": "mm", "style": "grabHighR", "repetition": 3}
    index = tensor.cell_index(cell)
    one_hot = {m: {v: 1.0} for m, v in cell.items()}
    curve = confidence(three, one_hot, errors)
    assert curve.shape == (tensor.n_frames,)
    np.testing.assert_array_equal(curve, errors[(slice(None),) + index])
    data = tensor.cell_data(index)
    rows = projected_weights(model, data, "joint")
    assert len(rows[2]) == 2   # projected into the model of repetitions 1-2
    inside = confidence(three, {"actor": {"bd": 0.5, "tr": 0.5}}, errors)
    outside = confidence(three, {"actor": {"bd": 1.5, "tr": -0.5}}, errors)
    assert np.all(outside > inside) and np.all(inside > 0)
    assert 1.0 < np.nanmean(errors) < 45.0   # degrees, not radians


def test_a_clip_folds_into_an_imputed_cell_as_a_rebuild_would(synthetic_model):
    clips = synthetic_motions(n_actors=3, n_styles=2, n_repetitions=2)
    new, rest = clips[-1], clips[:-1]
    cell = {m: new.labels[m] for m in ("actor", "style", "repetition")}
    small = MotionModel(build_tensor(rest, align=None, fill="impute", takes="all"))
    folded, report = add(small, new, cell, compare=True)
    index = folded.tensor.cell_index(cell)
    assert folded.tensor.observed.all() and report["cell"] == cell and report["new_labels"] == {}
    np.testing.assert_array_equal(folded.tensor.cell_data(index), prepare_clip(small.tensor, new)[0])
    rebuilt = MotionModel(build_tensor(clips, align=None))
    assert folded.ranks == rebuilt.ranks
    # full technical ranks: fixed technical factors lose nothing, both models are exact
    tolerance = full_rank_tolerance(rebuilt.tensor.data)
    for e_total in (report["e_total"], report["e_total_rebuild"], rebuilt.e_total()):
        assert e_total <= angle_tolerance(tolerance, 1.0 - tolerance)
    with pytest.raises(MotionTensorError, match="already holds"):
        add(folded, new, cell)
    with pytest.raises(MotionTensorError, match="label for each natural mode"):
        add(folded, new, {"actor": "A1"})


def test_a_clip_with_a_new_label_extends_its_mode(synthetic_model):
    clip = synthetic_motions(n_actors=3, n_styles=2, n_repetitions=3)[2]
    assert clip.labels["repetition"] == 3
    cell = {m: clip.labels[m] for m in ("actor", "style", "repetition")}
    folded, report = add(synthetic_model, clip, cell)
    assert report["new_labels"] == {"repetition": 3}
    assert folded.tensor.labels["repetition"] == [1, 2, 3] and folded.ranks["repetition"] == 3
    assert folded.tensor.observed.sum() == synthetic_model.tensor.observed.sum() + 1
    data = prepare_clip(synthetic_model.tensor, clip)[0]
    residual = np.linalg.norm(folded.reconstruct_data(cell) - data)
    assert residual <= full_rank_tolerance(folded.tensor.data)
