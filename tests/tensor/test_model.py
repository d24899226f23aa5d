"""MotionModel: truncation, reconstruction, synthesis, multilinearity, PCA equivalence, files."""

import errno
import io
import json
import zipfile

import numpy as np
import pytest

from motion_tensor.errors import FileWriteError, ModelFileError, MotionTensorError
from motion_tensor.skeleton import Skeleton
from motion_tensor.synthetic import synthetic_motions
from motion_tensor.tensor import MotionModel, build_tensor, load_model, pca_baseline
from motion_tensor.tensor.model import MODEL_FORMAT_VERSION
from motion_tensor.tensor.metrics import _dof_matrix, e_mot, pca_curve, tensor_rotation_errors
from tolerances import (EPS, angle_tolerance, full_rank_tolerance, projection_tolerance,
                        residual_tolerance, synthesis_tolerance)


@pytest.fixture(scope="module")
def tensor():
    return build_tensor(synthetic_motions(n_actors=4, n_styles=2, n_repetitions=3, n_frames=50),
                        align=None)


@pytest.fixture(scope="module")
def model(tensor):
    return MotionModel(tensor)


def test_full_rank_model_reconstructs_the_tensor(tensor, model):
    assert model.ranks == {"frame": 50, "dof": 119, "actor": 4, "style": 2, "repetition": 3}
    tolerance = full_rank_tolerance(tensor.data)
    assert np.linalg.norm(model.reconstruction() - tensor.data) <= tolerance
    assert model.e_total() <= angle_tolerance(tolerance, 1.0 - tolerance)
    for cell in tensor.cells():
        assert np.max(np.abs(model.reconstruct_data(cell) - tensor.cell_data(cell))) <= tolerance


def test_data_mode_truncated_to_the_number_of_motions_is_lossless():
    tensor = build_tensor(synthetic_motions(n_actors=4, n_styles=2, n_repetitions=3, n_frames=50),
                          align=None, layout="data")
    model = MotionModel(tensor)
    assert model.ranks["data"] == tensor.n_motions == 24
    truncated = model.truncate({"data": 24})  # the full rank of the data mode
    tolerance = full_rank_tolerance(tensor.data)
    assert truncated.e_total() <= angle_tolerance(tolerance, 1.0 - tolerance)
    assert model.truncate({"data": 23}).e_total() > 1e-3


def test_truncate_returns_a_new_model_and_keeps_other_modes(model):
    small = model.truncate({"dof": 26, "frame": 20})
    assert small is not model and model.ranks["dof"] == 119
    assert small.ranks == {"frame": 20, "dof": 26, "actor": 4, "style": 2, "repetition": 3}
    assert 0 < small.e_total() < 5.0 and small.memory_percent() < model.memory_percent()
    # a HOSVD truncation is the corner of the full decomposition
    assert np.array_equal(small.core, model.core[:20, :26])
    with pytest.raises(MotionTensorError, match="rank of mode 'dof'"):
        model.truncate({"dof": 500})
    with pytest.raises(MotionTensorError, match="modes"):
        model.truncate({"speed": 2})


def test_one_hot_synthesis_equals_reconstruction(tensor, model):
    small = model.truncate({"dof": 30})
    for cell in [(0, 0, 0), (3, 1, 2), (1, 0, 2)]:
        labels = tensor.cell_labels(cell)
        weights = {m: {v: 1.0} for m, v in labels.items()}
        synthesized = small.synthesize(weights)
        reconstructed = small.reconstruct(labels)
        # one-hot weights pick factor rows exactly (1 x row + 0 x others): the same product follows
        assert np.array_equal(synthesized.rotations, reconstructed.rotations)
        assert np.array_equal(synthesized.root_translation, reconstructed.root_translation)
        assert synthesized.skeleton is reconstructed.skeleton


