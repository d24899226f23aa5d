"""The paper's published figures and the settings of ours they compare with.

Krüger, Tautges, Müller & Weber, "Multi-Mode Tensor Representation of Motion
Data", JVRB 5(5), 2008.  ``paper_tables.tsv`` copies its Tables 1-3 (one row
per truncation: core, entries, core %, memory %, E_total, visual rating) and
``paper_table4.tsv`` its Table 4 (MATLAB seconds of PCA and N-mode SVD), as
printed, slips included: these are reference data cited from the paper, not
motion capture.

The paper's tensors (its §4.3; :data:`PAPER_TENSORS`):

- Table 1, walk: 60 x 119 x 5 x 4 x 3 (frame x DOF x actor x style x
  repetition), 7140 x 5 x 4 x 3 in the data layout.  Its frame x DOF rows
  fit 95 frames, not 60 (:data:`WALK_FRAME_DOF_ROWS_SHAPE`).
- Table 2, grab: 71 x 119 x 5 x 3 x 3, 8449 x 5 x 3 x 3 in the data layout.
- Table 3, cartwheel: 7497 x 4 x 1 x 3 (its core printed without the style
  mode); no tensor of ours stands for it.

A row of ours has a counterpart (:func:`paper_counterpart`) when it truncates
the same mode(s) as a row of Table 1 or 2, to the same rank where the mode has
the paper's size and to the same fraction of the full rank (rounded) where it
has another; the table of the same class is preferred.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from ..ratings import RATING_SCALE, visibility_threshold
from ..tensor.decomposition import full_ranks
from ..tensor.metrics import memory_percent

__all__ = ["PAPER_CITATION", "PaperTensor", "PAPER_TENSORS", "WALK_FRAME_DOF_ROWS_SHAPE", "PaperRow",
           "paper_rows", "paper_table4", "paper_counterpart", "paper_settings",
           "paper_visibility_thresholds", "BELOW_GOOD_GRADE"]

PAPER_CITATION = ("Krüger, Tautges, Müller & Weber, \"Multi-Mode Tensor Representation of Motion Data\", "
                  "JVRB 5(5), 2008")
_HERE = Path(__file__).resolve().parent


@dataclass(frozen=True)
class PaperTensor:
    """One of the paper's tensors: its class, frame x DOF and data-layout shapes, natural modes."""

    table: int
    motion_class: str
    frame_dof: tuple[int, ...] | None
    data: tuple[int, ...]
    natural: tuple[str, ...]

    def describe(self) -> str:
        sizes = " x ".join(map(str, self.frame_dof)) + "; " if self.frame_dof else ""
        return f"Table {self.table} {self.motion_class} ({sizes}{' x '.join(map(str, self.data))} data layout)"


PAPER_TENSORS = {
    1: PaperTensor(1, "walk", (60, 119, 5, 4, 3), (7140, 5, 4, 3), ("actor", "style", "repetition")),
    2: PaperTensor(2, "grab", (71, 119, 5, 3, 3), (8449, 5, 3, 3), ("actor", "style", "repetition")),
    3: PaperTensor(3, "cartwheel", None, (7497, 4, 1, 3), ("actor", "style", "repetition")),
}
#: The tensor Table 1's frame x DOF rows fit (the paper's slip: its text says 60 frames).
WALK_FRAME_DOF_ROWS_SHAPE = (95, 119, 5, 4, 3)
#: "Below good" on the paper's scale: satisfying (grade 4) or worse.
BELOW_GOOD_GRADE = 4
_GRADE_OF_NAME = {name.lower(): grade for grade, (_, name, _) in enumerate(RATING_SCALE, start=1)}


@dataclass(frozen=True)
class PaperRow:
    """One row of the paper's Tables 1-3, its numbers as printed (text)."""

    table: int
    motion_class: str
    truncated: str
    core_dims: str
    core_entries: str
    core_percent: str
    memory_percent: str
    e_total: str
    visual_rating: str

    @property
    def core(self) -> tuple[int, ...]:
        return tuple(int(n) for n in self.core_dims.split("x"))

    @property
    def layout(self) -> str:
        """``"data"`` for the data-layout rows, ``"frame_dof"`` for Table 1's frame+dof and Table 2's dof rows."""
        return "frame_dof" if self.truncated in ("dof", "frame+dof") else "data"

    @property
    def modes(self) -> tuple[str, ...]:
        natural = PAPER_TENSORS[self.table].natural
        if self.layout == "frame_dof":
            return ("frame", "dof") + natural
        # Table 3 prints its core without the style mode of size 1
        return ("data",) + tuple(m for m in natural if len(self.core) == 4 or m != "style")

    @property
    def shape(self) -> tuple[int, ...]:
        """The paper's tensor the row's core belongs to (the one its memory % fits)."""
        tensor = PAPER_TENSORS[self.table]
        if self.truncated == "frame+dof":
            return WALK_FRAME_DOF_ROWS_SHAPE
        if self.layout == "frame_dof":
            return tensor.frame_dof
        return tuple(n for m, n in zip(("data",) + tensor.natural, tensor.data) if m in self.modes)

    @property
    def full(self) -> dict[str, int]:
        """The full rank of each mode of the paper's tensor (the data mode's: its number of motions)."""
        return dict(zip(self.modes, full_ranks(self.shape)))

    @property
    def beyond_full_rank(self) -> bool:
        """A core larger than the tensor's rank (Table 2's data 60, 55, 50 of 45 motions): not a truncation."""
        return any(r > self.full[m] for m, r in zip(self.modes, self.core))

    @property
    def ranks(self) -> dict[str, int]:
        """The truncated modes and their ranks ({} for the full-rank row)."""
        return {m: r for m, r in zip(self.modes, self.core) if r < self.full[m]}

    @property
    def grade(self) -> int:
        return _GRADE_OF_NAME[self.visual_rating]

    def formula_memory_percent(self) -> float:
        """Memory % by the formula 100 (Π rᵢ + Σ nᵢ rᵢ) / Π nᵢ on the row's tensor (checks the printed one)."""
        return memory_percent(self.shape, self.core)

    def setting(self) -> str:
        """E.g. ``"Table 2 grab: dof 61 of 119"``, ``"Table 1 walk: full rank (data 60 of 60)"``."""
        ranks = self.ranks
        if ranks:
            text = ", ".join(f"{m} {r} of {self.full[m]}" for m, r in ranks.items())
        else:
            text = f"full rank (data {self.core[0]} of {self.full['data']})"
        return f"Table {self.table} {self.motion_class}: {text}"


