"""The ratings CSV (the experimenter's: clip, ranks, side, E_mot) and the blind rater's sheet (pair numbers).

:func:`session_rows` turns a session into rows of the ratings CSV, with the
memory and E_mot of every pair computed on the model;
:func:`write_ratings_csv` and :func:`read_ratings_csv` are the CSV's one
writer and one reader (columns :data:`CSV_COLUMNS`).  The rater gets only
:func:`write_rating_sheet`'s sheet (columns :data:`SHEET_COLUMNS`);
:func:`import_ratings` joins a filled sheet or a ratings CSV with the session.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace

from ..errors import MotionTensorError, quoted
from ..files import atomic_write
from ..tensor.metrics import e_mot
from ..tensor.ranks import format_ranks, parse_rank_setting
from .scale import CANNOT_TELL, grade_of, parse_rating
from .session import SIDES, RatingSession, check_pairs, clip_cells, pair_key

__all__ = ["CSV_COLUMNS", "SHEET_COLUMNS", "RatingRow", "SheetRow", "session_rows", "ratings_csv_text",
           "write_ratings_csv", "read_ratings_csv", "write_rating_sheet", "read_rating_sheet",
           "import_ratings"]

#: Columns of the ratings CSV, in the order the writer puts them (the reader takes any order).
CSV_COLUMNS = ("rater", "clip", "ranks", "memory_percent", "e_mot", "original_side", "rating",
               "seconds_watched")
#: Columns of the rater's sheet: the pair's number in showing order (the video ``pair_NN``) and the
#: answers; nothing that tells which clip, ranks or side a pair is.
SHEET_COLUMNS = ("pair", "rating", "seconds_watched")


@dataclass
class RatingRow:
    """One row of the ratings CSV.  Empty cells are ``None``; ``where`` is ``file:line`` when read."""

    rater: str
    clip: str
    ranks: dict[str, int]
    memory_percent: float | None
    e_mot: float | None
    original_side: str | None
    rating: str | None
    seconds_watched: float | None
    where: str = field(default="", compare=False)

    @property
    def grade(self) -> int | None:
        """1-6, or ``None`` when unrated or "cannot tell"."""
        return None if self.rating is None else grade_of(self.rating)


def session_rows(session: RatingSession, model=None) -> list[RatingRow]:
    """The session's pairs as CSV rows, in showing order.

    With ``model``, each row gets the memory % of the model truncated to its
    ranks and the E_mot (:func:`~motion_tensor.tensor.metrics.e_mot`) between
    the clip's aligned original and its reconstruction at those ranks, as the
    Compare panel shows them.  The rows name each pair's clip, ranks and
    original side: they are the experimenter's, not the rater's (who gets
    :func:`write_rating_sheet`'s sheet).
    """
    if model is not None:
        check_pairs(model, [e.clip for e in session.entries], [e.ranks for e in session.entries])
        cells = clip_cells(model)
        truncated = {}  # one truncation per rank setting
    rows = []
    for entry in session.entries:
        memory = error = None
        if model is not None:
            setting = frozenset(entry.ranks.items())
            if setting not in truncated:
                truncated[setting] = model.truncate(entry.ranks)
            cell = cells[entry.clip]
            memory = truncated[setting].memory_percent()
            error = e_mot(model.tensor.motion(cell), truncated[setting].reconstruct(cell))
        rows.append(RatingRow(session.rater, entry.clip, dict(entry.ranks), memory, error, entry.original_side,
                              entry.rating, entry.seconds_watched))
    return rows


def _cell(value: float | str | None, form: str = "") -> str:
    if value is None:
        return ""
    return format(value, form) if form else str(value)


def ratings_csv_text(rows: Iterable[RatingRow]) -> str:
    """The CSV text of ``rows`` under :data:`CSV_COLUMNS`; ratings as grades 1-6 or 'cannot tell'."""
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for row in rows:
        rating = None if row.rating is None else (CANNOT_TELL[1].lower() if row.grade is None else row.grade)
        writer.writerow([row.rater, row.clip, format_ranks(row.ranks), _cell(row.memory_percent, ".4f"),
                         _cell(row.e_mot, ".6g"), _cell(row.original_side), _cell(rating),
                         _cell(row.seconds_watched, ".1f")])
    return text.getvalue()


def write_ratings_csv(path: str | os.PathLike, rows: Iterable[RatingRow]) -> None:
    """Write the ratings CSV atomically (a failure leaves any existing file as it was)."""
    text = ratings_csv_text(rows)
    with atomic_write(path, "w", newline="") as file:
        file.write(text)


def _number(text: str, where: str, column: str, minimum: float | None = 0.0) -> float | None:
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or (minimum is not None and value < minimum):
        raise MotionTensorError(f"{where}: {column} must be a number >= {minimum:g}, got {quoted(text, 20)}")
    return value


def _csv_header(path: str | os.PathLike):
    """``(shown path, csv reader past the header, header)`` of a UTF-8 CSV file; empty: header ``[]``."""
    shown = os.fspath(path)
    try:
        with open(path, encoding="utf-8-sig", newline="") as file:
            text = file.read()
    except OSError as err:
        raise MotionTensorError(f"{shown}: cannot read the ratings: {err.strerror or err}") from None
    except UnicodeDecodeError as err:
        raise MotionTensorError(f"{shown}: not UTF-8 text ({err.reason} at byte {err.start})") from None
    reader = csv.reader(io.StringIO(text))
    try:
        header = [name.strip() for name in next(reader)]
    except StopIteration:
        header = []
    except csv.Error as err:
        raise MotionTensorError(f"{shown}:1: not valid CSV ({err})") from None
    return shown, reader, header


def _csv_reader(path: str | os.PathLike, columns: Sequence[str]):
    """:func:`_csv_header`, the header checked to hold exactly ``columns`` (any order)."""
    shown, reader, header = _csv_header(path)
    if not header:
        raise MotionTensorError(f"{shown}: empty file; expected the header {','.join(columns)}")
    unknown = [name for name in header if name not in columns]
    missing = [name for name in columns if name not in header]
    repeated = sorted({name for name in header if header.count(name) > 1})
    if unknown or missing or repeated:
        problems = [f"{kind} column{'s' * (len(names) > 1)} {', '.join(map(quoted, names))}"
                    for kind, names in (("unknown", unknown), ("missing", missing), ("repeated", repeated))
                    if names]
        raise MotionTensorError(f"{shown}:1: " + "; ".join(problems) +
                                f"; expected the columns {', '.join(columns)}")
    return shown, reader, header


def _records(path: str | os.PathLike, columns: Sequence[str]):
    """``(file:line, cell by column)`` for every row of a CSV holding exactly ``columns``; blank rows skipped."""
    shown, reader, header = _csv_reader(path, columns)
    try:
        for cells in reader:
            where = f"{shown}:{reader.line_num}"
            if not any(cell.strip() for cell in cells):
                continue
            if len(cells) != len(header):
                raise MotionTensorError(f"{where}: {len(cells)} cells, expected {len(header)} "
                                        f"({', '.join(header)})")
            yield where, {name: cell.strip() for name, cell in zip(header, cells)}
    except csv.Error as err:
        raise MotionTensorError(f"{shown}:{reader.line_num}: not valid CSV ({err})") from None


def _rating(text: str, where: str) -> str | None:
    """The rating key of a cell (:func:`parse_rating`), ``None`` when empty; errors name ``where``."""
    try:
        return parse_rating(text) if text else None
    except MotionTensorError as err:
        raise MotionTensorError(f"{where}: {err}") from None


def read_ratings_csv(path: str | os.PathLike) -> list[RatingRow]:
    """The rows of a ratings CSV, every cell checked.

    The header must hold exactly :data:`CSV_COLUMNS`, in any order; unknown
    and missing columns are refused, naming them.  Cells may be empty (a
    pair not rated yet) except ``clip`` and ``ranks``.  Ratings
    are read by :func:`parse_rating`.  Any bad cell raises a
    :class:`MotionTensorError` naming ``file:line``, the column and what was
    expected; nothing is returned then.
    """
    rows = []
    for where, value in _records(path, CSV_COLUMNS):
        if not value["clip"]:
            raise MotionTensorError(f"{where}: clip is empty")
        side = value["original_side"].upper() or None
        if side is not None and side not in SIDES:
            raise MotionTensorError(f"{where}: original_side must be A or B, got "
                                    f"{quoted(value['original_side'], 20)}")
        rows.append(RatingRow(
            value["rater"], value["clip"], parse_rank_setting(value["ranks"], where=f"{where}: ranks"),
            _number(value["memory_percent"], where, "memory_percent"),
            _number(value["e_mot"], where, "e_mot"), side, _rating(value["rating"], where),
            _number(value["seconds_watched"], where, "seconds_watched"), where))
    return rows


@dataclass
class SheetRow:
    """One filled row of the rater's sheet: the pair's number (1-based, showing order) and the answers."""

    pair: int
    rating: str | None
    seconds_watched: float | None
    where: str = field(default="", compare=False)


def write_rating_sheet(path: str | os.PathLike, session: RatingSession) -> None:
    """Write the rater's blank sheet: one row per pair number, empty rating columns (:data:`SHEET_COLUMNS`).

    Nothing in it tells a pair's clip, ranks or original side; :func:`import_ratings`
    joins the filled sheet with the session (the key) by pair number.
    """
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(SHEET_COLUMNS)
    writer.writerows([number, "", ""] for number in range(1, len(session.entries) + 1))
    with atomic_write(path, "w", newline="") as file:
        file.write(text.getvalue())


def read_rating_sheet(path: str | os.PathLike) -> list[SheetRow]:
    """The rows of a filled rating sheet, every cell checked (see :func:`read_ratings_csv`).

    Pair numbers are whole numbers from 1; a rating is read by
    :func:`parse_rating`; empty cells are ``None``.
    """
    rows = []
    for where, value in _records(path, SHEET_COLUMNS):
        if not value["pair"].isdigit() or int(value["pair"]) < 1:
            raise MotionTensorError(f"{where}: pair must be a pair number 1, 2, ..., got "
                                    f"{quoted(value['pair'], 20)}")
        rows.append(SheetRow(int(value["pair"]), _rating(value["rating"], where),
                             _number(value["seconds_watched"], where, "seconds_watched"), where))
    return rows


def _sheet_updates(session: RatingSession, rows: Sequence[SheetRow]) -> dict[int, SheetRow]:
    """Entry index -> its sheet row, every row checked against the session."""
    updates: dict[int, SheetRow] = {}
    n_pairs = len(session.entries)
    for row in rows:
        where = row.where or f"row for pair {row.pair}"
        if not 1 <= row.pair <= n_pairs:
            raise MotionTensorError(f"{where}: pair {row.pair} is not in the session, which has pairs 1 to "
                                    f"{n_pairs}: is this the sheet of another session?")
        k = row.pair - 1
        if k in updates:
            raise MotionTensorError(f"{where}: pair {row.pair} is rated again (first at "
                                    f"{updates[k].where or 'an earlier row'})")
        updates[k] = row
    return updates


def _csv_updates(session: RatingSession, rows: Sequence[RatingRow]) -> dict[int, RatingRow]:
    """Entry index -> its ratings-CSV row, matched by clip and ranks, every row checked."""
    index = {pair_key(e.clip, e.ranks): k for k, e in enumerate(session.entries)}
    updates: dict[int, RatingRow] = {}
    for row in rows:
        where = row.where or f"row for {row.clip}"
        key = pair_key(row.clip, row.ranks)
        if key not in index:
            raise MotionTensorError(f"{where}: {row.clip} at {format_ranks(row.ranks)} is not a pair of "
                                    f"the session")
        k = index[key]
        if k in updates:
            raise MotionTensorError(f"{where}: {row.clip} at {format_ranks(row.ranks)} is rated again "
                                    f"(first at {updates[k].where or 'an earlier row'})")
        entry = session.entries[k]
        if row.original_side is not None and row.original_side != entry.original_side:
            raise MotionTensorError(f"{where}: original_side {row.original_side} contradicts the "
                                    f"session, which shows the original as {entry.original_side}")
        if row.rater and session.rater and row.rater != session.rater:
            raise MotionTensorError(f"{where}: rater {quoted(row.rater, 20)} is not the session's rater "
                                    f"{quoted(session.rater, 20)}")
        updates[k] = row
    return updates


def import_ratings(session: RatingSession,
                   ratings: str | os.PathLike | Iterable[RatingRow | SheetRow]) -> RatingSession:
    """A copy of ``session`` with the ratings and watching times of a filled sheet or a ratings CSV.

    ``ratings`` is a path (a rater's sheet when its header has ``pair``, else
    a ratings CSV) or rows of either kind.  Sheet rows are joined with the
    session by pair number (the session is the key: it knows each pair's
    clip, ranks and side); ratings-CSV rows by clip and ranks (in any mode
    order).  Every row is checked before anything is taken: a pair the
    session lacks, a pair given twice, an original side or rater that
    contradicts the session raises, naming the row's line.  Empty cells
    leave the entry as it was.
    """
    if isinstance(ratings, (str, os.PathLike)):
        _, _, header = _csv_header(ratings)
        rows = read_rating_sheet(ratings) if "pair" in header else read_ratings_csv(ratings)
    else:
        rows = list(ratings)
    sheet = [row for row in rows if isinstance(row, SheetRow)]
    if sheet and len(sheet) < len(rows):
        raise MotionTensorError("import_ratings takes the rows of a sheet or of a ratings CSV, not both")
    updates = _sheet_updates(session, sheet) if sheet else _csv_updates(session, rows)
    entries = []
    for k, entry in enumerate(session.entries):
        row = updates.get(k)
        if row is not None:
            entry = replace(entry, ranks=dict(entry.ranks),
                            rating=entry.rating if row.rating is None else row.rating,
                            seconds_watched=entry.seconds_watched if row.seconds_watched is None
                            else row.seconds_watched)
        entries.append(entry)
    return replace(session, entries=entries)
