"""Rounding-error bounds for the numerical tests, derived from the data under test.

Each bound is float64 rounding (``EPS``) times the problem's scale (norms of
the data) times its conditioning (the spectral gap at a truncation rank), so
it holds for any BLAS kernel, thread count and summation order instead of
the one CPU a test was written on.  Where two algorithms agree only up to
the conditioning of a subspace, the tests compare what is well defined (the
projection, the residual norm) against these bounds.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from motion_tensor.tensor.decomposition import full_ranks, unfold

EPS = np.finfo(float).eps

# LAPACK's own test suite passes an eigensolver or QR while ||Z^T Z - I|| and the scaled
# residual stay below THRESH * n * ulp, with THRESH = 20 (its sep.in, svd.in): the same here.
LAPACK_THRESHOLD = 20


def product_tolerance(abs_left: np.ndarray, abs_right: np.ndarray, terms: int) -> np.ndarray:
    """Elementwise bound on the difference of two computations of ``left @ right``.

    ``|fl(L R) - L R| <= terms * u * |L| |R|`` with ``u = EPS / 2`` whatever
    the summation order (Higham, Accuracy and Stability, §3.5); two
    computations differ by at most twice that.  ``|L| |R|`` is the product of
    the arguments, the absolute values of the factors.
    """
    return terms * EPS * (abs_left @ abs_right)


def orthonormality_tolerance(n_rows: int) -> float:
    """Bound on ``|F^T F - I|`` for an ``n_rows``-row factor from LAPACK's eigh or Householder QR."""
    return LAPACK_THRESHOLD * n_rows * EPS


def full_rank_tolerance(array: np.ndarray) -> float:
    """Bound on ``||multi_mode_dot(core, factors) - array||_F`` for a full-rank decomposition.

    Every mode applies and undoes an ``n_k``-row factor orthonormal to
    :func:`orthonormality_tolerance`, which also covers the ``sqrt(n_k) EPS``
    relative rounding of the products: the modes' allowances add, times
    ``||X||_F``.
    """
    return float(np.linalg.norm(array)) * sum(orthonormality_tolerance(n) for n in np.shape(array))


def eigen_residual_tolerance(shape: Sequence[int], scale: float) -> float:
    """Bound on the off-diagonal of ``U^T G U`` for computed eigenvectors of a Gram matrix of norm ``scale``.

    LAPACK's allowance for the scaled residual ``||G U - U L||``, summed over
    the modes whose products produced the core.
    """
    return LAPACK_THRESHOLD * sum(shape) * EPS * scale


def gram_error(matrix: np.ndarray, singular: np.ndarray | None = None) -> float:
    """Bound on the 2-norm of the rounding of a Gram matrix ``M M^T`` and of its eigendecomposition.

    Each entry sums ``m`` products (``m`` = columns), rounding like a random
    walk: ``sqrt(m) EPS ||M||_2^2`` (Higham's rule of thumb, §2.8); the
    eigensolver's backward error is of the same order.
    """
    singular = np.linalg.svd(matrix, compute_uv=False) if singular is None else singular
    return float(np.sqrt(matrix.shape[1]) * EPS * singular[0] ** 2)


def _gap(singular: np.ndarray, rank: int, power: int = 1) -> float:
    below = singular[rank] if rank < len(singular) else 0.0
    return float(singular[rank - 1] ** power - below ** power)


def projection_tolerance(matrix: np.ndarray, rank: int, singular: np.ndarray | None = None) -> float:
    """Max-abs bound on the difference of two computed projections ``U_k U_k^T M``, ``k = rank``.

    A Gram perturbation ``E`` couples ``u_i`` (``i <= k``) with ``u_j``
    (``j > k``) by ``E_ij / (s_i^2 - s_j^2)``, which enters the projection
    times ``s_i`` or ``s_j``: to first order the projection moves by at most
    ``||E||_2 s_k / (s_k^2 - s_{k+1}^2)``.  Where that gap is below the
    error, any computed projection still leaves at most
    ``r^2 + 2 (n - k) ||E||`` of ``||M||^2`` out (Weyl; ``r`` the exact
    residual), so two of them are within twice its root.  Two computations,
    plus the rounding of the product itself.  ``singular``: the matrix's
    singular values, if already known.
    """
    singular = np.linalg.svd(matrix, compute_uv=False) if singular is None else singular
    error = gram_error(matrix, singular)
    first_order = 2.0 * error * singular[rank - 1] / _gap(singular, rank, power=2)
    residual_squared = float(np.sum(singular[rank:] ** 2))
    any_projection = 2.0 * np.sqrt(residual_squared + 2 * (matrix.shape[0] - rank) * error)
    rounding = matrix.shape[0] * EPS * float(singular[0])
    return min(first_order, any_projection) + rounding