def _read_tsv(name: str) -> list[dict[str, str]]:
    with open(_HERE / name, encoding="utf-8", newline="") as file:
        return list(csv.DictReader((line for line in file if not line.startswith("#")), delimiter="\t"))


@cache
def paper_rows() -> tuple[PaperRow, ...]:
    """Every row of the paper's Tables 1-3, in the paper's order."""
    return tuple(PaperRow(int(r["table"]), r["class"], r["truncated"], r["core_dims"], r["core_entries"],
                          r["core_percent"], r["memory_percent"], r["e_total_deg"], r["visual_rating"])
                 for r in _read_tsv("paper_tables.tsv"))


@cache
def paper_table4() -> tuple[dict[str, str], ...]:
    """Table 4's rows: ``motion_matrix``, ``pca_seconds``, ``core_tensor``, ``nmode_svd_seconds`` (text)."""
    return tuple(_read_tsv("paper_table4.tsv"))


def _our_rank(paper_rank: int, paper_full: int, our_full: int) -> int:
    """Our rank at the paper's: the same rank where the mode has the paper's size, else the same fraction."""
    return paper_rank if our_full == paper_full else round(paper_rank * our_full / paper_full)


def _comparable(row: PaperRow, layout: str, modes) -> bool:
    return row.table in (1, 2) and row.layout == layout and not row.beyond_full_rank \
        and set(row.ranks) <= set(modes)


def paper_settings(layout: str, full: dict[str, int], modes, motion_class: str | None = None) -> list[dict]:
    """Our rank settings that stand for rows of the paper's Tables 1 and 2 (see :func:`paper_counterpart`).

    ``modes`` are the modes of ours that may be truncated; each setting truncates at least one mode below
    ``full``.  Settings that round to the same ranks are listed once.
    """
    settings = []
    for row in paper_rows():
        if not row.ranks or not _comparable(row, layout, modes):
            continue
        ranks = {m: _our_rank(r, row.full[m], full[m]) for m, r in row.ranks.items()}
        if all(1 <= r < full[m] for m, r in ranks.items()) and ranks not in settings:
            settings.append(ranks)
    return settings


def paper_counterpart(layout: str, ranks: dict[str, int], full: dict[str, int],
                      motion_class: str | None = None) -> PaperRow | None:
    """The paper's row a truncation of ours stands for, or None.

    Parameters
    ----------
    layout : {"frame_dof", "data"}
        Our tensor's layout: data-layout rows compare with the paper's data-layout rows (Tables 1-2's
        data mode, Table 1's natural modes), frame x DOF rows with Table 1's frame+dof and Table 2's dof
        rows.
    ranks : dict
        Our truncated modes and ranks ({}: full rank, the counterpart of the paper's data mode at its
        number of motions).
    full : dict
        Our tensor's full rank per mode.
    motion_class : {"walk", "grab"} or None
        The paper's class our tensor stands for: its table wins when both tables have the setting.

    Returns
    -------
    PaperRow or None
        The row truncating the same modes, each to our rank where our mode has the paper's full rank and
        to the same fraction (ours rounded) where it has another; of several, the one of
        ``motion_class``, then the nearest in fraction.  Table 3 (cartwheel) has no counterpart here.
    """
    candidates = []
    for row in paper_rows():
        if not _comparable(row, layout, full) or set(row.ranks) != set(ranks):
            continue
        if not ranks and "data" not in row.full:
            continue
        if not ranks and row.core[0] != row.full["data"]:
            continue
        if any(_our_rank(r, row.full[m], full[m]) != ranks[m] for m, r in row.ranks.items()):
            continue
        distance = sum(abs(r / row.full[m] - ranks[m] / full[m]) for m, r in row.ranks.items())
        candidates.append((row.motion_class != motion_class, distance, row.table, row))
    return min(candidates, key=lambda c: c[:3])[3] if candidates else None


def paper_visibility_thresholds() -> dict[str, float | None]:
    """The E_total (°) from which the paper rates reconstructions below "good", per table and overall.

    The paper's ratings against its E_total, by the monotone fit of
    :func:`motion_tensor.ratings.visibility_threshold` with grade 4
    ("satisfying") or worse counting as below good.
    """
    rows = paper_rows()
    groups = {f"Table {t} {PAPER_TENSORS[t].motion_class}": [r for r in rows if r.table == t] for t in (1, 2, 3)}
    groups["Tables 1-3"] = list(rows)
    return {name: visibility_threshold([float(r.e_total) for r in members], [r.grade for r in members],
                                       BELOW_GOOD_GRADE)
            for name, members in groups.items()}
