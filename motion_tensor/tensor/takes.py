"""Which takes a tensor is built from when actors recorded a style a different number of times.

Uneven take counts are the normal case in a capture folder (HDM05's
grabHighR has 4 to 7 takes per actor), while the tensor's repetition mode
needs every actor and style to have the same number.  ``"common"`` keeps
the first k takes (in repetition order) of every group of the other modes'
labels, k the smallest count among the groups present, so that mode is
full; the others are reported unused.  A group without any take is not
invented here: it stays a missing cell, which ``build_tensor`` refuses or
imputes (``fill``).  :func:`build_tensor` applies this by default and the
Blender extension's Build ("Repetitions: Common") calls the same function
on its clip list, so both keep the same clips.

Examples
--------
>>> labels = [{"actor": a, "style": "walk", "repetition": r} for a, r in
...           [("bd", 1), ("bd", 2), ("bd", 3), ("bk", 1), ("bk", 2)]]
>>> selection = choose_takes(labels)
>>> selection.kept, selection.unused
((0, 1, 3, 4), (2,))
>>> selection.summary()
'kept 2 of 2–3 takes per actor (common); 1 clips unused'
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..errors import MotionTensorError
from ..formats.naming import label_from_text

__all__ = ["TAKE_CHOICES", "TakeSelection", "choose_takes"]

#: The ``takes`` choices: keep the first common takes of every group, or every clip.
TAKE_CHOICES = ("common", "all")


def _take_key(value: Any):
    """Repetition order: numbers (and digit strings) numerically, then other labels as text."""
    if isinstance(value, str):
        value = label_from_text(value)
    return (0, value, "") if isinstance(value, (int, float)) else (1, 0, str(value))


@dataclass(frozen=True)
class TakeSelection:
    """The clips :func:`choose_takes` keeps.

    Attributes
    ----------
    kept, unused : tuple of int
        Indices into the labels given, in their order.
    per_group : int or None
        The takes kept of every group (k), None when every clip is kept.
    counts : tuple of int
        The fewest and the most takes a group has (``(0, 0)`` without clips).
    grouped_by : tuple of str
        The modes whose labels make a group (those with several values,
        else the first non-take mode).
    """

    kept: tuple[int, ...]
    unused: tuple[int, ...]
    per_group: int | None
    counts: tuple[int, int]
    grouped_by: tuple[str, ...]

    def summary(self) -> str:
        """``'kept 4 of 4–7 takes per actor (common); 9 clips unused'``, or '' when every clip is kept
        without choosing."""
        if self.per_group is None:
            return ""
        low, high = self.counts
        spread = f"{low}" if low == high else f"{low}–{high}"
        per = f" per {' and '.join(self.grouped_by)}" if self.grouped_by else ""
        text = f"kept {self.per_group} of {spread} takes{per} (common)"
        return text + (f"; {len(self.unused)} clips unused" if self.unused else "")


def choose_takes(labels: Sequence[Mapping], modes: Sequence[str] = ("actor", "style", "repetition"),
                 takes: str = "common", take_mode: str = "repetition") -> TakeSelection:
    """The clips a tensor over ``modes`` is built from under the ``takes`` choice.

    Parameters
    ----------
    labels : sequence of mapping
        Each clip's labels (``Motion.labels``, or a clip list's), with a value
        for every mode in ``modes``.
    modes : sequence of str
        The natural modes of the tensor.
    takes : {"common", "all"}
        ``"common"``: the first k takes of every group (see the module
        docstring); ``"all"``: every clip (grid cells without one are then
        the caller's to refuse or impute).
    take_mode : str
        The mode that numbers the takes.  When it is not among ``modes``
        every clip is kept.

    Raises
    ------
    MotionTensorError
        An unknown ``takes``, or a clip without a label for one of ``modes``.
    """
    if takes not in TAKE_CHOICES:
        raise MotionTensorError(f"takes must be one of {TAKE_CHOICES}, got {takes!r}")
    modes = tuple(modes)
    unlabelled = [str(i) for i, clip in enumerate(labels) if any(m not in clip for m in modes)]
    if unlabelled:
        raise MotionTensorError(f"clips {', '.join(unlabelled)} lack labels for modes {modes}")
    everything = tuple(range(len(labels)))
    if takes == "all" or take_mode not in modes or not labels:
        return TakeSelection(everything, (), None, (0, 0), ())
    others = tuple(m for m in modes if m != take_mode)
    groups: dict[tuple, list[int]] = {}
    for i, clip in enumerate(labels):
        groups.setdefault(tuple(clip[m] for m in others), []).append(i)
    counts = sorted(len(group) for group in groups.values())
    k = counts[0]
    kept = sorted(i for group in groups.values()
                  for i in sorted(group, key=lambda i: _take_key(labels[i][take_mode]))[:k])
    varied = tuple(m for j, m in enumerate(others) if len({key[j] for key in groups}) > 1)
    return TakeSelection(tuple(kept), tuple(sorted(set(everything) - set(kept))), k,
                         (counts[0], counts[-1]), varied or others[:1])
