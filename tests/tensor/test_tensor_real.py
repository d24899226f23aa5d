"""Acceptance of the tensor model on real HDM05 clips (grabHighR, depositFloorR: 5 actors x 3 takes)."""

import numpy as np
import pytest
from scipy.stats import wilcoxon

from motion_tensor import load_many
from motion_tensor.physics.facing import up_rotation
from motion_tensor.rotations import quat_apply, quat_multiply
from motion_tensor.warping import align_motions
from motion_tensor.tensor import MotionModel, Preparation, build_tensor, load_model, pca_baseline
from motion_tensor.tensor.imputation import impute_missing, per_mode_mean_fill
from motion_tensor.tensor.metrics import _dof_matrix, e_mot
from tolerances import (EPS, angle_tolerance, full_rank_tolerance, projection_tolerance,
                        residual_tolerance, synthesis_tolerance)


def _lossless(tensor):
    """The E_total bound of a full-rank model of ``tensor``: its rounding, in degrees."""
    tolerance = full_rank_tolerance(tensor.data)
    return angle_tolerance(tolerance, 1.0 - tolerance)


def _clips(mocap_dir, *classes):
    return [m for c in classes for m in load_many(mocap_dir / "hdm05" / "cut_amc" / c)
            if m.labels["repetition"] <= 3]


@pytest.fixture(scope="module")
def grab(mocap_dir):
    return _clips(mocap_dir, "grabHighR")


@pytest.fixture(scope="module")
def tensor(grab):
    return build_tensor(grab)


@pytest.fixture(scope="module")
def model(tensor):
    return MotionModel(tensor)


def test_real_tensor_shapes(grab, tensor):
    # "auto" for grabHighR: the right hand, warped on its unit-scaled 3-vectors (the default)
    # one style: one reference
    assert tensor.preparation == Preparation(align="dtw", features="grabbing", group_size=3, repair_glitches=True,
                                             references="one")
    assert tensor.data.shape[1:] == (119, 5, 1, 3)
    assert tensor.labels["actor"] == ["bd", "bk", "dg", "mm", "tr"]
    assert 40 <= tensor.n_frames <= 120 and tensor.fps == 30.0
    euler = build_tensor(grab, representation="euler")
    assert euler.data.shape[1] == 62 and euler.n_frames == tensor.n_frames


def test_unit_scaling_is_an_option_the_tensor_records(grab, tensor):
    clips = grab[:3]
    unit = build_tensor(clips, modes=("actor", "repetition"), group_size=3)
    raw = build_tensor(clips, modes=("actor", "repetition"), group_size=None)
    assert unit.preparation.group_size == 3
    assert raw.preparation.group_size is None
    assert not np.array_equal(unit.warp_times, raw.warp_times)   # the option changes the warps


def test_full_rank_reconstruction_is_exact(tensor, model):
    assert np.linalg.norm(model.reconstruction() - tensor.data) <= full_rank_tolerance(tensor.data)
    assert model.e_total() <= _lossless(tensor)


def test_data_mode_truncated_to_the_motions_is_lossless(grab):
    tensor = build_tensor(grab, layout="data")
    model = MotionModel(tensor).truncate({"data": 15})  # the full rank of the data mode
    assert model.e_total() <= _lossless(tensor)
    assert MotionModel(tensor).truncate({"data": 10}).e_total() > 0.5


def test_one_hot_synthesis_and_multilinearity_on_real_data(model):
    small = model.truncate({"frame": 30, "dof": 40, "actor": 4})
    cell = {"actor": "dg", "repetition": 2}
    one_hot = small.synthesize({"actor": {"dg": 1.0}, "repetition": {2: 1.0}})
    assert np.array_equal(one_hot.rotations, small.reconstruct(cell).rotations)  # rows picked exactly
    weights = {"actor": {"bd": 0.5, "tr": 0.5}, "repetition": {1: 1.0}}
    half = small.synthesize_data(weights)
    cells = {"actor": "bd", "repetition": 1}, {"actor": "tr", "repetition": 1}
    mean = 0.5 * (small.reconstruct_data(cells[0]) + small.reconstruct_data(cells[1]))
    bound = synthesis_tolerance(small, weights) + EPS * np.abs(mean) \
        + 0.5 * sum(synthesis_tolerance(small, cell=c) for c in cells)
    assert np.all(np.abs(half - mean) <= bound)


def test_truncation_errors_grow_as_ranks_shrink(model):
    errors = [model.truncate({"dof": k}).e_total() for k in (91, 60, 26, 10)]
    assert errors == sorted(errors) and errors[-1] > 1.0
    hooi = MotionModel(model.tensor, {"frame": 20, "dof": 26}, method="hooi")
    hosvd = model.truncate({"frame": 20, "dof": 26})
    residuals = [np.linalg.norm(m.reconstruction() - model.tensor.data) for m in (hosvd, hooi)]
    assert residuals[1] <= residuals[0] + full_rank_tolerance(model.tensor.data)


