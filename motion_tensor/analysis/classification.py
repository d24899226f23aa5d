"""Classifying a new clip: the nearest label per natural mode, and how far to trust it.

:func:`classify` names the label with the largest projected weight (or
whose one-hot synthesis fits best) with its margin; :func:`classification_checks`
measures how often a margin names the right label on the model's own takes
left out one repetition at a time.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..errors import MotionTensorError
from ..skeleton import Motion
from .preparation import prepare_clip
from .projection import mode_columns, projected_weights
from .reliability import held_out_models

__all__ = ["CLASSIFY_BY", "Classification", "ClassificationChecks", "classification_checks", "classify"]

CLASSIFY_BY = ("error", "weights")


class Classification(dict):
    """Mode -> nearest label, with ``confidence``: mode -> the margin, a number in [0, 1].

    The margin is the relative lead of the best label over the second best:
    0 when they tie, 1 when only one label fits (or the mode has one
    label).  It is not a probability: how often a margin names the right
    label depends on the model, which :func:`classification_checks`
    measures.  With those checks, ``checked`` maps each mode to ``(right,
    checked)``: of the model's own takes left out with a margin no larger,
    how many were named right (``None``: no take left out was that close, or
    the mode was not checked); ``not_in_model`` lists the modes a new clip
    cannot belong to (its repetition: a new clip is a new take), whose
    label says nothing.
    """

    def __init__(self, labels: Mapping, confidence: Mapping[str, float],
                 checked: Mapping[str, tuple[int, int] | None] | None = None,
                 not_in_model: Sequence[str] = ()):
        super().__init__(labels)
        self.confidence = dict(confidence)
        self.checked = dict(checked or {})
        self.not_in_model = tuple(not_in_model)


def _margins(model, rows: list[np.ndarray], target: np.ndarray, by: str) -> list[tuple[int, float]]:
    """Per natural mode of ``model``, ``(best label index, margin)`` of the projected ``rows`` (see
    :func:`classify`); a mode of one label is ``(0, 1.0)``."""
    out = []
    for k, row in enumerate(rows):
        if len(row) == 1:
            out.append((0, 1.0))
            continue
        if by == "weights":
            score = -row
        else:
            columns = mode_columns(model, rows, k)
            score = np.sqrt(np.einsum("ij,ij->j", columns - target[:, None], columns - target[:, None]))
        order = np.argsort(score, kind="stable")
        best, second = score[order[0]], score[order[1]]
        margin = float(np.clip(second - best, 0.0, 1.0)) if by == "weights" \
            else float(1.0 - best / second) if second > 0 else 0.0
        out.append((int(order[0]), margin))
    return out


class ClassificationChecks:
    """How :func:`classify` fares on the model's own takes left out one repetition at a time.

    ``new_take_mode`` is the natural mode a new clip cannot belong to (the
    last one, the repetitions: a new clip is a new take); ``margins[mode]``
    and ``right[mode]`` are the margin and whether the label was right for
    every recorded take left out, per other mode with several labels.
    """

    def __init__(self, by: str, method: str, new_take_mode: str, margins: Mapping[str, np.ndarray],
                 right: Mapping[str, np.ndarray]):
        self.by, self.method, self.new_take_mode = by, method, new_take_mode
        self.margins = {m: np.asarray(v, dtype=float) for m, v in margins.items()}
        self.right = {m: np.asarray(v, dtype=bool) for m, v in right.items()}

    def checked(self, mode: str, margin: float) -> tuple[int, int] | None:
        """``(right, checked)`` of the left-out takes of ``mode`` whose margin is at most ``margin`` (as
        close a call or closer: a share that does not flatter a narrow lead), ``None`` when there are none."""
        if mode not in self.margins:
            return None
        # a margin equal up to rounding counts as no larger
        close = self.margins[mode] <= margin + 8 * np.finfo(float).eps * max(1.0, abs(margin))
        if not close.any():
            return None
        return int(self.right[mode][close].sum()), int(close.sum())


def classification_checks(model, by: str = "weights", method: str = "joint") -> ClassificationChecks:
    """Leave-one-out checks of :func:`classify` on the model's own clips.

    Each entry of the repetition mode (the last natural mode) is left out in
    turn; a model of the same method and ranks (capped to what the rest
    allows) is fitted to the rest, and every recorded take of the left-out
    entry is classified in it as a new clip would be (its prepared data
    projected, ``by`` and ``method`` as :func:`classify`).  Per other mode
    with several labels this gives each take's margin and whether its label
    came out right.  A model with one repetition per cell checks nothing.
    """
    if by not in CLASSIFY_BY:
        raise MotionTensorError(f"classify by must be one of {CLASSIFY_BY}, got {by!r}")
    tensor = model.tensor
    natural = tensor.natural_modes
    mode = len(natural) - 1
    checked_modes = [k for k, n in enumerate(tensor.grid_shape) if k != mode and n > 1]
    margins: dict[str, list[float]] = {natural[k]: [] for k in checked_modes}
    right: dict[str, list[bool]] = {natural[k]: [] for k in checked_modes}
    held_out = held_out_models(model, mode) if checked_modes and tensor.grid_shape[mode] > 1 else ()
    for entry, held_model in held_out:
        for cell in tensor.cells():
            if cell[mode] != entry or not tensor.observed[cell]:
                continue
            data = tensor.cell_data(cell)
            rows = projected_weights(held_model, data, method)
            found = _margins(held_model, rows, data.reshape(-1), by)
            for k in checked_modes:
                margins[natural[k]].append(found[k][1])
                right[natural[k]].append(found[k][0] == cell[k])
    return ClassificationChecks(by, method, natural[mode], margins, right)


def classify(model, motion: Motion, by: str = "weights", method: str = "joint",
             checks: ClassificationChecks | None = None) -> Classification:
    """The nearest label per natural mode of a new clip, with a confidence per mode.

    Parameters
    ----------
    model : MotionModel
    motion : Motion
    by : {"weights", "error"}
        ``"error"``: per mode, the label whose one-hot synthesis (the other
        modes at the clip's projected weights) fits the prepared clip best;
        confidence ``1 - r_best / r_second`` of the residual norms.
        ``"weights"``: the label with the largest projected weight;
        confidence ``w_best - w_second`` clipped to [0, 1].
    method : {"joint", "alternating"}
        The projection (:func:`projected_weights`).
    checks : ClassificationChecks, optional
        :func:`classification_checks` of ``model`` (same ``by`` and
        ``method``): fills the result's ``checked`` and ``not_in_model``.
    """
    if by not in CLASSIFY_BY:
        raise MotionTensorError(f"classify by must be one of {CLASSIFY_BY}, got {by!r}")
    if checks is not None and (checks.by, checks.method) != (by, method):
        raise MotionTensorError(f"the checks were made classifying by {checks.by!r} with {checks.method!r} "
                                f"weights, not by {by!r} with {method!r}")
    tensor = model.tensor
    data, _ = prepare_clip(tensor, motion)
    rows = projected_weights(model, data, method)
    found = _margins(model, rows, data.reshape(-1), by)
    labels = {mode: tensor.labels[mode][best] for mode, (best, _) in zip(tensor.natural_modes, found)}
    confidence = {mode: margin for mode, (_, margin) in zip(tensor.natural_modes, found)}
    if checks is None:
        return Classification(labels, confidence)
    checked = {mode: checks.checked(mode, confidence[mode]) for mode in tensor.natural_modes
               if mode != checks.new_take_mode}
    return Classification(labels, confidence, checked, (checks.new_take_mode,))
