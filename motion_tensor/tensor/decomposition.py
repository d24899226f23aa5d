"""N-mode SVD (HOSVD) and HOOI of dense tensors (low-rank imputation: :mod:`.imputation`).

The N-mode singular value decomposition of De Lathauwer, De Moor &
Vandewalle (2000) writes a tensor ``A`` of shape ``(n_1, ..., n_N)`` as

    A = S x_1 U_1 x_2 U_2 ... x_N U_N

with orthonormal factor matrices ``U_k`` (the left singular vectors of the
mode-``k`` unfolding) and an all-orthogonal core ``S`` whose slices along
every mode are ordered by the mode's singular values.  Truncating the
factors gives the truncated HOSVD; higher-order orthogonal iteration (HOOI,
De Lathauwer, De Moor & Vandewalle 2000b) refines that start to a better
fit at the same ranks.

Conventions follow Kolda & Bader (2009): :func:`mode_dot` multiplies along
one axis (``X x_k M`` with ``M`` of shape ``(J, n_k)``), :func:`unfold` puts
mode ``k`` first and flattens the remaining axes in their order, :func:`fold`
undoes it.

References
----------
L. De Lathauwer, B. De Moor, J. Vandewalle, "A multilinear singular value
decomposition", SIAM J. Matrix Anal. Appl. 21(4), 1253-1278, 2000.

L. De Lathauwer, B. De Moor, J. Vandewalle, "On the best rank-1 and
rank-(R1, R2, ..., RN) approximation of higher-order tensors", SIAM J.
Matrix Anal. Appl. 21(4), 1324-1342, 2000.

T. G. Kolda, B. W. Bader, "Tensor decompositions and applications", SIAM
Review 51(3), 455-500, 2009.

BLAS threads
------------
All linear algebra goes through numpy (``@`` hands the transposed views
used here to BLAS ``dgemm``/``dsyrk`` as they are; ``numpy.linalg`` calls
LAPACK's ``dsyevd``, QR and SVD), so the model shares one BLAS thread pool
with the caller's numpy code, and inside Blender with Blender's numpy: a
second library's pool (scipy's OpenBLAS) would spin its threads against the
first one's whenever both had run recently.  While a public function runs,
:func:`single_blas_thread` (threadpoolctl) bounds that pool to one thread:
the products here have tens of rows, where a second thread costs more in
waking and synchronising than it saves, and on a busy machine it waits for a
core.  ``benchmarks/tensor.py`` times both effects.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> a = rng.standard_normal((6, 5, 4))
>>> core, factors = hosvd(a)
>>> np.allclose(multi_mode_dot(core, factors), a)
True
>>> [f.shape for f in hosvd(a, ranks=(3, None, 2))[1]]
[(6, 3), (5, 5), (4, 2)]
"""

from __future__ import annotations

import contextlib
import functools
import threading
from collections.abc import Sequence

import numpy as np
from threadpoolctl import ThreadpoolController

from ..errors import MotionTensorError

__all__ = [
    "unfold", "fold", "mode_dot", "multi_mode_dot", "full_ranks", "hosvd", "partial_hosvd",
    "mode_singular_values", "leading_left_singular_vectors", "hooi", "single_blas_thread",
]


@functools.cache
def _blas_pools() -> ThreadpoolController:
    """The BLAS libraries loaded in this process (numpy's, at least), found once."""
    return ThreadpoolController()


# The pool is the process's: concurrent callers share one bound, set by the first to enter
# and restored by the last to leave (threadpoolctl's own limits would restore out of order).
_bound_lock = threading.Lock()
_bound_users = 0
_bound = None


@contextlib.contextmanager
def single_blas_thread():
    """Run the block (or decorated function) with the BLAS thread pool bounded to one thread.

    The pool's size is restored when the last block running ends, so the
    caller's own numpy work keeps its threads; nested blocks (the public
    functions here call each other) cost nothing.
    """
    global _bound_users, _bound
    with _bound_lock:
        if _bound_users == 0:
            _bound = _blas_pools().limit(limits=1, user_api="blas")
        _bound_users += 1
    try:
        yield
    finally:
        with _bound_lock:
            _bound_users -= 1
            if _bound_users == 0:
                _bound.restore_original_limits()
                _bound = None


