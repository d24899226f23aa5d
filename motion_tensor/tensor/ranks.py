"""Rank settings: which rank each mode of a model keeps, as a user writes them.

``"frame=12 dof=16"`` is one setting (modes not named keep full rank);
``"frame=12 dof=16; actor=2"`` a list of them, as a rating session compares
and Compare reads one.  :func:`format_ranks` writes what
:func:`parse_rank_setting` reads.

Examples
--------
>>> parse_rank_settings("frame=12 dof=16; actor=2", {"frame": 60, "dof": 119, "actor": 3})
[{'frame': 12, 'dof': 16}, {'actor': 2}]
>>> format_ranks({"frame": 12, "dof": 16})
'frame=12 dof=16'
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping

from ..errors import MotionTensorError, quoted

__all__ = ["format_ranks", "parse_rank_setting", "parse_rank_settings"]

_RANK_ITEM = re.compile(r"([^\s,;=]+)\s*=\s*([^\s,;=]+)")


def _mode_sizes(sizes) -> dict[str, int] | None:
    """Mode -> the largest rank it takes, from a MotionModel or a mapping (``None``: no bounds)."""
    if sizes is None:
        return None
    if hasattr(sizes, "full_ranks"):
        return dict(sizes.full_ranks)
    return {str(mode): int(size) for mode, size in dict(sizes).items()}


def format_ranks(ranks: Mapping[str, int]) -> str:
    """``{"frame": 12, "dof": 16}`` -> ``"frame=12 dof=16"`` (what :func:`parse_rank_setting` reads)."""
    return " ".join(f"{mode}={rank}" for mode, rank in ranks.items())


def parse_rank_setting(text: str, sizes=None, where: str = "ranks") -> dict[str, int]:
    """One rank setting, ``"frame=12 dof=16"`` -> ``{"frame": 12, "dof": 16}``.

    Items are separated by spaces or commas, with spaces allowed around
    ``=``.  Every mode appears once, with a whole-number rank of at least 1.

    Parameters
    ----------
    text : str
    sizes : MotionModel or mapping of mode to int, optional
        The modes there are and the largest rank of each (a model's
        :attr:`~motion_tensor.MotionModel.full_ranks`); without it only the
        syntax is checked.
    where : str
        How messages name the setting, e.g. ``"setting 2"`` or ``"ratings.csv:4"``.

    Raises
    ------
    MotionTensorError
        Naming ``where``, the input (cut to 40 characters) and what was
        expected: an item that is not ``mode=rank``, a mode given twice, a
        mode the model lacks, a rank out of range (with the allowed range).
    """
    maxima = _mode_sizes(sizes)
    items = list(_RANK_ITEM.finditer(text))
    leftover = _RANK_ITEM.sub(" ", text).replace(",", " ").strip()
    if leftover or not items:
        raise MotionTensorError(f"{where} {quoted(text)}: expected mode=rank items such as "
                                f"'frame=12 dof=16'")
    ranks: dict[str, int] = {}
    for item in items:
        mode, value = item.groups()
        if maxima is not None and mode not in maxima:
            raise MotionTensorError(f"{where} names mode {quoted(mode, 20)}; the model's modes are "
                                    f"{', '.join(maxima)}")
        if mode in ranks:
            raise MotionTensorError(f"{where} {quoted(text)} gives {mode} twice")
        if not value.lstrip("+-").isdigit():
            raise MotionTensorError(f"{where}: rank of {mode} must be a whole number, got "
                                    f"{quoted(value, 20)}")
        rank = int(value) if len(value) < 20 else None
        top = maxima[mode] if maxima is not None else math.inf
        if rank is None or not 1 <= rank <= top:
            allowed = f"1 to {top}" if maxima is not None else "at least 1"
            raise MotionTensorError(f"{where}: rank {mode}={quoted(value, 20)[1:-1]} is out of range: "
                                    f"{mode} takes {allowed}")
        ranks[mode] = rank
    return ranks


def parse_rank_settings(text: str, sizes=None) -> list[dict[str, int]]:
    """Rank settings separated by ``;`` (or new lines): ``"frame=12 dof=16; actor=2"`` -> a list of dicts.

    Each setting is read by :func:`parse_rank_setting` (messages say "setting
    2"); empty settings (a trailing ``;``) are skipped; a setting that
    repeats an earlier one is refused, since a session rates each (clip,
    ranks) pair once.
    """
    parts = [part for part in re.split(r"[;\n]", text) if part.strip()]
    if not parts:
        raise MotionTensorError(f"rank settings {quoted(text)}: expected settings such as "
                                f"'frame=12 dof=16; actor=2'")
    settings: list[dict[str, int]] = []
    for number, part in enumerate(parts, start=1):
        ranks = parse_rank_setting(part.strip(), sizes, where=f"setting {number}")
        if ranks in settings:
            raise MotionTensorError(f"setting {number} ({format_ranks(ranks)}) repeats setting "
                                    f"{settings.index(ranks) + 1}")
        settings.append(ranks)
    return settings
