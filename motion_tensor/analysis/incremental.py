"""Folding a new clip into a model without rebuilding it (:func:`add`).

The steps: the clip prepared as the tensor's were and stored in its cell of
an extended tensor (new entries' other cells imputed from its projected
weights), the ranks the folded model keeps, and a decomposition of the
extended tensor over the natural modes only, the technical factors fixed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..errors import MotionTensorError
from ..skeleton import Motion
from ..tensor.decomposition import multi_mode_dot, partial_hosvd
from ..tensor.model import MotionModel
from .preparation import prepare_clip, reference_index
from .projection import projected_weights

__all__ = ["add"]


def _technical_projection(array: np.ndarray, factors: Sequence[np.ndarray]) -> np.ndarray:
    """``array x_1 U_1^T ... x_T U_T^T`` over its first ``len(factors)`` axes."""
    return multi_mode_dot(array, list(factors) + [None] * (array.ndim - len(factors)), transpose=True)


def _projected_extension(model: MotionModel, stored: np.ndarray, old_grid: tuple, changed: list,
                         n_technical: int) -> np.ndarray:
    """The extended tensor ``stored`` times the transposed technical factors.

    The model's part is ``core x_natural U_natural`` when every natural
    factor is square (the core is the tensor times all transposed factors,
    so orthogonal natural factors undo themselves there): only the
    ``changed`` cells (grid indices) need the large product.
    """
    modes = model.modes
    technical = [model.factors[m] for m in modes[:n_technical]]
    natural = [model.factors[m] for m in modes[n_technical:]]
    if any(f.shape[0] != f.shape[1] for f in natural):
        return _technical_projection(stored, technical)
    recorded = multi_mode_dot(model.core, [None] * n_technical + natural)
    projected = np.zeros(recorded.shape[:n_technical] + stored.shape[n_technical:])
    projected[(slice(None),) * n_technical + tuple(slice(n) for n in old_grid)] = recorded
    for cell in changed:
        at = (slice(None),) * n_technical + tuple(cell)
        projected[at] = _technical_projection(stored[at], technical)
    return projected


def _new_cell(tensor, cell: Mapping) -> tuple[tuple[int, ...], list[bool]]:
    """``cell``'s grid indices in the extended grid and, per natural mode, whether it adds an entry."""
    natural = tensor.natural_modes
    if set(cell) != set(natural):
        raise MotionTensorError(f"add: cell {dict(cell)} must give a label for each natural mode "
                                f"{natural}")
    grows = [cell[m] not in tensor.labels[m] for m in natural]
    index = tuple(n if new else tensor.labels[m].index(cell[m])
                  for m, n, new in zip(natural, tensor.grid_shape, grows))
    if not any(grows) and tensor.observed[index]:
        raise MotionTensorError(f"add: cell {dict(cell)} already holds the recording "
                                f"{tensor.names[index]!r}; one clip per cell")
    return index, grows


def _extended_tensor(model: MotionModel, motion: Motion, cell: Mapping, index: tuple, grows: list):
    """The tensor with the clip prepared (:func:`prepare_clip`) and stored at ``index``.

    An entry the clip adds gets its other cells from the model: the clip's
    projected weights in the grown modes, the cell's one-hot in the others
    (unobserved, on the reference's timing and skeleton).
    """
    tensor = model.tensor
    natural = tensor.natural_modes
    data, times = prepare_clip(tensor, motion)
    old_grid = tensor.grid_shape
    grid = tuple(n + g for n, g in zip(old_grid, grows))
    old = tuple(slice(n) for n in old_grid)
    frames_dofs = np.zeros((tensor.n_frames, tensor.n_dofs) + grid)
    frames_dofs[(slice(None), slice(None)) + old] = tensor.frames_dofs()
    observed = np.zeros(grid, bool)
    observed[old] = tensor.observed
    warp_times = np.zeros((tensor.n_frames,) + grid)
    reference = reference_index(tensor)
    reference_times = tensor.warp_times[(slice(None),) + reference] \
        if tensor.warp_times is not None else np.arange(tensor.n_frames) / tensor.fps
    warp_times[(slice(None),) + old] = tensor.warp_times if tensor.warp_times is not None \
        else reference_times[(slice(None),) + (None,) * len(grid)]
    names = np.full(grid, "", dtype=object)
    names[old] = tensor.names
    skeletons = list(tensor.skeletons)
    if not any(motion.skeleton is s for s in skeletons):
        skeletons.append(motion.skeleton)
    cell_skeleton = np.zeros(grid, np.int64)
    cell_skeleton[old] = tensor.cell_skeleton
    if any(grows):
        rows = projected_weights(model, data, "alternating")
        for new_cell in np.ndindex(*grid):
            if all(i < n for i, n in zip(new_cell, old_grid)):
                continue
            weights = {m: rows[k] if grows[k] else np.eye(n)[i]
                       for k, (m, i, n) in enumerate(zip(natural, new_cell, old_grid))}
            frames_dofs[(slice(None), slice(None)) + new_cell] = model.synthesize_data(weights)
            warp_times[(slice(None),) + new_cell] = reference_times
            cell_skeleton[new_cell] = cell_skeleton[reference]
    frames_dofs[(slice(None), slice(None)) + index] = data
    observed[index] = True
    warp_times[(slice(None),) + index] = times
    names[index] = motion.name
    cell_skeleton[index] = next(k for k, s in enumerate(skeletons) if s is motion.skeleton)
    labels = {m: list(tensor.labels[m]) + ([cell[m]] if g else []) for m, g in zip(natural, grows)}
    stored = frames_dofs if tensor.layout == "frame_dof" else frames_dofs.reshape((-1,) + grid)
    return tensor.replace(data=stored, labels=labels, skeletons=skeletons, cell_skeleton=cell_skeleton,
                          observed=observed, names=names, warp_times=warp_times)