def unfold(array: np.ndarray, mode: int) -> np.ndarray:
    """Mode-``mode`` unfolding: shape ``(n_mode, prod(other sizes))``, other axes in order."""
    array = np.asarray(array)
    return np.moveaxis(array, mode, 0).reshape(array.shape[mode], -1)


def fold(matrix: np.ndarray, mode: int, shape: Sequence[int]) -> np.ndarray:
    """Inverse of :func:`unfold`: the tensor of ``shape`` whose mode-``mode`` unfolding is ``matrix``."""
    shape = tuple(int(s) for s in shape)
    moved = (shape[mode],) + shape[:mode] + shape[mode + 1:]
    return np.moveaxis(np.asarray(matrix).reshape(moved), 0, mode)


def _as_three_axes(array: np.ndarray, mode: int) -> np.ndarray:
    """``array`` viewed as ``(before, n_mode, after)`` without moving data (C order)."""
    array = np.ascontiguousarray(array)
    before = int(np.prod(array.shape[:mode]))
    return array.reshape(before, array.shape[mode], -1)


def _rotating_product(view: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """``(matrix @ view).T`` C-ordered, for a C-ordered ``(n, rest)`` view and a ``(J, n)`` matrix.

    Applied to a tensor whose leading mode is ``view``'s rows, the result is
    the tensor multiplied in that mode, with the mode moved to the end:
    repeating it over all modes visits each one in front position, so no
    unfolding is ever copied.  Both operands are transposed views with one
    unit stride, which numpy hands to BLAS ``dgemm`` as they are.
    """
    return view.T @ np.ascontiguousarray(matrix).T


def _gram(matrix: np.ndarray) -> np.ndarray:
    """``M M^T`` of a C-ordered matrix: numpy gives a product of an array with its own transpose to BLAS ``dsyrk``."""
    return matrix @ matrix.T


def _sweep_groups(shape: Sequence[int], present: Sequence[bool]) -> list[list[int]]:
    """Modes in sweep order: one group per mode, the small trailing block as a single group."""
    block = _small_trailing_block(shape, present)
    return [[k] for k in range(block)] + ([list(range(block, len(shape)))] if block < len(shape) else [])


def _sweep(array: np.ndarray, groups: list[list[int]], step) -> np.ndarray:
    """Apply ``step(group, view) -> (rest, J)`` to every group in turn, rotating the axes.

    Returns the flat final array; after all groups the axes are back in
    their original order.
    """
    current = np.ascontiguousarray(array, dtype=float)
    for group in groups:
        size = int(np.prod([array.shape[k] for k in group]))
        current = step(group, current.reshape(size, -1))
    return current


def _kron(matrices: Sequence[np.ndarray]) -> np.ndarray:
    result = matrices[0]
    for m in matrices[1:]:
        result = np.kron(result, m)
    return result


@single_blas_thread()
def mode_dot(array: np.ndarray, matrix: np.ndarray, mode: int) -> np.ndarray:
    """Mode-``mode`` product ``array x_mode matrix`` with ``matrix`` of shape ``(J, n_mode)``.

    A vector ``matrix`` of shape ``(n_mode,)`` contracts the mode away.  The
    first and last modes are one matrix product on a view of ``array``; a
    middle mode is moved to the front first.
    """
    array = np.asarray(array, dtype=float)
    matrix = np.asarray(matrix, dtype=float)
    vector = matrix.ndim == 1
    matrix = matrix.reshape(1, -1) if vector else matrix
    if matrix.shape[1] != array.shape[mode]:
        raise MotionTensorError(f"mode-{mode} product needs a matrix with {array.shape[mode]} "
                                f"columns, got shape {matrix.shape}")
    rows = () if vector else (matrix.shape[0],)
    out_shape = array.shape[:mode] + rows + array.shape[mode + 1:]
    three = _as_three_axes(array, mode)
    matrix = np.ascontiguousarray(matrix)
    if three.shape[0] == 1:
        return (matrix @ three[0]).reshape(out_shape)
    if three.shape[2] == 1:
        return (three[:, :, 0] @ matrix.T).reshape(out_shape)
    front = np.ascontiguousarray(three.transpose(1, 0, 2)).reshape(three.shape[1], -1)
    product = (matrix @ front).reshape(matrix.shape[0], three.shape[0], three.shape[2])
    return np.ascontiguousarray(product.transpose(1, 0, 2)).reshape(out_shape)


# Trailing modes whose sizes multiply to at most this are handled as one block: the
# natural modes of a motion tensor (actors x styles x takes) are small and last, and
# one Kronecker-structured matrix product over them beats a pass per mode.
_SMALL_BLOCK = 64


def _small_trailing_block(shape: Sequence[int], present: Sequence[bool]) -> int:
    """First mode of the longest suffix of present modes with at most ``_SMALL_BLOCK`` entries (or ``len``)."""
    start, size = len(shape), 1
    while start > 0 and present[start - 1] and size * shape[start - 1] <= _SMALL_BLOCK:
        start -= 1
        size *= shape[start]
    return start if len(shape) - start >= 2 else len(shape)


@single_blas_thread()
def multi_mode_dot(array: np.ndarray, matrices: Sequence[np.ndarray | None],
                   transpose: bool = False) -> np.ndarray:
    """``array x_1 M_1 x_2 M_2 ...``; ``None`` entries leave their mode alone.

    With ``transpose=True`` every ``M_k`` is applied as ``M_k^T`` (projection
    onto the factors).  The modes are swept in order, each product moving its
    mode to the back, so every product is one BLAS call on a view; small
    trailing modes go in one product with the Kronecker product of their
    matrices.
    """
    array = np.asarray(array, dtype=float)
    if len(matrices) != array.ndim:
        raise MotionTensorError(f"multi_mode_dot needs one matrix (or None) per mode of a "
                                f"{array.shape} array, got {len(matrices)}")
    matrices = [None if m is None else (np.asarray(m, float).T if transpose else np.asarray(m, float))
                for m in matrices]
    for k, m in enumerate(matrices):
        if m is not None and (m.ndim != 2 or m.shape[1] != array.shape[k]):
            raise MotionTensorError(f"matrix of mode {k} has shape {m.shape}; it needs "
                                    f"{array.shape[k]} columns")

    def step(group, view):
        if matrices[group[0]] is None:
            return np.ascontiguousarray(view.T)
        return _rotating_product(view, _kron([matrices[k] for k in group]))

    groups = _sweep_groups(array.shape, [m is not None for m in matrices])
    sizes = tuple(array.shape[k] if m is None else m.shape[0] for k, m in enumerate(matrices))
    return _sweep(array, groups, step).reshape(sizes)


def full_ranks(shape: Sequence[int]) -> tuple[int, ...]:
    """The largest meaningful multilinear rank per mode: ``min(n_k, prod(other n))``."""
    shape = tuple(int(s) for s in shape)
    total = int(np.prod(shape))
    return tuple(min(n, total // n if n else 0) for n in shape)


def _checked_ranks(shape: tuple[int, ...], ranks) -> tuple[int, ...]:
    limit = full_ranks(shape)
    if ranks is None:
        return limit
    ranks = tuple(ranks)
    if len(ranks) != len(shape):
        raise MotionTensorError(f"ranks {ranks} must give one entry per mode of a {shape} tensor")
    checked = []
    for mode, (rank, top) in enumerate(zip(ranks, limit)):
        if rank is None:
            checked.append(top)
            continue
        if int(rank) != rank or not 1 <= rank <= top:
            raise MotionTensorError(
                f"rank {rank!r} of mode {mode} must be an integer in 1..{top} for a {shape} tensor")
        checked.append(int(rank))
    return tuple(checked)


def _leading_eigenvectors(gram: np.ndarray, rank: int) -> tuple[np.ndarray, np.ndarray]:
    """Leading eigenvectors of a Gram matrix ``M M^T`` and the singular values of ``M``."""
    eigenvalues, vectors = np.linalg.eigh(gram)  # LAPACK dsyevd
    order = slice(None, None, -1)  # eigh sorts ascending
    singular = np.sqrt(np.clip(eigenvalues[order], 0.0, None))
    return np.ascontiguousarray(vectors[:, order][:, :rank]), singular


@single_blas_thread()
def leading_left_singular_vectors(matrix: np.ndarray, rank: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``rank`` leading left singular vectors and all singular values of a matrix.

    Wide matrices go through ``eigh`` of the small Gram matrix ``M M^T``;
    tall ones through a QR step and the SVD of the small triangle, so no
    Gram matrix of the large side is ever formed and tiny singular values do
    not spoil orthonormality.
    """
    matrix = np.ascontiguousarray(matrix, dtype=float)
    rows, cols = matrix.shape
    if rows <= cols:
        return _leading_eigenvectors(_gram(matrix), rank)
    q, r = np.linalg.qr(matrix)
    u, singular, _ = np.linalg.svd(r)
    return q @ u[:, :rank], singular


def _full_hosvd(array: np.ndarray) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """Core and factors at full rank, plus every mode's singular values, in one sweep.

    Each mode's Gram matrix is taken from the partially projected tensor:
    the modes already processed were multiplied by square orthogonal (or
    column-space spanning) factors, which leaves the Gram matrices of the
    remaining modes unchanged, and in that position the unfolding is a view.
    """
    factors: list[np.ndarray | None] = [None] * array.ndim
    singular: list[np.ndarray | None] = [None] * array.ndim

    def step(group, view):
        if len(group) == 1:
            factors[group[0]], singular[group[0]] = leading_left_singular_vectors(view, min(view.shape))
            return _rotating_product(view, factors[group[0]].T)
        tail = tuple(array.shape[k] for k in group)
        full = _gram(view).reshape(tail + tail)
        letters = "abcdefghijklmnopqrstuvwxyz"
        rows = letters[:len(tail)]
        for i, k in enumerate(group):  # each mode's Gram is a partial trace of the block's
            cols = rows[:i] + letters[len(tail)] + rows[i + 1:]
            gram = np.einsum(f"{rows}{cols}->{rows[i]}{cols[i]}", full)
            factors[k], singular[k] = _leading_eigenvectors(gram, tail[i])
        return _rotating_product(view, _kron([factors[k].T for k in group]))

    groups = _sweep_groups(array.shape, [True] * array.ndim)
    block = groups[-1]
    if len(block) > 1 and np.prod([array.shape[k] for k in block]) > np.prod(full_ranks(array.shape)[:block[0]]):
        # The block's Gram matrix would be of the large side of its unfolding (a tensor whose
        # leading modes are tiny): decompose those modes one by one instead.
        groups = groups[:-1] + [[k] for k in block]
    flat = _sweep(array, groups, step)
    return flat.reshape(tuple(f.shape[1] for f in factors)), factors, singular


@single_blas_thread()
def hosvd(array: np.ndarray, ranks: Sequence[int | None] | None = None
          ) -> tuple[np.ndarray, list[np.ndarray]]:
    """Truncated N-mode SVD (HOSVD) of a dense array.

    Parameters
    ----------
    array : ndarray
        The tensor, any number of modes.
    ranks : sequence of int or None, optional
        Rank per mode; ``None`` (as a whole or per entry) keeps the full rank
        ``min(n_k, prod(other sizes))``.

    Returns
    -------
    core : ndarray, shape ``ranks``
        ``array`` projected on the factors.  All-orthogonal: along each mode
        its slices are mutually orthogonal, their norms being the mode's
        singular values in decreasing order.
    factors : list of ndarray, shape ``(n_k, r_k)``
        Orthonormal columns, the leading left singular vectors of each mode
        unfolding.

    Notes
    -----
    The mode-``k`` factor comes from ``eigh`` of the ``n_k x n_k`` Gram matrix
    of the unfolding when ``n_k`` is the small side, and from a QR + small SVD
    otherwise; the Gram matrices of small trailing modes are partial traces
    of one Gram matrix of their block.  The full decomposition is computed
    in one sweep (each product one BLAS call on a view) and truncated by
    slicing, which is exact: truncated factors are leading columns, and the
    truncated core is the matching corner of the full one.  At full ranks
    ``multi_mode_dot(core, factors)`` reproduces the array to rounding error.

    References
    ----------
    De Lathauwer, De Moor & Vandewalle (2000), SIAM J. Matrix Anal. Appl.
    21(4), 1253-1278; used for motion data by Krüger et al. (2008), §2.
    """
    array = np.asarray(array, dtype=float)
    if array.ndim == 0 or array.size == 0:
        raise MotionTensorError(f"HOSVD needs a non-empty array with at least one mode, got {array.shape}")
    ranks = _checked_ranks(array.shape, ranks)
    core, factors, _ = _full_hosvd(array)
    if core.shape != ranks:
        core = np.ascontiguousarray(core[tuple(slice(r) for r in ranks)])
        factors = [np.ascontiguousarray(f[:, :r]) for f, r in zip(factors, ranks)]
    return core, factors


@single_blas_thread()
def partial_hosvd(array: np.ndarray, modes: Sequence[int], ranks: Sequence[int | None] | None = None
                  ) -> tuple[np.ndarray, list[np.ndarray]]:
    """Truncated HOSVD over some modes only (as tensorly's ``partial_tucker``): ``(core, factors)``.

    ``factors`` holds, per mode of ``modes`` in their order, the leading left
    singular vectors of the mode's unfolding of ``array`` (``ranks`` of them,
    one entry per mode, None for the full rank); ``core`` is ``array``
    projected on them in those modes, the other modes left as they are, so
    ``multi_mode_dot(core, matrices)`` with those factors in their modes and
    None elsewhere reproduces ``array`` at full ranks.  E.g. a tensor
    already projected on fixed technical factors, decomposed over its small
    natural modes (:func:`motion_tensor.analysis.add`).
    """
    array = np.asarray(array, dtype=float)
    modes = [int(k) for k in modes]
    if len(set(modes)) != len(modes) or any(not 0 <= k < array.ndim for k in modes):
        raise MotionTensorError(f"partial HOSVD modes {modes} must be distinct axes of a {array.shape} array")
    ranks = [None] * len(modes) if ranks is None else list(ranks)
    if len(ranks) != len(modes):
        raise MotionTensorError(f"partial HOSVD ranks {ranks} must give one entry per mode of {modes}")
    every = [None] * array.ndim
    for k, rank in zip(modes, ranks):
        every[k] = rank
    checked = _checked_ranks(array.shape, every)
    factors = [leading_left_singular_vectors(unfold(array, k), checked[k])[0] for k in modes]
    matrices: list[np.ndarray | None] = [None] * array.ndim
    for k, factor in zip(modes, factors):
        matrices[k] = factor
    return multi_mode_dot(array, matrices, transpose=True), factors


@single_blas_thread()
def mode_singular_values(array: np.ndarray) -> list[np.ndarray]:
    """Singular values of every mode unfolding (the spectra HOSVD truncates), decreasing."""
    array = np.asarray(array, dtype=float)
    _, _, singular = _full_hosvd(array)
    return [s[:r] for s, r in zip(singular, full_ranks(array.shape))]


@single_blas_thread()
def hooi(array: np.ndarray, ranks: Sequence[int | None] | None = None, n_iter_max: int = 50,
         tol: float = 1e-10) -> tuple[np.ndarray, list[np.ndarray], int]:
    """Higher-order orthogonal iteration: a best rank-``ranks`` Tucker fit.

    Starts from the truncated HOSVD and updates one factor at a time to the
    leading left singular vectors of the array projected on all other
    factors.  Each sweep can only increase ``||core||`` (equivalently lower
    the residual), so the result fits at least as well as the HOSVD.

    Parameters
    ----------
    array : ndarray
    ranks : sequence of int or None, optional
        As in :func:`hosvd`.
    n_iter_max : int
        Maximum number of sweeps over all modes.
    tol : float
        Stop when the relative gain of ``||core||^2`` in a sweep is below this.

    Returns
    -------
    core : ndarray
    factors : list of ndarray
    n_iter : int
        Sweeps performed.

    References
    ----------
    De Lathauwer, De Moor & Vandewalle, "On the best rank-1 and
    rank-(R1,...,RN) approximation of higher-order tensors", SIAM J. Matrix
    Anal. Appl. 21(4), 1324-1342, 2000.
    """
    array = np.asarray(array, dtype=float)
    core, factors = hosvd(array, ranks)
    ranks = core.shape
    fit = float(np.vdot(core, core))
    n_iter = 0
    for n_iter in range(1, n_iter_max + 1):
        for mode, rank in enumerate(ranks):
            others = [None if k == mode else f for k, f in enumerate(factors)]
            projected = multi_mode_dot(array, others, transpose=True)
            factors[mode] = leading_left_singular_vectors(unfold(projected, mode), rank)[0]
        core = mode_dot(projected, factors[-1].T, len(ranks) - 1)
        new_fit = float(np.vdot(core, core))
        converged = new_fit - fit <= tol * max(new_fit, np.finfo(float).tiny)
        fit = new_fit
        if converged:
            break
    return core, factors, n_iter