def test_dof_truncation_equals_uncentred_pca_on_real_data(tensor, model):
    """Equal up to the conditioning of the DOF subspace at k = 26 (see tests/tolerances.py)."""
    _, data = pca_baseline(tensor, 26, return_reconstruction=True)
    truncated = model.truncate({"dof": 26}).reconstruction()
    poses = _dof_matrix(tensor)
    assert np.max(np.abs(truncated - data)) <= projection_tolerance(poses, 26)
    exact_residual = np.sqrt(np.sum(np.linalg.svd(poses, compute_uv=False)[26:] ** 2))
    for reconstruction in (truncated, data):
        assert abs(np.linalg.norm(reconstruction - tensor.data) - exact_residual) <= residual_tolerance(poses, 26)


def test_save_load_round_trip_on_real_model(tmp_path, model):
    small = model.truncate({"dof": 26})
    small.save(tmp_path / "grab.npz")
    loaded = load_model(tmp_path / "grab.npz")
    assert np.array_equal(loaded.core, small.core) and loaded.e_total() == small.e_total()
    cell = {"actor": "mm", "repetition": 3}
    assert np.array_equal(loaded.reconstruct(cell).rotations, small.reconstruct(cell).rotations)
    assert loaded.tensor.skeletons[0].metadata["format"] == "ASF"


def _turned(motion, degrees, shift):
    """The clip turned about the up axis through the origin and shifted in the ground plane."""
    turn = up_rotation(np.radians(degrees), motion.skeleton.up_axis)
    rotations = motion.rotations.copy()
    rotations[:, 0] = quat_multiply(turn, rotations[:, 0])
    return motion.copy(root_translation=quat_apply(turn, motion.root_translation) + shift,
                       rotations=rotations)


def test_alignment_and_tensor_do_not_depend_on_the_clips_headings(grab, tensor):
    rng = np.random.default_rng(13)
    shifts = np.zeros((len(grab), 3))
    shifts[:, [0, 2]] = rng.uniform(-3.0, 3.0, (len(grab), 2))
    turned = [_turned(m, rng.uniform(-180.0, 180.0), shift) for m, shift in zip(grab, shifts)]
    for plain, moved in zip(align_motions(grab), align_motions(turned)):
        assert np.array_equal(moved.metadata["warping_path"], plain.metadata["warping_path"]), \
            plain.name
    moved = build_tensor(turned).data
    # q and -q are one rotation: a joint's quaternions may all change sign with the reference's
    # first frame, which fixes the signs of every cell (and the model of a negated block is the
    # same model negated).  Anything else must agree to a few roundings: the root's quaternion
    # product, the facing's heading, and the translation taken back from the shifted place.
    joints = (tensor.n_dofs - 3) // 4
    quaternions = lambda data: data[:, :4 * joints].reshape(data.shape[0], joints, 4, -1)
    signs = np.sign(np.sum(quaternions(moved) * quaternions(tensor.data), axis=(0, 2, 3)))
    moved[:, :4 * joints] = (quaternions(moved) * signs[:, None, None]).reshape(moved[:, :4 * joints].shape)
    bound = 16 * EPS * (np.abs(tensor.data).max() + np.abs(shifts).max())
    assert np.abs(moved - tensor.data).max() <= bound


def test_imputation_beats_the_per_mode_mean_on_hidden_real_cells(mocap_dir):
    # Every cell hidden in turn (none picked by hand).  EM guarantees a better fit to the recorded
    # cells, not to a hidden one, so the claim is statistical: imputation is the better guess on
    # average, by more than chance would give (one-sided Wilcoxon signed-rank test of the paired
    # errors at the 5 % level; a sign test ignores by how much each cell is won or lost).
    # The claim is about imputation, not warping, so the cells are aligned on unit-scaled feature
    # vectors, which pair alike poses more closely than the paper's raw cosine
    # (benchmarks/features.py); on the raw cosine's cells the mean is as good a guess.
    tensor = build_tensor(_clips(mocap_dir, "grabHighR", "depositFloorR"), group_size=3)
    truth = tensor.all_rotations()
    imputed_errors, baseline_errors = [], []
    for cell in tensor.cells():
        observed = np.ones(tensor.grid_shape, bool)
        observed[cell] = False
        filled, _ = impute_missing(tensor.data, observed)
        baseline = per_mode_mean_fill(tensor.data, observed, 2)
        imputed_errors.append(e_mot(truth[cell], tensor.all_rotations(filled)[cell]))
        baseline_errors.append(e_mot(truth[cell], tensor.all_rotations(baseline)[cell]))
    imputed_errors, baseline_errors = np.array(imputed_errors), np.array(baseline_errors)
    assert imputed_errors.mean() < baseline_errors.mean()
    assert wilcoxon(imputed_errors, baseline_errors, alternative="less").pvalue < 0.05


def test_build_with_missing_real_cells_imputes_them(grab):
    kept = [m for m in grab if (m.labels["actor"], m.labels["repetition"]) != ("bk", 2)]
    tensor = build_tensor(kept, fill="impute", takes="all")
    clip = tensor.motion({"actor": "bk", "repetition": 2})
    assert clip.metadata["imputed"] and not tensor.observed[1, 0, 1]
    assert np.allclose(np.linalg.norm(clip.rotations, axis=-1), 1.0, rtol=0, atol=8 * EPS)
    assert MotionModel(tensor).e_total() <= _lossless(tensor)  # E_total counts recorded cells only
