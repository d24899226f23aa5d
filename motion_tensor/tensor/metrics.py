"""Reconstruction errors, memory cost and the PCA baseline of Krüger et al. (2008), §4.3-4.4.

The paper's error of a motion of ``F`` frames is the mean, over frames and
the ``m`` joints that rotate, of the rotation angle between original and
reconstructed joint rotations (§4.3),

    E_mot = 1 / (F m) sum_{f=1..F} sum_{j=1..m} 2 arccos |<q_org(f, j), q_rec(f, j)>|   (degrees),

with reconstructed quaternions normalised and the dot product clamped to
[0, 1].  The ``m`` joints are those the quaternion representation encodes,
:meth:`~motion_tensor.skeleton.Skeleton.rotating_joints`: for an ASF skeleton
the joints whose ``dof`` line has rotations (29 of HDM05's 31: all but
``lhipjoint`` and ``rhipjoint``), for a BVH the joints with rotation
channels.  A joint without rotational DOFs is the identity in every motion
and in every reconstruction; counting it would lower every error by ``m / J``.
``E_total`` averages ``E_mot`` over a set of motions.  Every E_mot and
E_total of the package (:func:`e_mot` on Motions, :func:`tensor_rotation_errors`
behind :meth:`MotionModel.e_total <motion_tensor.tensor.MotionModel.e_total>`,
the report, the ratings and the benchmarks) uses this definition; arrays
given without a skeleton are averaged over all the joints they hold.  The memory a
Tucker model needs relative to the full tensor is

    memory % = 100 (prod r_i + sum n_i r_i) / prod n_i.

Examples
--------
>>> round(memory_percent((7140, 5, 4, 3), (60, 5, 4, 3)), 4)
100.852
>>> round(memory_percent((95, 119, 5, 4, 3), (26, 91, 5, 4, 3)), 4)
22.8968
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import MotionTensorError
from ..rotations import align_signs, quat_normalize
from ..skeleton import Motion
from .build import MotionTensor
from .representation import Representation
from .decomposition import leading_left_singular_vectors, single_blas_thread

__all__ = [
    "memory_percent", "rotation_errors", "e_mot", "e_total", "per_joint_error", "per_frame_error",
    "euler_error", "pca_baseline", "pca_reconstructions", "pca_curve", "pca_memory_percent",
    "tensor_rotation_errors",
]


def memory_percent(shape: Sequence[int], ranks: Sequence[int]) -> float:
    """Storage of a Tucker model (core + factors) as a percentage of the full tensor.

    Parameters
    ----------
    shape : sequence of int
        Tensor sizes ``n_i``.
    ranks : sequence of int
        Core sizes ``r_i``.

    Returns
    -------
    float
        ``100 (prod r_i + sum n_i r_i) / prod n_i`` (Krüger et al. 2008, Table 1).
    """
    shape = np.asarray(shape, dtype=float)
    ranks = np.asarray(ranks, dtype=float)
    if shape.shape != ranks.shape or shape.ndim != 1:
        raise MotionTensorError(f"memory_percent needs one rank per mode, got shape {tuple(shape)} "
                                f"and ranks {tuple(ranks)}")
    return float(100.0 * (np.prod(ranks) + np.dot(shape, ranks)) / np.prod(shape))


def _rotations_and_joints(motion) -> tuple[np.ndarray, np.ndarray | None]:
    if isinstance(motion, Motion):
        return motion.rotations, motion.skeleton.rotating_joints()
    return np.asarray(motion, dtype=float), None


def rotation_errors(original, reconstruction) -> np.ndarray:
    """Per frame and joint rotation angle in degrees between two motions, ``(..., F, J)``.

    ``original`` and ``reconstruction`` are Motions (only joints with
    rotation channels are compared: DOF-less joints are identity in both) or
    arrays of w-first quaternions ``(..., F, J, 4)``.  The reconstruction is
    normalised and the absolute dot product clamped to [0, 1].

    The angle ``2 arccos |<a, b>|`` is evaluated as ``4 atan2(|a - b|, |a + b|)``
    (``b`` sign-aligned to ``a``), the same value without arccos' loss of
    precision near zero: an exact reconstruction scores ~1e-14 degrees, not
    the ~1e-6 that rounding in the dot product would give.
    """
    q_org, joints = _rotations_and_joints(original)
    q_rec, _ = _rotations_and_joints(reconstruction)
    if q_org.shape[-3:] != q_rec.shape[-3:]:
        raise MotionTensorError(f"cannot compare motions of shapes {q_org.shape} and {q_rec.shape}: "
                                "frames and joints must agree")
    if joints is not None:
        q_org, q_rec = q_org[..., joints, :], q_rec[..., joints, :]
    a = quat_normalize(q_org)
    b = align_signs(quat_normalize(q_rec), a)
    return np.degrees(4.0 * np.arctan2(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1)))


def e_mot(original, reconstruction) -> float | np.ndarray:
    """The paper's motion error E_mot in degrees (mean over frames and joints).

    Arrays with leading axes give one value per leading index.
    """
    errors = rotation_errors(original, reconstruction).mean(axis=(-2, -1))
    return float(errors) if np.ndim(errors) == 0 else errors


def e_total(originals, reconstructions) -> float:
    """Mean E_mot over a set: sequences of Motions or stacked arrays ``(M, F, J, 4)``."""
    if isinstance(originals, np.ndarray) or isinstance(reconstructions, np.ndarray):
        return float(np.mean(e_mot(originals, reconstructions)))
    originals, reconstructions = list(originals), list(reconstructions)
    if len(originals) != len(reconstructions) or not originals:
        raise MotionTensorError(f"e_total needs two equally long, non-empty sets, got "
                                f"{len(originals)} and {len(reconstructions)} motions")
    return float(np.mean([e_mot(o, r) for o, r in zip(originals, reconstructions)]))


def per_joint_error(original, reconstruction) -> np.ndarray:
    """Mean rotation error per joint in degrees, ``(J,)`` (rotating joints only for Motions)."""
    return rotation_errors(original, reconstruction).mean(axis=-2)


def per_frame_error(original, reconstruction) -> np.ndarray:
    """Mean rotation error per frame in degrees, ``(F,)``."""
    return rotation_errors(original, reconstruction).mean(axis=-1)


def euler_error(original: Motion, reconstruction: Motion) -> float:
    """Mean absolute Euler-angle error in degrees over frames and the file's rotation DOFs (§4.4).

    Both motions are expressed in the file's DOFs (ASF: angles of
    ``C^-1 L C`` about fixed axes in dof order; BVH: channel order) and each
    difference is wrapped to (-180, 180].
    """
    codec = Representation(original.skeleton, "euler")
    difference = codec.encode(original)[:, 3:] - codec.encode(reconstruction)[:, 3:]
    wrapped = (difference + np.pi) % (2 * np.pi) - np.pi
    return float(np.degrees(np.abs(wrapped)).mean())


def tensor_rotation_errors(tensor: MotionTensor, reconstruction: np.ndarray) -> np.ndarray:
    """E_mot of every cell of ``tensor`` against an array in the tensor's layout, grid-shaped, degrees.

    Over the joints the tensor encodes (its skeleton's rotating joints), as
    :func:`e_mot` on the cells' Motions.
    """
    joints = tensor.codec.joints
    return e_mot(tensor.all_rotations()[..., joints, :],
                 tensor.all_rotations(reconstruction)[..., joints, :])


def _dof_matrix(tensor: MotionTensor) -> np.ndarray:
    """The DOF x (frames * motions) matrix of the paper's PCA (119 x 2280 for 95 frames, 24 motions)."""
    return tensor.frames_dofs().reshape(tensor.n_frames, tensor.n_dofs, -1) \
        .transpose(1, 0, 2).reshape(tensor.n_dofs, -1)


def pca_baseline(tensor: MotionTensor, k: int, centered: bool = False,
                 return_reconstruction: bool = False):
    """E_total of reconstructing every motion from ``k`` principal components of its poses (§4.4).

    The columns of the DOF x (frames * motions) matrix are the tensor's
    poses; they are projected on its ``k`` leading left singular vectors,
    after subtracting the mean pose when ``centered``.  Uncentred PCA is
    exactly the HOSVD truncated in the DOF mode alone.

    Parameters
    ----------
    tensor : MotionTensor
        Layout ``"frame_dof"`` or ``"data"``; poses are taken per frame.
    k : int
        Components, ``1 <= k <= D``.
    centered : bool
    return_reconstruction : bool
        Also return the reconstructed tensor data (in the tensor's layout).

    Returns
    -------
    float or (float, ndarray)
        E_total in degrees over the tensor's cells.

    See Also
    --------
    pca_curve : E_total for many ``k`` from one decomposition.
    """
    (_, data), = pca_reconstructions(tensor, [k], centered)
    error = float(np.mean(tensor_rotation_errors(tensor, data)))
    return (error, data) if return_reconstruction else error


def pca_reconstructions(tensor: MotionTensor, ks: Sequence[int], centered: bool = False):
    """Yield ``(k, data)``: the tensor reconstructed from ``k`` principal components, for each of ``ks``.

    One decomposition serves every ``k``: the ``k`` leading singular vectors
    are the first columns of the ``max(ks)`` leading ones, and so are the
    coefficients of the projection.
    """
    matrix = _dof_matrix(tensor)
    ks = list(ks)
    bad = [k for k in ks if int(k) != k or not 1 <= k <= min(matrix.shape)]
    if bad or not ks:
        raise MotionTensorError(f"PCA needs 1 <= k <= {min(matrix.shape)} components, got {bad or ks!r}")
    ks = [int(k) for k in ks]
    mean = matrix.mean(axis=1, keepdims=True) if centered else np.zeros((matrix.shape[0], 1))
    with single_blas_thread():  # one BLAS pool and thread, as for the tensor model (see decomposition)
        components = leading_left_singular_vectors(matrix - mean, max(ks))[0]
        coefficients = components.T @ (matrix - mean)
    for k in ks:
        with single_blas_thread():
            approx = mean + components[:, :k] @ coefficients[:k]
        shaped = approx.reshape(tensor.n_dofs, tensor.n_frames, *tensor.grid_shape).swapaxes(0, 1)
        yield k, (shaped if tensor.layout == "frame_dof" else shaped.reshape(tensor.data.shape))


def pca_curve(tensor: MotionTensor, ks: Sequence[int] | None = None, centered: bool = False) -> list[float]:
    """E_total (degrees) of the PCA baseline for each ``k`` of ``ks`` (default ``1..D``).

    Equal to ``[pca_baseline(tensor, k, centered) for k in ks]``, with one
    decomposition instead of one per ``k``.
    """
    ks = range(1, tensor.n_dofs + 1) if ks is None else ks
    return [float(np.mean(tensor_rotation_errors(tensor, data)))
            for _, data in pca_reconstructions(tensor, ks, centered)]


def pca_memory_percent(tensor: MotionTensor, k: int, centered: bool = False) -> float:
    """Storage of a k-component PCA (components, coefficients, mean) relative to the full tensor, %."""
    n_dofs, n_columns = tensor.n_dofs, tensor.n_frames * tensor.n_motions
    stored = k * (n_dofs + n_columns) + (n_dofs if centered else 0)
    return 100.0 * stored / (n_dofs * n_columns)
