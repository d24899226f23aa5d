"""How far to trust a synthesis: leave-one-out errors per cell and frame, and their blend per weights."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..errors import MotionTensorError
from ..rotations import quat_angle
from ..tensor.model import MotionModel
from .projection import affine_least_squares

__all__ = ["held_out_models", "leave_one_out_errors", "confidence"]


def _held_out_mode(tensor) -> int:
    """The natural mode left out one entry at a time: the last with several entries (the repetitions)."""
    several = [k for k, n in enumerate(tensor.grid_shape) if n > 1]
    if not several:
        raise MotionTensorError("leave-one-out needs a natural mode with several entries; the "
                                f"tensor's grid is {dict(zip(tensor.natural_modes, tensor.grid_shape))}")
    return several[-1]


def held_out_models(model: MotionModel, mode: int):
    """Per entry of natural mode ``mode`` (its index), ``(entry, a model of the rest)``: the same method
    and ranks, capped to what the rest allows."""
    tensor = model.tensor
    for entry in range(tensor.grid_shape[mode]):
        rest = MotionModel(tensor.subset(mode, np.arange(tensor.grid_shape[mode]) != entry), method=model.method)
        yield entry, rest.truncate({m: min(r, rest.ranks[m]) for m, r in model.ranks.items()})


def _frame_errors(tensor, original: np.ndarray, other: np.ndarray) -> np.ndarray:
    """Per-frame mean rotation error (degrees) over the rotating joints between two ``(F, D)`` encodings."""
    joints = tensor.codec.joints
    first = tensor.codec.decode(original)[0][:, joints]
    second = tensor.codec.decode(other)[0][:, joints]
    return quat_angle(first, second, degrees=True).mean(axis=1)


def leave_one_out_errors(model) -> np.ndarray:
    """Per cell and frame, how far the model is from a recording it has not seen: ``(F, n_1, ..., n_N)`` degrees.

    Each entry of the held-out mode (the last natural mode with several
    entries, the repetitions) is left out in turn: a model of the same
    method and ranks (capped to what the rest allows) is fitted to the rest,
    and every recorded cell of the left-out entry is projected into it
    (joint weights, :func:`~motion_tensor.analysis.projection.projected_weights`); the rotation error of that
    projection per frame is the cell's entry.  Imputed cells are ``nan``.
    """
    tensor = model.tensor
    mode = _held_out_mode(tensor)
    errors = np.full((tensor.n_frames,) + tensor.grid_shape, np.nan)
    for entry, held_model in held_out_models(model, mode):
        cells = held_model.tensor.cells()
        columns = np.stack([held_model.reconstruct_data(c).reshape(-1) for c in cells], axis=1)
        for cell in tensor.cells():
            if cell[mode] != entry or not tensor.observed[cell]:
                continue
            data = tensor.cell_data(cell)
            fit = np.einsum("ij,j->i", columns, affine_least_squares(columns, data.reshape(-1)))
            errors[(slice(None),) + cell] = _frame_errors(tensor, data, fit.reshape(data.shape))
    return errors


def confidence(model, weights: Mapping | None = None, errors: np.ndarray | None = None,
               frame_positions: np.ndarray | None = None) -> np.ndarray:
    """The estimated error (degrees) per frame of ``model.synthesize(weights)``: ``(F,)``.

    The leave-one-out errors (:func:`leave_one_out_errors`, or ``errors``
    computed once before) of the cells, summed with the absolute values of
    the cells' weights (the products of their labels' weights, modes left
    out at their mean).  Inside the convex hull of the labels the weights
    are a convex combination and the estimate a weighted mean of the
    nearest cells' errors; weights outside it (negative, or not summing to
    1: extrapolation) grow it with their total absolute value.  Imputed
    cells have no leave-one-out error and do not count.

    ``frame_positions`` gives the estimate at fractional model frames
    instead (linear between them), e.g. a timing blend's own frames
    (``synthesize(weights, timing=True).metadata["timing"].frame_positions``).
    """
    errors = leave_one_out_errors(model) if errors is None else errors
    rows = model.weight_rows(weights or {})
    cell_weights = np.abs(rows[0])
    for row in rows[1:]:
        cell_weights = np.multiply.outer(cell_weights, np.abs(row))
    recorded = np.isfinite(errors[0])
    curve = np.einsum("fc,c->f", errors[:, recorded], cell_weights[recorded])
    if frame_positions is None:
        return curve
    return np.interp(frame_positions, np.arange(len(curve)), curve)
