"""The quaternion conventions and array algebra of motion_tensor.rotations."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from motion_tensor import rotations as rot
from tolerances import EPS, orthonormality_tolerance


@pytest.fixture
def rng():
    return np.random.default_rng(7)


def random_quats(rng, shape):
    return rot.quat_normalize(rng.normal(size=shape + (4,)))


def test_scipy_round_trip_keeps_w_first(rng):
    q = random_quats(rng, (5, 3))
    back = rot.from_scipy(rot.to_scipy(q), (5, 3))
    assert np.allclose(rot.align_signs(back, q), q)
    assert np.allclose(rot.to_scipy(rot.IDENTITY).as_quat(), [0, 0, 0, 1])


def test_multiply_and_apply_match_scipy(rng):
    a, b = random_quats(rng, (50,)), random_quats(rng, (50,))
    v = rng.normal(size=(50, 3))
    expected = (rot.to_scipy(a) * rot.to_scipy(b)).apply(v)
    assert np.allclose(rot.quat_apply(rot.quat_multiply(a, b), v), expected)
    assert np.allclose(rot.quat_to_matrix(a), rot.to_scipy(a).as_matrix())
    assert np.allclose(rot.align_signs(rot.matrix_to_quat(rot.quat_to_matrix(a)), a), a)


@pytest.mark.parametrize("seq", ["xyz", "ZXY", "zyx", "YXZ", "x", "yz"])
def test_euler_matches_scipy(rng, seq):
    angles = rng.uniform(-400, 400, size=(20, len(seq)))
    q = rot.euler_to_quat(angles, seq, degrees=True)
    expected = rot.from_scipy(Rotation.from_euler(seq, angles, degrees=True))
    assert np.allclose(rot.align_signs(q, expected), expected)


def test_log_exp_inverse_and_small_angles(rng):
    q = random_quats(rng, (100,))
    assert np.allclose(rot.align_signs(rot.quat_exp(rot.quat_log(q)), q), q)
    tiny = rot.quat_exp(np.array([1e-14, 0, 0]))
    assert np.allclose(rot.quat_log(tiny), [1e-14, 0, 0], atol=1e-20)
    assert np.allclose(2 * np.linalg.norm(rot.quat_log(q), axis=-1),
                       rot.to_scipy(q).magnitude())


def test_slerp_endpoints_midpoint_and_continuity(rng):
    a, b = random_quats(rng, (10,)), random_quats(rng, (10,))
    assert np.allclose(rot.align_signs(rot.quat_slerp(a, b, 0.0), a), a)
    assert np.allclose(rot.align_signs(rot.quat_slerp(a, b, 1.0), b), b)
    mid = rot.quat_slerp(a, b, 0.5)
    assert np.allclose(rot.quat_angle(a, mid), rot.quat_angle(mid, b))
    flipped = rot.make_continuous(np.stack([a[0], -a[0], a[0]]))
    assert np.all(np.sum(flipped[1:] * flipped[:-1], axis=-1) > 0)


def test_mean_of_a_quaternion_and_its_negation_is_itself(rng):
    q = random_quats(rng, (1,))[0]
    assert np.allclose(rot.align_signs(rot.quat_mean(np.stack([q, -q, q])), q), q)


def test_nearest_rotation_of_a_mirrored_bone_is_a_rotation(rng):
    """A matrix with a negative determinant (a bone scaled by -1) gives the nearest *rotation*:
    ``U Vᵀ`` alone would return a reflection (issue 25: Rigify's solver did)."""
    turns = rot.quat_to_matrix(random_quats(rng, (20,)))
    stretched = turns * rng.uniform(0.5, 2.0, size=(20, 1, 3))  # scaled along each bone axis
    mirrored = stretched @ np.diag([1.0, 1.0, -1.0])
    for matrices in (stretched, mirrored):
        nearest = rot.nearest_rotation(matrices)
        assert np.allclose(np.linalg.det(nearest), 1.0)
        gram = np.swapaxes(nearest, -1, -2) @ nearest
        assert np.abs(gram - np.eye(3)).max() <= orthonormality_tolerance(3)
    # A rotation that only stretches along its own axes is its own nearest rotation ...
    scaled = turns @ np.diag([0.5, 1.0, 2.0])
    assert np.allclose(rot.nearest_rotation(scaled), turns)
    # ... and no rotation is nearer to a mirrored one than the one nearest_rotation gives
    others = rot.quat_to_matrix(random_quats(rng, (200,)))
    for matrix, nearest in zip(mirrored[:3], rot.nearest_rotation(mirrored[:3])):
        best = np.linalg.norm(nearest - matrix)
        assert all(np.linalg.norm(other - matrix) >= best - 16 * EPS * np.linalg.norm(matrix) for other in others)


def test_swing_between_turns_directions_the_shortest_way(rng):
    a, b = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    q = rot.swing_between(a, b)
    unit = b / np.linalg.norm(b, axis=-1, keepdims=True)
    assert np.allclose(rot.quat_apply(q, a / np.linalg.norm(a, axis=-1, keepdims=True)), unit)
    # the shortest way: the rotation axis is perpendicular to both, the angle the one between them
    cosine = np.sum(a * b, -1) / np.linalg.norm(a, axis=-1) / np.linalg.norm(b, axis=-1)
    assert np.allclose(rot.quat_angle(q, rot.IDENTITY), np.arccos(cosine))
    assert np.allclose(np.sum(q[:, 1:] * a, -1), 0.0) and np.allclose(np.sum(q[:, 1:] * b, -1), 0.0)
    # opposite directions turn half a turn about the fallback axis made perpendicular to a, or some axis
    x, fallback = np.array([1.0, 0.0, 0.0]), np.array([0.3, 0.0, 1.0])
    half = rot.swing_between(x, -2.0 * x, fallback)
    assert np.allclose(half, [0.0, 0.0, 0.0, 1.0])
    for direction in (x, np.ones(3) / np.sqrt(3.0)):
        some = rot.swing_between(direction, -direction)
        assert np.allclose(rot.quat_apply(some, direction), -direction)
    assert np.allclose(rot.swing_between(np.zeros(3), x), rot.IDENTITY)