def test_un_normalised_synthesis_is_multilinear(tensor, model):
    small = model.truncate({"frame": 25, "dof": 40, "actor": 3})
    a, b = {"actor": "A1", "style": "grab", "repetition": 1}, {"actor": "A3", "style": "grab",
                                                               "repetition": 1}
    weights = {"actor": {"A1": 0.5, "A3": 0.5}, "style": {"grab": 1.0}, "repetition": [1.0, 0.0, 0.0]}
    half = small.synthesize_data(weights)
    expected = 0.5 * (small.reconstruct_data(a) + small.reconstruct_data(b))
    bound = synthesis_tolerance(small, weights) + 0.5 * (synthesis_tolerance(small, cell=a)
                                                         + synthesis_tolerance(small, cell=b)) \
        + EPS * np.abs(expected)
    assert np.all(np.abs(half - expected) <= bound)
    # linear in every mode at once: extrapolation and the mean default too
    w = {"style": {"grab": 1.7, "deposit": -0.7}}
    grab, deposit = {"style": {"grab": 1.0}}, {"style": {"deposit": 1.0}}
    expected = 1.7 * small.synthesize_data(grab) - 0.7 * small.synthesize_data(deposit)
    bound = synthesis_tolerance(small, w) + 1.7 * synthesis_tolerance(small, grab) \
        + 0.7 * synthesis_tolerance(small, deposit) + 2 * EPS * np.abs(expected)
    assert np.all(np.abs(small.synthesize_data(w) - expected) <= bound)
    cells = tensor.cells()
    mean_cell = np.mean([small.reconstruct_data(c) for c in cells], axis=0)
    bound = synthesis_tolerance(small, {}) + np.mean([synthesis_tolerance(small, cell=c) for c in cells], axis=0) \
        + len(cells) * EPS * np.abs(mean_cell)
    assert np.all(np.abs(small.synthesize_data({}) - mean_cell) <= bound)


def test_synthesized_motion_is_valid_and_blends_styles(model):
    blend = model.synthesize({"style": {"grab": 0.5, "deposit": 0.5}, "actor": {"A2": 1.0}})
    assert np.allclose(np.linalg.norm(blend.rotations, axis=-1), 1.0, rtol=0, atol=8 * EPS)
    grab = model.reconstruct({"actor": "A2", "style": "grab", "repetition": 1})
    deposit = model.reconstruct({"actor": "A2", "style": "deposit", "repetition": 1})
    assert 0 < e_mot(grab, blend) < e_mot(grab, deposit)
    height = blend.root_translation[:, 1]
    assert deposit.root_translation[:, 1].min() < height.min() < grab.root_translation[:, 1].min()
    with pytest.raises(MotionTensorError, match="not among"):
        model.synthesize({"style": {"dance": 1.0}})
    with pytest.raises(MotionTensorError, match="need 2 entries"):
        model.synthesize({"style": [1.0]})


def test_hooi_fits_at_least_as_well_as_hosvd(tensor):
    ranks = {"frame": 12, "dof": 15, "actor": 2}
    hosvd_model = MotionModel(tensor, ranks)
    hooi_model = MotionModel(tensor, ranks, method="hooi")
    assert hooi_model.ranks == hosvd_model.ranks
    residual = [np.linalg.norm(m.reconstruction() - tensor.data) for m in (hosvd_model, hooi_model)]
    assert residual[1] <= residual[0] + full_rank_tolerance(tensor.data)
    assert hooi_model.truncate({"dof": 10}).method == "hooi"


def _shortest_quaternion(data: np.ndarray) -> float:
    """The smallest norm of the (un-normalised) joint quaternions in data of the frame x DOF layout."""
    quaternions = data[:, :116].reshape(data.shape[0], 29, 4, -1)  # 29 rotating joints, w-first
    return float(np.min(np.linalg.norm(quaternions, axis=2)))


