"""Projecting a new clip into a model: the label weights per natural mode that synthesise it best.

Projection (``method="alternating"``) solves, per natural mode ``k`` with the other modes' weights
fixed, the least-squares problem over the mode's label weights ``w_k`` with
``sum(w_k) = 1`` (the model is linear in each mode's weights, so the
columns are the syntheses with mode ``k`` one-hot), and iterates over the
modes until the residual stops falling (alternating least squares).  The
sum constraint removes the scale the modes could trade between them and
keeps the weights affine combinations of recorded entries, as the sliders
are.  ``method="joint"`` instead solves for one weight per cell and sums
them per mode.

The products here are written as ``einsum``, which numpy runs in its own
loops without waking a BLAS thread: most have a side of a handful (the
labels of a mode, the cells of a grid), and so do the solves; the model's
own products and decompositions run under its one-thread bound.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import MotionTensorError
from ..skeleton import Motion
from .preparation import prepare_clip

__all__ = ["PROJECTION_METHODS", "projected_weights", "project", "affine_least_squares", "mode_columns"]

PROJECTION_METHODS = ("alternating", "joint")
#: Alternating sweeps stop when the residual falls by less than this fraction.
_RELATIVE_GAIN = 1e-10
_MAX_SWEEPS = 200


def affine_least_squares(columns: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``argmin ||columns @ w - target||`` subject to ``sum(w) = 1``.

    Substituting ``w_0 = 1 - sum(w_1..)`` leaves an unconstrained problem in
    the differences to the first column, solved from its small normal
    equations (least squares, so a rank-deficient mode gets the minimum-norm
    weights).
    """
    n = columns.shape[1]
    if n == 1:
        return np.ones(1)
    differences = columns[:, 1:] - columns[:, :1]
    gram = np.einsum("ij,ik->jk", differences, differences)
    right = np.einsum("ij,i->j", differences, target - columns[:, 0])
    rest = np.linalg.lstsq(gram, right, rcond=None)[0]
    return np.r_[1.0 - rest.sum(), rest]


def _weights(model, rows: Sequence[np.ndarray]) -> dict:
    return dict(zip(model.tensor.natural_modes, rows))


def mode_columns(model, rows: list[np.ndarray], k: int) -> np.ndarray:
    """``(F * D, n_k)``: the syntheses with mode ``k`` one-hot per label and the other modes at ``rows``."""
    columns = []
    for one_hot in np.eye(len(rows[k])):
        trial = list(rows)
        trial[k] = one_hot
        columns.append(model.synthesize_data(_weights(model, trial)).reshape(-1))
    return np.stack(columns, axis=1)


def _residual(model, rows, target: np.ndarray) -> float:
    difference = model.synthesize_data(_weights(model, rows)).reshape(-1) - target
    return float(np.einsum("i,i->", difference, difference))


def projected_weights(model, data: np.ndarray, method: str = "alternating") -> list[np.ndarray]:
    """Per natural mode, the label weights (summing to 1) whose synthesis fits ``data`` ``(F, D)`` best."""
    if method not in PROJECTION_METHODS:
        raise MotionTensorError(f"projection method must be one of {PROJECTION_METHODS}, got {method!r}")
    tensor = model.tensor
    target = np.asarray(data, dtype=float).reshape(-1)
    if target.size != tensor.n_frames * tensor.n_dofs:
        raise MotionTensorError(f"projection needs ({tensor.n_frames}, {tensor.n_dofs}) data in the "
                                f"tensor's representation, got {np.shape(data)}")
    sizes = tensor.grid_shape
    if method == "joint":
        cells = tensor.cells()
        columns = np.stack([model.reconstruct_data(c).reshape(-1) for c in cells], axis=1)
        cell_weights = affine_least_squares(columns, target).reshape(sizes)
        axes = range(len(sizes))
        return [cell_weights.sum(axis=tuple(a for a in axes if a != k)) for k in axes]
    rows = [np.full(n, 1.0 / n) for n in sizes]
    residual = _residual(model, rows, target)
    for _ in range(_MAX_SWEEPS):
        for k in range(len(rows)):
            rows[k] = affine_least_squares(mode_columns(model, rows, k), target)
        previous, residual = residual, _residual(model, rows, target)
        if previous - residual <= _RELATIVE_GAIN * previous:
            break
    return rows


def project(model, motion: Motion, method: str = "joint") -> dict[str, dict]:
    """How much of each label a new clip is, per natural mode.

    The clip is prepared as the tensor's clips were (:func:`prepare_clip`)
    and its weights estimated by least squares in the model's factor spaces
    (see the module docstring); they sum to 1 per mode and synthesise the
    model's best version of the clip when given to ``model.synthesize``.

    Parameters
    ----------
    model : MotionModel
    motion : Motion
        On the tensor's skeleton layout, at any frame rate.
    method : {"joint", "alternating"}
        ``"joint"`` (one weight per cell, summed per mode) names a
        left-out clip's actor more often than ``"alternating"`` (rank-one
        weights, the model's own best fit of the clip): the commit message
        of this module has the counts.

    Returns
    -------
    dict
        Mode -> {label: weight}.
    """
    data, _ = prepare_clip(model.tensor, motion)
    rows = projected_weights(model, data, method)
    return model.weights_by_label(rows)
