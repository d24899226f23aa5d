"""E_mot, E_total, breakdowns, Euler error and memory percentages."""

import numpy as np
import pytest

from motion_tensor.errors import MotionTensorError
from motion_tensor.rotations import euler_to_quat, quat_conjugate, quat_multiply
from motion_tensor.synthetic import synthetic_motions
from motion_tensor.tensor import MotionModel, build_tensor
from motion_tensor.tensor.metrics import (e_mot, e_total, euler_error, memory_percent,
                                          per_frame_error, per_joint_error, rotation_errors)
from tolerances import EPS, angle_tolerance


def test_memory_percent_reproduces_table_1_of_the_paper():
    assert round(memory_percent((7140, 5, 4, 3), (60, 5, 4, 3)), 4) == 100.8520
    assert round(memory_percent((95, 119, 5, 4, 3), (26, 91, 5, 4, 3)), 4) == 22.8968
    with pytest.raises(MotionTensorError):
        memory_percent((3, 4), (3,))


def test_e_mot_is_the_mean_rotation_angle_in_degrees():
    rng = np.random.default_rng(0)
    q = euler_to_quat(rng.uniform(-3, 3, (10, 4, 3)), "xyz")
    angles = rng.uniform(0, 40, (10, 4))
    about_x = euler_to_quat(np.stack([np.radians(angles), 0 * angles, 0 * angles], -1), "xyz")
    rotated = quat_multiply(q, about_x)
    assert np.isclose(e_mot(q, rotated), angles.mean())
    # sign and scale of the reconstruction do not matter: it is normalised, |dot| taken
    assert np.isclose(e_mot(q, -3.0 * rotated), angles.mean())
    assert np.allclose(per_joint_error(q, rotated), angles.mean(axis=0))
    assert np.allclose(per_frame_error(q, rotated), angles.mean(axis=1))
    assert e_mot(q, q * (1 + 1e-15)) == pytest.approx(0.0, abs=1e-5)  # the clamp keeps arccos finite
    stacked = np.stack([q, q])
    assert np.allclose(e_mot(stacked, np.stack([q, rotated])), [0.0, angles.mean()], atol=1e-5)
    assert np.isclose(e_total(stacked, np.stack([q, rotated])), angles.mean() / 2, atol=1e-5)


def test_e_mot_is_the_papers_formula_on_unnormalised_reconstructions():
    """E_mot = mean over frames and joints of 2 arccos |<q_org, q_rec / |q_rec|>| in degrees, clamped."""
    rng = np.random.default_rng(4)
    original = rng.standard_normal((30, 7, 4))
    original /= np.linalg.norm(original, axis=-1, keepdims=True)
    reconstruction = 2.5 * original + 0.3 * rng.standard_normal(original.shape)  # model output, not unit
    unit = reconstruction / np.linalg.norm(reconstruction, axis=-1, keepdims=True)
    dots = np.clip(np.abs(np.sum(original * unit, axis=-1)), 0.0, 1.0)
    paper = np.degrees(2.0 * np.arccos(dots))
    # the dot product of normalised quaternions rounds by a few EPS (say 8), which arccos
    # amplifies by 1 / sin(angle / 2); E_mot's own evaluation adds its rounding
    amplified = np.degrees(2 * 8 * EPS / np.sqrt(np.maximum(1.0 - dots ** 2, EPS)))
    bound = amplified + angle_tolerance(0.0)
    assert np.all(np.abs(per_joint_error(original, reconstruction) - paper.mean(axis=0)) <= bound.mean(axis=0))
    assert abs(e_mot(original, reconstruction) - paper.mean()) <= bound.mean()
    assert 1.0 < e_mot(original, reconstruction) < 60.0  # a real difference, not the degenerate case


def test_motion_errors_skip_joints_without_dofs():
    motion = synthetic_motions(n_actors=1, n_styles=1, n_repetitions=1)[0]
    other = motion.copy(rotations=motion.rotations.copy())
    hip = motion.skeleton.index("lhipjoint")
    other.rotations[:, motion.skeleton.index("lfemur")] = quat_multiply(
        other.rotations[:, motion.skeleton.index("lfemur")], euler_to_quat([0.5, 0, 0], "xyz"))
    errors = rotation_errors(motion, other)
    assert errors.shape == (motion.n_frames, 29)
    assert np.isclose(e_mot(motion, other), np.degrees(0.5) / 29)
    assert hip not in motion.skeleton.rotating_joints()
    assert np.isclose(e_total([motion, motion], [motion, other]), np.degrees(0.5) / 58)
    with pytest.raises(MotionTensorError):
        e_total([motion], [])


def test_model_cell_errors_are_e_mot_of_the_cells_motions():
    # one definition: E_total's cells average over the 29 rotating joints, as e_mot on Motions
    tensor = build_tensor(synthetic_motions(n_actors=2, n_styles=2, n_repetitions=2))
    truncated = MotionModel(tensor).truncate({"dof": 20, "frame": 10})
    cells = tensor.cells()
    expected = [e_mot(tensor.motion(cell), truncated.reconstruct(cell)) for cell in cells]
    errors = truncated.cell_errors()
    assert np.allclose([errors[cell] for cell in cells], expected, rtol=1e-12, atol=0)
    assert truncated.e_total() == pytest.approx(np.mean(expected), rel=1e-12)
    # averaged over all 31 joints, the two hip joints without DOFs (error 0) would dilute it
    all_joints = e_mot(tensor.all_rotations(), tensor.all_rotations(truncated.reconstruction()))
    assert np.allclose(all_joints, errors * 29 / 31, rtol=1e-12, atol=0)
    assert errors.min() > 0


def test_euler_error_measures_the_file_dofs():
    motion = synthetic_motions(n_actors=1, n_styles=1, n_repetitions=1)[0]
    assert euler_error(motion, motion) == pytest.approx(0.0, abs=1e-9)
    other = motion.copy(rotations=motion.rotations.copy())
    knee = motion.skeleton.index("ltibia")  # one DOF (rx) about the joint's axis frame
    c = motion.skeleton.axis_rotations[knee]
    bend = quat_multiply(quat_multiply(c, euler_to_quat([np.radians(6.2), 0, 0], "xyz")),
                         quat_conjugate(c))
    other.rotations[:, knee] = quat_multiply(other.rotations[:, knee], bend)
    assert euler_error(motion, other) == pytest.approx(6.2 / 59, rel=1e-6)