def test_dof_only_truncation_is_uncentred_pca(tensor, model):
    """Equal up to the conditioning of the DOF subspace: the projections within the bound its
    spectral gap gives, the residual norms (well defined at any gap) both at the exact one."""
    poses = _dof_matrix(tensor)
    singular = np.linalg.svd(poses, compute_uv=False)
    for k in (5, 20, 60):
        error, pca_data = pca_baseline(tensor, k, return_reconstruction=True)
        truncated = model.truncate({"dof": k}).reconstruction()
        tolerance = projection_tolerance(poses, k)
        assert np.max(np.abs(truncated - pca_data)) <= tolerance
        exact_residual = np.sqrt(np.sum(singular[k:] ** 2))
        for reconstruction in (truncated, pca_data):
            assert abs(np.linalg.norm(reconstruction - tensor.data) - exact_residual) <= \
                residual_tolerance(poses, k)
        assert abs(error - model.truncate({"dof": k}).e_total()) <= \
            angle_tolerance(tolerance, _shortest_quaternion(truncated))
    # one decomposition for all k differs from one per k only in the rounding of U_k (U_k^T X)
    n_dofs = poses.shape[0]
    rounding = (2 * n_dofs) * EPS * np.sqrt(n_dofs) * np.max(np.linalg.norm(poses, axis=0))
    for centered, ks in ((False, (5, 20, 60)), (True, (5, 20))):
        for k, curve_error in zip(ks, pca_curve(tensor, ks, centered=centered)):
            error, data = pca_baseline(tensor, k, centered=centered, return_reconstruction=True)
            assert abs(curve_error - error) <= angle_tolerance(rounding, _shortest_quaternion(data))
    with pytest.raises(MotionTensorError, match="PCA needs"):
        pca_curve(tensor, (0, 5))
    centred = pca_baseline(tensor, 5, centered=True)
    assert centred != pytest.approx(pca_baseline(tensor, 5))
    assert np.isclose(np.mean(tensor_rotation_errors(tensor, tensor.data)), 0.0, atol=angle_tolerance(EPS))


def test_save_load_round_trip_is_exact(tmp_path, tensor, model):
    small = model.truncate({"dof": 30, "frame": 40})
    path = tmp_path / "model.npz"
    small.save(path)
    loaded = load_model(path)
    assert loaded.ranks == small.ranks and loaded.method == "hosvd"
    assert np.array_equal(loaded.core, small.core)
    for mode in small.modes:
        assert np.array_equal(loaded.factors[mode], small.factors[mode])
    assert np.array_equal(loaded.tensor.data, tensor.data)
    assert loaded.tensor.labels == tensor.labels and loaded.tensor.modes == tensor.modes
    assert loaded.tensor.fps == tensor.fps and loaded.tensor.reference == tensor.reference
    for a, b in zip(loaded.tensor.skeletons, tensor.skeletons):
        assert a.names == b.names and a.channels == b.channels
        assert np.array_equal(a.offsets, b.offsets) and np.array_equal(a.axis_rotations, b.axis_rotations)
        assert sorted(a.end_sites) == sorted(b.end_sites)
    cell = {"actor": "A4", "style": "deposit", "repetition": 3}
    assert np.array_equal(loaded.reconstruct(cell).rotations, small.reconstruct(cell).rotations)
    assert loaded.e_total() == small.e_total()
    assert loaded.truncate({"dof": 10}).ranks["dof"] == 10
    assert [p.name for p in tmp_path.iterdir()] == ["model.npz"]  # no temporary left behind


def test_loaded_model_truncates_without_a_new_hosvd(tmp_path, monkeypatch, tensor, model):
    small = model.truncate({"dof": 30, "frame": 40})
    small.save(tmp_path / "model.npz")
    import motion_tensor.tensor.model as model_module

    def no_hosvd(*args, **kwargs):
        raise AssertionError("a loaded version-2 model must not decompose its tensor again")

    monkeypatch.setattr(model_module, "hosvd", no_hosvd)
    loaded = load_model(tmp_path / "model.npz")
    other = loaded.truncate({"dof": 12, "actor": 2})
    expected = model.truncate({"dof": 12, "actor": 2})
    assert np.array_equal(other.core, expected.core)
    for mode in model.modes:
        assert np.array_equal(other.factors[mode], expected.factors[mode])
    assert loaded.truncate({}).ranks == model.ranks  # back to full rank, from the file alone


