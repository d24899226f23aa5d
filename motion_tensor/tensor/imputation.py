"""Low-rank imputation of a tensor's unobserved cells (EM with a truncated HOSVD).

A cell is one entry of the trailing (natural) modes: a whole motion, the
technical modes (frames x DOFs) its values.  Viewed as the matrix ``Y`` of
shape ``(technical values, cells)``, every product along natural modes only
is ``Y`` times a cells x cells matrix, and every natural mode's Gram matrix
is a partial trace of the cells' Gram matrix ``Y^T Y``; an EM step that
truncates natural modes only changes the unobserved cells' columns, so it
costs a product with those columns, not a pass over the tensor.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import MotionTensorError
from .decomposition import (_checked_ranks, _kron, _leading_eigenvectors, full_ranks,
                            leading_left_singular_vectors, multi_mode_dot, single_blas_thread, unfold)

__all__ = ["per_mode_mean_fill", "truncated_hosvd_projection", "impute_missing"]


def _neighbour_weights(observed: np.ndarray) -> np.ndarray:
    """Cells x cells weights ``W``: ``Y @ W`` is every cell's per-mode mean (see :func:`per_mode_mean_fill`).

    Column ``c`` weighs each observed cell by the number of natural modes
    along which it lies on ``c``'s fibre (``c`` itself on all of them), over
    that column's total; a cell with no observed neighbour takes the mean
    of all observed cells.
    """
    weight = observed.ravel().astype(float)
    labels = np.indices(observed.shape).reshape(observed.ndim, -1)
    differing = (labels[:, :, None] != labels[:, None, :]).sum(axis=0)
    fibres = np.where(differing == 0, observed.ndim, (differing == 1).astype(float)) * weight[:, None]
    count = fibres.sum(axis=0)
    return np.where(count > 0, fibres / np.where(count > 0, count, 1.0), (weight / weight.sum())[:, None])


def per_mode_mean_fill(array: np.ndarray, observed: np.ndarray, first_natural: int) -> np.ndarray:
    """Initial guess for unobserved cells: the mean of the observed cells that differ in one mode.

    ``observed`` covers the trailing (natural) axes from ``first_natural`` on;
    for each of those modes the cells sharing all other labels are averaged,
    and the averages of all modes are pooled by their counts.  Cells with no
    such neighbour get the mean of all observed cells.
    """
    cells = np.asarray(array, dtype=float).reshape(-1, observed.size)
    return (cells @ _neighbour_weights(observed)).reshape(array.shape)


@single_blas_thread()
def truncated_hosvd_projection(array: np.ndarray, ranks: Sequence[int], modes: Sequence[int]) -> np.ndarray:
    """The truncated HOSVD's reconstruction ``multi_mode_dot(*hosvd(array, ranks))``, cheaply.

    Every HOSVD factor is the leading left singular basis of its mode's
    unfolding of ``array`` itself, so the reconstruction is ``array``
    multiplied in each mode by the projector ``U_k U_k^T``.  At full rank
    that projector leaves ``array`` unchanged (``U_k`` spans the unfolding's
    column space): only the truncated ``modes`` need a factor and a product.
    """
    projectors = [None] * array.ndim
    for k in modes:
        factor = leading_left_singular_vectors(unfold(array, k), ranks[k])[0]
        projectors[k] = factor @ factor.T
    return multi_mode_dot(array, projectors) if modes else np.array(array, dtype=float)


def _cell_projector(cell_gram: np.ndarray, grid: tuple[int, ...], ranks: Sequence[int],
                    modes: Sequence[int]) -> np.ndarray:
    """Cells x cells matrix of the truncated HOSVD's projection along the natural ``modes`` (numbered
    within ``grid``), from the cells' Gram matrix: mode ``k``'s Gram is its partial trace."""
    letters = "abcdefghijklmnopqrstuvwxyz"
    rows = letters[:len(grid)]
    full = cell_gram.reshape(grid + grid)
    projectors = [np.eye(n) for n in grid]
    for k in modes:
        cols = rows[:k] + letters[len(grid)] + rows[k + 1:]
        factor = _leading_eigenvectors(np.einsum(f"{rows}{cols}->{rows[k]}{cols[k]}", full), ranks[k])[0]
        projectors[k] = factor @ factor.T
    return _kron(projectors)


@single_blas_thread()
def impute_missing(array: np.ndarray, observed: np.ndarray, ranks: Sequence[int | None] | None = None,
                   n_iter_max: int = 100, tol: float = 1e-8) -> tuple[np.ndarray, int]:
    """Fill unobserved cells of a tensor by EM with a truncated HOSVD.

    Parameters
    ----------
    array : ndarray
        The tensor; values in unobserved cells are ignored.
    observed : ndarray of bool
        Mask over the *trailing* axes of ``array`` (the natural modes, whose
        entries are whole motions): ``True`` where the cell was recorded.
    ranks : sequence of int or None, optional
        Ranks of the low-rank model, one per axis of ``array``.  The default
        keeps every axis at full rank except the last natural mode (the
        repetitions, by the package's mode order), which gets rank 1: takes
        of one actor and style differ by little more than noise, so a
        missing take is one pattern scaled by its take's loading, fitted to
        all recorded cells.  At full rank in every mode the model would fit
        any fill exactly and nothing would be learnt.
        ``tests/tensor/test_tensor_real.py`` checks that this default beats the
        per-mode-mean start on HDM05 grabHighR + depositFloorR with every
        cell hidden in turn.
    n_iter_max : int
        Maximum EM iterations.
    tol : float
        Stop when the filled values change by less than ``tol`` relative to
        the norm of the observed data.

    Returns
    -------
    filled : ndarray
        ``array`` with observed cells unchanged and unobserved ones imputed.
    n_iter : int
        Iterations performed.

    Notes
    -----
    Starts from the per-mode mean (the mean of the observed cells that
    differ from a missing one in a single natural mode), then alternates a
    truncated HOSVD of the completed tensor (M-step; only its truncated modes
    are decomposed, see :func:`truncated_hosvd_projection`) with replacing the
    missing cells by its reconstruction (E-step), the classic EM scheme for
    low-rank completion (e.g. Tomasi & Bro, "PARAFAC and missing values",
    Chemometr. Intell. Lab. Syst. 75, 2005, for the CP analogue).  When only
    natural modes are truncated (the default) both steps run on the cells'
    Gram matrix and the missing cells' columns (see the module docstring):
    the same iteration, its sums taken in another order.
    """
    array = np.asarray(array, dtype=float)
    observed = np.asarray(observed, dtype=bool)
    first_natural = array.ndim - observed.ndim
    if first_natural < 0 or array.shape[first_natural:] != observed.shape:
        raise MotionTensorError(
            f"observed mask of shape {observed.shape} must match the trailing axes of {array.shape}")
    if not observed.any():
        raise MotionTensorError("cannot impute a tensor with no observed cell")
    if ranks is None:
        ranks = [None] * (array.ndim - 1) + [1]
    cells = array.reshape(-1, observed.size)
    gaps = np.flatnonzero(~observed.ravel())
    filled = cells.copy()
    filled[:, gaps] = cells @ _neighbour_weights(observed)[:, gaps]
    if observed.all():
        return filled.reshape(array.shape), 0
    ranks = _checked_ranks(array.shape, ranks)
    truncated = [k for k, (rank, top) in enumerate(zip(ranks, full_ranks(array.shape))) if rank < top]
    scale = np.linalg.norm(cells[:, observed.ravel()]) or 1.0
    if min(truncated, default=first_natural) < first_natural:
        return _impute_whole(filled.reshape(array.shape), ~observed[(None,) * first_natural], ranks,
                             truncated, scale, n_iter_max, tol)
    natural = [k - first_natural for k in truncated]
    gram = filled.T @ filled
    n_iter = 0
    for n_iter in range(1, n_iter_max + 1):
        model = filled @ _cell_projector(gram, observed.shape, ranks[first_natural:], natural)[gaps].T
        change = np.linalg.norm(model - filled[:, gaps]) / scale
        filled[:, gaps] = model
        if change < tol:
            break
        gram[:, gaps] = filled.T @ model
        gram[gaps] = gram[:, gaps].T
    return filled.reshape(array.shape), n_iter


def _impute_whole(filled: np.ndarray, missing: np.ndarray, ranks: Sequence[int], truncated: Sequence[int],
                  scale: float, n_iter_max: int, tol: float) -> tuple[np.ndarray, int]:
    """:func:`impute_missing`'s EM where a technical mode is truncated: a truncated HOSVD of the
    whole completed tensor per iteration."""
    n_iter = 0
    for n_iter in range(1, n_iter_max + 1):
        updated = np.where(missing, truncated_hosvd_projection(filled, ranks, truncated), filled)
        change = np.linalg.norm(updated - filled) / scale
        filled = updated
        if change < tol:
            break
    return filled, n_iter
