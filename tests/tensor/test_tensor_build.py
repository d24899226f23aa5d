"""Tensor construction from labelled motions (synthetic set with known ground truth)."""

import numpy as np
import pytest

from motion_tensor import load, load_many
from motion_tensor.errors import MissingCellsError, MotionTensorError
from motion_tensor.formats.bvh import save_bvh
from motion_tensor.synthetic import synthetic_motions
from motion_tensor.tensor import MotionModel, build_tensor
from motion_tensor.tensor.metrics import e_mot, rotation_errors
from tolerances import EPS, angle_tolerance

# The Euler codec's round trip (angles <-> quaternions, the ASF axis frames C^-1 L C: a few
# quaternion products of four terms each) moves quaternion components by at most 16 EPS.
CODEC_ROUNDING = 16 * EPS


@pytest.fixture(scope="module")
def motions():
    return synthetic_motions(n_actors=3, n_styles=2, n_repetitions=2, n_frames=40)


def test_quaternion_tensor_has_hdm05_dofs_and_sorted_labels(motions):
    tensor = build_tensor(motions, align=None)
    assert tensor.modes == ("frame", "dof", "actor", "style", "repetition")
    assert tensor.data.shape == (40, 119, 3, 2, 2)
    assert tensor.labels == {"actor": ["A1", "A2", "A3"], "style": ["deposit", "grab"],
                             "repetition": [1, 2]}
    assert tensor.dof_names[:4] == ["root.qw", "root.qx", "root.qy", "root.qz"]
    assert tensor.dof_names[-3:] == ["root.Xposition", "root.Yposition", "root.Zposition"]
    assert not any(name.startswith(("lhipjoint", "rhipjoint")) for name in tensor.dof_names)


def test_every_cell_turns_back_into_its_motion(motions):
    for representation in ("quaternion", "euler"):
        tensor = build_tensor(motions, align=None, representation=representation)
        for original in motions:
            cell = tensor.motion(original.labels)
            assert cell.labels == original.labels and cell.name == original.name
            assert cell.skeleton is original.skeleton
            assert e_mot(original, cell) <= angle_tolerance(CODEC_ROUNDING)
            scale = np.max(np.abs(original.root_translation))
            assert np.allclose(cell.root_translation, original.root_translation, rtol=0, atol=2 * EPS * scale)
            # forward kinematics carries each joint's rotation error down the chain: at most one
            # codec rounding (twice: the original's FK rounds too) per joint, times the reach
            positions = original.positions()
            reach = np.max(np.abs(positions))
            tolerance = 2 * original.skeleton.n_joints * CODEC_ROUNDING * reach
            assert np.allclose(cell.positions(), positions, rtol=0, atol=tolerance)


def test_euler_tensor_holds_the_62_file_dofs_continuous_in_time(motions):
    tensor = build_tensor(motions, align=None, representation="euler")
    assert tensor.data.shape[1] == 62
    assert tensor.dof_names[3:6] == ["root.Xrotation", "root.Yrotation", "root.Zrotation"]
    assert np.max(np.abs(np.diff(tensor.data, axis=0))) < np.pi / 2


def test_quaternion_signs_follow_the_reference_per_joint_and_frame(motions):
    flipped = [m.copy(rotations=-m.rotations) if i % 2 else m for i, m in enumerate(motions)]
    tensor = build_tensor(flipped, align=None)
    quats = tensor.frames_dofs()[:, :116].reshape(40, 29, 4, -1)
    reference = tensor.cell_data(motions[0].labels)[:, :116].reshape(40, 29, 4)
    assert np.all(np.einsum("fjc,fjcn->fjn", reference, quats) >= 0)
    assert np.all(np.sum(reference[1:] * reference[:-1], axis=-1) >= 0)  # continuous in time


def test_data_layout_flattens_frames_major(motions):
    tensor = build_tensor(motions, align=None, layout="data")
    frame_dof = build_tensor(motions, align=None)
    assert tensor.modes == ("data", "actor", "style", "repetition")
    assert np.array_equal(tensor.data.reshape(40, 119, 3, 2, 2), frame_dof.data)
    assert e_mot(tensor.motion((1, 0, 1)), frame_dof.motion((1, 0, 1))) <= angle_tolerance(EPS)


def test_single_valued_modes_are_kept_and_may_be_left_out_of_cells(motions):
    one_style = [m for m in motions if m.labels["style"] == "grab"]
    tensor = build_tensor(one_style, align=None)
    assert tensor.data.shape == (40, 119, 3, 1, 2)
    assert tensor.motion({"actor": "A2", "repetition": 2}).name == "SYN_A2_grab_2"
    assert MotionModel(tensor).ranks["style"] == 1


def test_missing_cells_are_listed_or_imputed(motions):
    kept = [m for m in motions if (m.labels["actor"], m.labels["repetition"]) != ("A2", 1)]
    with pytest.raises(MissingCellsError, match="2 of 12 grid cells have no motion") as info:
        build_tensor(kept, align=None, takes="all")
    assert "'actor': 'A2'" in str(info.value) and "fill='impute'" in str(info.value)
    assert info.value.n_cells == 12 and info.value.missing_cells == [
        {"actor": "A2", "style": style, "repetition": 1} for style in ("deposit", "grab")]
    assert info.value.advice not in info.value.message      # an interface can give its own
    tensor = build_tensor(kept, align=None, fill="impute", takes="all")
    assert tensor.observed.sum() == 10 and not tensor.observed[1, 0, 0]
    assert tensor.motion({"actor": "A2", "style": "grab", "repetition": 1}).metadata["imputed"]