def residual_tolerance(matrix: np.ndarray, rank: int) -> float:
    """Bound on how far a computed ``||M - U_k U_k^T M||_F`` is from ``sqrt(sum_{j>k} s_j^2)``.

    The residual norm is the well-defined quantity of a truncation: a basis
    turned by ``theta`` (the Gram error over the gap of the squares) changes
    the squared residual only by ``theta^2 (s_k^2 - s_{k+1}^2)``; to that
    adds the rounding of the products (``n`` terms each, ``n`` = rows)
    relative to ``||M||_F``.
    """
    singular = np.linalg.svd(matrix, compute_uv=False)
    residual = float(np.sqrt(np.sum(singular[rank:] ** 2)))
    rounding = matrix.shape[0] * EPS * float(np.linalg.norm(matrix))
    turned_squared = gram_error(matrix, singular) ** 2 / _gap(singular, rank, power=2)
    return turned_squared / max(residual, rounding) + rounding


def truncation_tolerance(array: np.ndarray, ranks: Sequence[int]) -> float:
    """Max-abs bound on the difference of two computed truncated-HOSVD reconstructions of ``array``.

    The reconstruction is ``array`` times one projector per truncated mode
    (each of norm 1), so the modes' projection bounds add, on top of the
    rounding of the full-rank products.
    """
    array = np.asarray(array, dtype=float)
    total = full_rank_tolerance(array)
    for mode, (rank, top) in enumerate(zip(ranks, full_ranks(array.shape))):
        if rank < top:
            total += projection_tolerance(unfold(array, mode), rank)
    return total


def singular_vector_tolerance(matrix: np.ndarray, rank: int) -> float:
    """Bound on ``|u_i . f_j|`` (``i != j``) between exact and Gram-computed leading left singular vectors.

    Vector ``u_i`` turns towards ``u_j`` by ``E_ij / (s_i^2 - s_j^2)``: the
    bound is the Gram error over the smallest gap between the square of a
    leading singular value and any other, plus the rounding of the dot
    product (``n`` = rows terms).
    """
    singular = np.linalg.svd(matrix, compute_uv=False)
    squares = np.concatenate([singular ** 2, np.zeros(matrix.shape[0] - len(singular))])
    gaps = [np.min(np.abs(np.delete(squares, i) - squares[i])) for i in range(rank)]
    return 2.0 * gram_error(matrix, singular) / min(gaps) + matrix.shape[0] * EPS


def angle_tolerance(component_error: float, min_norm: float = 1.0) -> float:
    """Bound in degrees on how far E_mot moves when reconstructed quaternions move by ``component_error``.

    For unit quaternions ``2 arccos |<a, b>| = 4 asin(|a - b| / 2) <= pi |a - b|``
    (``b`` sign-aligned); normalising moves ``b`` by at most ``2 |db| / |b|``,
    and ``|db| <= 2 component_error`` over four components:
    ``720 component_error / min_norm`` degrees, plus the rounding of the
    angle's own evaluation (a few EPS).
    """
    return 720.0 * (component_error + 8 * EPS) / min_norm


def synthesis_tolerance(model, weights=None, *, cell=None) -> np.ndarray:
    """Elementwise bound ``(F, D)`` on the rounding of ``model.synthesize_data(weights)``.

    Or of ``model.reconstruct_data(cell)``, the synthesis of the cell's
    one-hot weights.  The synthesis is ``B k``: the model's precomputed basis
    times the Kronecker product of the per-mode coefficient rows ``w^T U``;
    the rows round at ``n`` terms, their products once per mode, ``B k`` at
    ``len(k)`` terms: ``terms u |B| |k|`` (Higham §3.5, ``u = EPS / 2``).
    """
    tensor = model.tensor
    if cell is not None:
        weights = {m: {v: 1.0} for m, v in tensor.cell_labels(tensor.cell_index(cell)).items()}
    rows = model.weight_rows(weights or {})
    coefficients = [np.abs(w) @ np.abs(u) for w, u in zip(rows, model._natural)]
    kron = coefficients[0]
    for row in coefficients[1:]:
        kron = np.multiply.outer(kron, row).reshape(-1)
    terms = kron.size + max(len(w) for w in rows) + len(rows)
    return (terms * EPS / 2 * (np.abs(model._basis) @ kron)).reshape(tensor.n_frames, tensor.n_dofs)