def _folded_ranks(model: MotionModel, grows: list, grid: tuple) -> list[int]:
    """The natural ranks of the folded model: the model's, a mode at full rank that gains an entry gaining
    one, each within what the fixed technical ranks and the grid allow."""
    tensor = model.tensor
    technical_size = int(np.prod([model.ranks[m] for m in tensor.modes[:len(tensor.modes) - len(grid)]]))
    ranks = []
    for m, g, n in zip(tensor.natural_modes, grows, grid):
        rank = model.ranks[m] + (1 if g and model.ranks[m] == model.full_ranks[m] else 0)
        ranks.append(min(rank, n, technical_size * int(np.prod(grid)) // n))
    return ranks


def _folded(model: MotionModel, extended, index: tuple, ranks: Sequence[int]) -> MotionModel:
    """The extended tensor's model with the technical factors fixed: a HOSVD over the natural modes only of
    the tensor projected onto them (:func:`~motion_tensor.tensor.decomposition.partial_hosvd`)."""
    old_grid = model.tensor.grid_shape
    n_technical = len(extended.modes) - len(extended.natural_modes)
    technical = [model.factors[m] for m in extended.modes[:n_technical]]
    changed = [c for c in np.ndindex(*extended.grid_shape)
               if c == index or any(i >= n for i, n in zip(c, old_grid))]
    projected = _projected_extension(model, extended.data, old_grid, changed, n_technical)
    core, natural_factors = partial_hosvd(projected, range(n_technical, projected.ndim), ranks)
    return MotionModel(extended, method=model.method, _decomposition=(core, technical + natural_factors, None))


def _drift(folded: MotionModel, method: str) -> dict:
    """E_total of the folded model, of a decomposition from scratch at its ranks, and how far apart (%)."""
    e_total = folded.e_total()
    if method == "hosvd":
        rebuilt = MotionModel(folded.tensor, method=method).truncate(folded.ranks)
    else:
        rebuilt = MotionModel(folded.tensor, folded.ranks, method=method)
    e_total_rebuild = rebuilt.e_total()
    return {"e_total": e_total, "e_total_rebuild": e_total_rebuild,
            "drift_percent": 100.0 * abs(e_total - e_total_rebuild) / max(e_total_rebuild, np.finfo(float).tiny)}


def add(model: MotionModel, motion: Motion, cell: Mapping, compare: bool = False):
    """Fold a new clip into a model without rebuilding it.

    The clip is prepared as the tensor's clips were (:func:`prepare_clip`)
    and stored in ``cell`` (labels for every natural mode; a label the mode
    does not have yet adds an entry, whose other cells are imputed from the
    clip's projected weights, unobserved).  The technical factors (frame,
    DOF) stay fixed; the tensor projected onto them is decomposed again over
    the natural modes only, which are a few entries each, so the natural
    factors take the clip in.  Ranks are kept; a mode at full rank that
    gains an entry gains a rank.  At truncated technical ranks the fixed
    subspaces are those of the clips the model was built from, so a clip
    far outside them drifts from a rebuild: ``compare`` says how far.

    Parameters
    ----------
    model : MotionModel
    motion : Motion
    cell : mapping
        Mode -> label, e.g. ``{"actor": "bd", "style": "grabHighR", "repetition": 4}``.
    compare : bool
        Also decompose the extended tensor from scratch at the same ranks
        (a full rebuild's model) and report its E_total.

    Returns
    -------
    (MotionModel, dict)
        The new model and a report: the ``cell``'s labels and the
        ``new_labels`` it added; with ``compare`` also ``e_total`` of the new
        model, ``e_total_rebuild`` and ``drift_percent``.

    Raises
    ------
    MotionTensorError
        ``cell`` misses or adds modes, or names a cell that holds a recording.
    """
    index, grows = _new_cell(model.tensor, cell)
    extended = _extended_tensor(model, motion, cell, index, grows)
    folded = _folded(model, extended, index, _folded_ranks(model, grows, extended.grid_shape))
    report = {"cell": extended.cell_labels(index),
              "new_labels": {m: cell[m] for m, g in zip(extended.natural_modes, grows) if g}}
    if compare:
        report.update(_drift(folded, model.method))
    return folded, report