def test_bad_input_is_rejected_with_reasons(motions):
    with pytest.raises(MotionTensorError, match="both have labels"):
        build_tensor(motions + [motions[0].copy(name="again")], align=None)
    unlabelled = motions[0].copy(labels={"actor": "A1"})
    with pytest.raises(MotionTensorError, match="lack labels"):
        build_tensor([unlabelled] + motions[1:], align=None)
    with pytest.raises(MotionTensorError, match="equal lengths"):
        build_tensor([motions[0][:30]] + motions[1:], align=None)
    with pytest.raises(MotionTensorError, match="representation"):
        build_tensor(motions, align=None, representation="matrix")
    with pytest.raises(MotionTensorError, match="reference clip"):
        build_tensor(motions, align=None, reference="nope")


def test_alignment_step_is_injectable_and_sees_the_reference(motions):
    seen = {}

    def align(clips, reference):
        seen["reference"] = reference
        return [c[:25] for c in clips]

    tensor = build_tensor(motions, align=align, reference=motions[5].name)
    assert seen["reference"] == 5 and tensor.n_frames == 25
    assert tensor.reference["name"] == motions[5].name


def test_a_clip_exported_by_our_bvh_writer_builds_with_its_amc_originals(mocap_dir, tmp_path):
    folder = mocap_dir / "hdm05" / "cut_amc" / "grabHighR"
    clips = [m for m in load_many(folder) if m.labels["repetition"] <= 3][:6]
    save_bvh(clips[1], tmp_path / f"{clips[1].name}.bvh")
    exported = load(tmp_path / f"{clips[1].name}.bvh").copy(labels=clips[1].labels)
    # the same joints, parents and rotating joints; BVH channel orders differ from the ASF dofs
    assert clips[0].skeleton.layout_differences(exported.skeleton) == []
    mixed = build_tensor([clips[0], exported] + clips[2:])
    originals = build_tensor(clips)
    cell = originals.cell_index({mode: clips[1].labels[mode] for mode in originals.natural_modes})
    # The file rounds each of a joint's (up to 3) angles to 1e-8 degrees and lengths to 1e-9 m;
    # the orientation filter and the warp average frames with positive weights, which adds nothing.
    assert rotation_errors(mixed.motion(cell), originals.motion(cell)).max() <= 3 * 0.5e-8
    root = np.abs(mixed.motion(cell).root_translation - originals.motion(cell).root_translation)
    assert root.max() <= 2 * 0.5e-9        # the first frame's position is subtracted: two roundings
    assert "retargeted" not in mixed.reference
    # Euler angles need the reference's channels: by default the clip is retargeted onto them ...
    euler = build_tensor([clips[0], exported] + clips[2:], representation="euler")
    assert euler.reference["retargeted"] == {exported.name: "root"}
    assert euler.motion(cell).skeleton is clips[0].skeleton
    # ... and without retargeting it is refused, naming every difference
    with pytest.raises(MotionTensorError) as info:
        build_tensor([clips[0], exported] + clips[2:], representation="euler", retarget=False)
    for line in clips[0].skeleton.layout_differences(exported.skeleton, channels=True):
        assert line in str(info.value)
    assert "quaternion representation" in str(info.value)


def test_clips_at_another_rate_than_the_references_are_resampled_to_it(mocap_dir):
    from motion_tensor.preprocess import resample
    folder = mocap_dir / "hdm05" / "cut_amc" / "grabHighR"
    clips = [m for m in load_many(folder) if m.labels["repetition"] <= 3][:6]
    # one take keyed at a scene's 24 fps beside the 120 Hz captures
    keyed = resample(clips[1], fps=24.0)
    mixed = build_tensor([clips[0], keyed] + clips[2:])
    assert mixed.reference["source_fps"] == clips[0].fps
    originals = build_tensor(clips)
    cell = originals.cell_index({mode: clips[1].labels[mode] for mode in originals.natural_modes})
    # the same take, sampled five times more coarsely before the warp: close, not equal
    assert 0.0 < e_mot(mixed.motion(cell), originals.motion(cell)) < 5.0
    with pytest.raises(MotionTensorError, match="resample first"):
        from motion_tensor.warping.align import align_motions
        align_motions([clips[0], keyed])


def test_a_derived_tensor_changes_only_what_it_names(motions):
    tensor = build_tensor(motions, align=None)
    other = tensor.replace(fps=60.0)
    assert other.fps == 60.0 and other.data is tensor.data and other.labels == tensor.labels
    assert other.reference == tensor.reference and other.warp_times is tensor.warp_times
    with pytest.raises(MotionTensorError, match="no field"):
        tensor.replace(frames=3)
    rest = tensor.subset(2, np.array([False, True]))   # repetition 2 only
    assert rest.labels["repetition"] == [2] and rest.grid_shape == (3, 2, 1)
    np.testing.assert_array_equal(rest.cell_data((1, 0, 0)), tensor.cell_data((1, 0, 1)))
    assert rest.names[1, 0, 0] == tensor.names[1, 0, 1] and rest.warp_times.shape[-1] == 1