def test_version_1_files_are_still_read(tmp_path, tensor, model):
    """Version 1 stored the model's own core and factors; it loads and truncates after one HOSVD."""
    small = model.truncate({"dof": 30, "frame": 40})
    small.save(tmp_path / "v2.npz")
    with np.load(tmp_path / "v2.npz") as archive:
        arrays = {k: archive[k] for k in archive.files}
    meta = json.loads(arrays["metadata"].tobytes())
    meta["format_version"] = 1
    arrays["metadata"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    arrays["core"] = small.core
    arrays.update({f"factor_{k}": small.factors[m] for k, m in enumerate(small.modes)})
    np.savez(tmp_path / "v1.npz", **arrays)
    loaded = load_model(tmp_path / "v1.npz")
    assert loaded.ranks == small.ranks and np.array_equal(loaded.core, small.core)
    # the same HOSVD of the same data: equal to its rounding
    assert np.linalg.norm(loaded.truncate({"dof": 12}).core - model.truncate({"dof": 12}).core) <= \
        full_rank_tolerance(tensor.data)


def test_version_2_files_written_by_the_previous_code_are_still_read(tmp_path):
    # tests/data/model_format_2.npz: MotionModel(build_tensor(synthetic_motions(n_actors=2,
    # n_styles=1, n_repetitions=1, n_frames=6), align=None, fps=None), {"dof": 5}).save(...) run
    # with the code of commit 69031f6, which kept skeleton arrays beside the JSON metadata.
    from pathlib import Path
    old = load_model(Path(__file__).parent / "data" / "model_format_2.npz")
    expected = synthetic_motions(n_actors=2, n_styles=1, n_repetitions=1, n_frames=6)
    assert old.ranks["dof"] == 5 and [s.to_dict() for s in old.tensor.skeletons] == \
        [m.skeleton.to_dict() for m in expected]
    old.save(tmp_path / "v3.npz")
    with np.load(tmp_path / "v3.npz") as archive:
        assert not [k for k in archive.files if k.startswith("skeleton_")]
        meta = json.loads(archive["metadata"].tobytes())
    assert meta["format_version"] == MODEL_FORMAT_VERSION == 3
    again = load_model(tmp_path / "v3.npz")
    assert [s.to_dict() for s in again.tensor.skeletons] == [s.to_dict() for s in old.tensor.skeletons]
    assert np.array_equal(again.tensor.data, old.tensor.data) and again.e_total() == old.e_total()


def test_hooi_model_round_trip_keeps_its_own_fit(tmp_path, tensor):
    fitted = MotionModel(tensor, {"frame": 12, "dof": 15}, method="hooi")
    fitted.save(tmp_path / "hooi.npz")
    loaded = load_model(tmp_path / "hooi.npz")
    assert loaded.method == "hooi" and np.array_equal(loaded.core, fitted.core)
    assert loaded.e_total() == fitted.e_total()


def test_synthesis_and_reconstruction_on_a_given_skeleton(tensor, model):
    reference = tensor.reference_skeleton
    assert reference is tensor.skeletons[tensor.cell_skeleton[tensor.cell_index(
        {m: tensor.reference["labels"][m] for m in tensor.natural_modes})]]
    weights = {"actor": {"A3": 1.0}, "style": {"grab": 0.5, "deposit": 0.5}}
    default = model.synthesize(weights)
    other = next(s for s in tensor.skeletons if s is not reference and s is not default.skeleton)
    on_other = model.synthesize(weights, skeleton=other)
    assert on_other.skeleton is other and default.skeleton is not other
    assert np.array_equal(on_other.rotations, default.rotations)
    assert np.array_equal(on_other.root_translation, default.root_translation)
    cell = {"actor": "A1", "style": "grab", "repetition": 2}
    rebuilt = model.reconstruct(cell, skeleton=other)
    assert rebuilt.skeleton is other
    assert np.array_equal(rebuilt.rotations, model.reconstruct(cell).rotations)
    foreign = synthetic_motions(n_actors=1, n_styles=1, n_repetitions=1, n_frames=50)[0].skeleton
    assert model.synthesize(weights, skeleton=foreign).skeleton is foreign  # same joints: accepted
    two_bones = Skeleton(names=("root", "tip"), parents=(-1, 0), offsets=np.zeros((2, 3)))
    with pytest.raises(MotionTensorError, match="joints, parents and channels"):
        model.synthesize(weights, skeleton=two_bones)
    with pytest.raises(MotionTensorError, match="expected a Skeleton"):
        model.reconstruct(cell, skeleton="root")


def _rewrite_metadata(source, target, change):
    with np.load(source) as archive:
        arrays = {k: archive[k] for k in archive.files}
    meta = json.loads(arrays["metadata"].tobytes())
    change(meta)
    arrays["metadata"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    np.savez(target, **arrays)


def test_bad_model_files_are_rejected(tmp_path, model):
    good = tmp_path / "good.npz"
    model.truncate({"dof": 10}).save(good)
    raw = good.read_bytes()
    cases = {}
    (tmp_path / "truncated.npz").write_bytes(raw[: len(raw) // 2])
    cases["truncated.npz"] = "not a readable"
    (tmp_path / "text.npz").write_text("hello")
    cases["text.npz"] = "not a readable"
    np.savez(tmp_path / "foreign.npz", weights=np.zeros(3))
    cases["foreign.npz"] = "foreign"
    _rewrite_metadata(good, tmp_path / "other.npz", lambda m: m.update(format="someone-else"))
    cases["other.npz"] = "foreign"
    _rewrite_metadata(good, tmp_path / "newer.npz", lambda m: m.update(format_version=MODEL_FORMAT_VERSION + 1))
    cases["newer.npz"] = "newer"
    _rewrite_metadata(good, tmp_path / "version0.npz", lambda m: m.update(format_version=0))
    cases["version0.npz"] = "corrupted"
    _rewrite_metadata(good, tmp_path / "broken.npz", lambda m: m.pop("skeletons"))
    cases["broken.npz"] = "corrupted"
    _rewrite_metadata(good, tmp_path / "shape.npz", lambda m: m["labels"]["actor"].pop())
    cases["shape.npz"] = "corrupted"
    _rewrite_metadata(good, tmp_path / "ranks.npz", lambda m: m["ranks"].update(dof=500))
    cases["ranks.npz"] = "corrupted"
    with zipfile.ZipFile(good) as z, zipfile.ZipFile(tmp_path / "no_core.npz", "w") as out:
        for item in z.namelist():
            if item != "core.npy":
                out.writestr(item, z.read(item))
    cases["no_core.npz"] = "corrupted"
    cases["missing.npz"] = "cannot read"
    for name, message in cases.items():
        with pytest.raises(ModelFileError, match=message) as info:
            load_model(tmp_path / name)
        assert name in str(info.value)


def test_save_and_load_through_file_objects(tmp_path, model):
    """A binary file object in and out: the .blend packing needs no temporary file."""
    small = model.truncate({"dof": 30})
    buffer = io.BytesIO()
    small.save(buffer)
    small.save(tmp_path / "model.npz")
    assert buffer.getvalue() == (tmp_path / "model.npz").read_bytes()
    buffer.seek(0)
    loaded = load_model(buffer)
    assert loaded.ranks == small.ranks and np.array_equal(loaded.core, small.core)
    with open(tmp_path / "model.npz", "rb") as f:
        assert np.array_equal(load_model(f).core, small.core)
    assert not buffer.closed


def test_failed_saves_name_the_path_and_change_nothing(tmp_path, monkeypatch, model):
    existing = tmp_path / "kept.npz"
    existing.write_bytes(b"the previous model")
    (tmp_path / "a_file").write_bytes(b"")
    targets = {tmp_path / "missing" / "model.npz": "does not exist",
               tmp_path / "a_file" / "model.npz": "is a file"}
    for path, reason in targets.items():
        with pytest.raises(FileWriteError, match=reason) as info:
            model.save(path)
        assert str(path) in str(info.value)

    def full_device(file, array, *args, **kwargs):
        file.write(b"\0" * 4096)  # part of the archive reached the disk
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np.lib.format, "write_array", full_device)
    with pytest.raises(FileWriteError, match="No space left") as info:
        model.save(existing)
    assert isinstance(info.value, MotionTensorError) and info.value.errno == errno.ENOSPC
    assert str(existing) in str(info.value)
    assert existing.read_bytes() == b"the previous model"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "kept.npz"]  # no temporary file


def test_truncated_model_bytes_raise_a_model_file_error_naming_the_source(tmp_path, model):
    buffer = io.BytesIO()
    model.truncate({"dof": 10}).save(buffer)
    raw = buffer.getvalue()
    for cut in (len(raw) // 2, len(raw) - 10, 100):
        with pytest.raises(ModelFileError, match="not a readable") as info:
            load_model(io.BytesIO(raw[:cut]))
        assert "<BytesIO>" in str(info.value)
    (tmp_path / "cut.npz").write_bytes(raw[: len(raw) // 2])
    with open(tmp_path / "cut.npz", "rb") as f, pytest.raises(ModelFileError, match="cut.npz"):
        load_model(f)
    with open(tmp_path / "cut.npz", "r", encoding="latin-1") as f, pytest.raises(ModelFileError, match="binary"):
        load_model(f)


def test_a_preparation_reads_back_from_what_model_files_store():
    from motion_tensor.tensor import Preparation
    warped = Preparation(align="dtw", features=("L:left_foot", "R:right_foot"), group_size=None, repair_glitches=True,
                         references="auto")
    assert warped.to_dict() == {"align": "dtw", "features": ["L:left_foot", "R:right_foot"], "group_size": None,
                                "repair_glitches": True, "references": "auto"}
    assert Preparation.from_dict(json.loads(json.dumps(warped.to_dict()))) == warped
    # written before the group size, glitch repair and references per style were recorded: unit-scaled
    # 3-vectors, nothing repaired, one reference
    assert Preparation.from_dict({"align": "dtw", "features": "grabbing"}) == \
        Preparation(align="dtw", features="grabbing", group_size=3, repair_glitches=False, references="one")
    assert Preparation.from_dict({"align": None, "features": "full"}).to_dict() == \
        {"align": None, "features": "full", "repair_glitches": False}


def test_weights_take_one_form_in_and_out_of_a_synthesis(tensor):
    model = MotionModel(tensor)
    given = {"actor": {tensor.labels["actor"][0]: 0.25, tensor.labels["actor"][1]: 0.75}}
    weights = model.synthesize(given).metadata["weights"]   # every mode, every label, modes left out at their mean
    assert list(weights) == list(tensor.natural_modes)
    assert weights["actor"] == {label: given["actor"].get(label, 0.0) for label in tensor.labels["actor"]}
    assert all(len(weights[m]) == len(tensor.labels[m]) for m in tensor.natural_modes)
    for row, again in zip(model.weight_rows(given), model.weight_rows(weights)):
        np.testing.assert_array_equal(row, again)
    np.testing.assert_array_equal(model.synthesize(weights).rotations, model.synthesize(given).rotations)
