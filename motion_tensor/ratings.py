"""Visual ratings of reconstructions: rank settings, blind A/B session plans, the ratings CSV, analysis.

The paper rates a reconstruction by watching it beside the original on a
six-grade scale (Krüger et al. 2008, §4.3).  This module is the core of that
workflow; the Blender layer renders and shows what it plans.

- :func:`parse_rank_settings` reads the rank settings a session compares,
  ``"frame=12 dof=16; frame=32 dof=60; actor=2"`` (modes not named keep full
  rank).
- :func:`rating_session` plans a session: every (clip, ranks) pair once, in a
  seeded random order, the original shown as "A" or "B" at random (balanced).
  A :class:`RatingSession` saves to and loads from JSON and takes the
  ratings back from a CSV (:func:`import_ratings`).
- A blind session rated outside Blender hands the rater only the videos and
  a sheet of pair numbers (:func:`write_rating_sheet`, columns
  :data:`SHEET_COLUMNS`); what each pair is stays in the session, saved as the
  key file beside the rater's folder (:func:`key_path`), and
  :func:`import_ratings` joins the filled sheet with it.
- :func:`session_rows` turns a session into rows of the ratings CSV, with the
  memory and E_mot of every pair computed on the model;
  :func:`write_ratings_csv` and :func:`read_ratings_csv` are the CSV's one
  writer and one reader (columns :data:`CSV_COLUMNS`).
- :func:`analyse_ratings` sets the ratings against E_mot: Spearman's rank
  correlation, and the E_mot from which raters see a difference (where a
  monotone fit of the share of grades 3-6 passes one half) and
  :func:`write_ratings_analysis` writes it as markdown and a plot;
  ``python -m motion_tensor ratings ratings.csv --out DIR`` runs both.

Examples
--------
>>> settings = parse_rank_settings("frame=12 dof=16; actor=2", {"frame": 60, "dof": 119, "actor": 3})
>>> settings
[{'frame': 12, 'dof': 16}, {'actor': 2}]
>>> session = rating_session(["walk", "jump"], settings, seed=7)
>>> len(session.entries), sorted({e.original_side for e in session.entries})
(4, ['A', 'B'])
>>> format_ranks(session.entries[0].ranks) in ("frame=12 dof=16", "actor=2")
True
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import secrets
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .errors import FileWriteError, MotionTensorError
from .files import atomic_write

__all__ = [
    "RATING_SCALE", "CANNOT_TELL", "CSV_COLUMNS", "SESSION_FORMAT", "grade_of", "parse_rating",
    "format_ranks", "parse_rank_setting", "parse_rank_settings", "RatingEntry", "RatingSession",
    "rating_session", "model_clips", "load_session", "RatingRow", "session_rows", "ratings_csv_text",
    "write_ratings_csv", "read_ratings_csv", "SHEET_COLUMNS", "SheetRow", "key_path", "write_rating_sheet",
    "read_rating_sheet", "import_ratings", "SettingSummary", "RatingsAnalysis",
    "analyse_ratings", "visibility_threshold", "ratings_markdown", "write_ratings_analysis",
]

#: The paper's six grades, best first, as ``(key, name, description)``: grade ``n`` is entry ``n - 1``.
RATING_SCALE = (
    ("EXCELLENT", "Excellent", "No visible difference"),
    ("VERY_GOOD", "Very Good", "Hardly visible differences"),
    ("GOOD", "Good", "Small differences"),
    ("SATISFYING", "Satisfying", "Visible differences, motion intact"),
    ("SUFFICIENT", "Sufficient", "Clear differences, motion still recognisable"),
    ("POOR", "Poor", "The motion is lost"),
)
#: The answer outside the scale: counted, but not set against E_mot.
CANNOT_TELL = ("CANNOT_TELL", "Cannot tell", "The rater could not judge this pair")
#: Columns of the ratings CSV, in the order the writer puts them (the reader takes any order).
CSV_COLUMNS = ("rater", "clip", "ranks", "memory_percent", "e_mot", "original_side", "rating",
               "seconds_watched")
#: Columns of the rater's sheet: the pair's number in showing order (the video ``pair_NN``) and the
#: answers; nothing that tells which clip, ranks or side a pair is.
SHEET_COLUMNS = ("pair", "rating", "seconds_watched")
#: How the key file beside a rater's folder ends: ``session/`` -> ``session.key.json``.
KEY_SUFFIX = ".key.json"
SESSION_FORMAT = "motion-tensor-rating-session"
SESSION_FORMAT_VERSION = 1
SIDES = ("A", "B")

_GRADES = {key: grade for grade, (key, _, _) in enumerate(RATING_SCALE, start=1)}


def _word(text: str) -> str:
    """A rating as typed, folded: case, spaces, underscores and hyphens do not matter."""
    return re.sub(r"[\s_-]+", " ", text.strip().lower())


_RATING_WORDS = {_word(text): key for key, name, _ in RATING_SCALE + (CANNOT_TELL,) for text in (key, name)}
_RATING_WORDS.update({str(grade): key for key, grade in _GRADES.items()})


def grade_of(rating: str) -> int | None:
    """The grade 1-6 of a rating key (``"EXCELLENT"`` -> 1), ``None`` for "cannot tell"."""
    if rating == CANNOT_TELL[0]:
        return None
    if rating not in _GRADES:
        raise MotionTensorError(f"unknown rating key {_shown(str(rating), 20)}; expected one of "
                                f"{', '.join(_GRADES)} or {CANNOT_TELL[0]}")
    return _GRADES[rating]


def parse_rating(text: str) -> str:
    """The rating key of ``text``: a grade ``1``-``6``, a key or a name (any case), or "cannot tell"."""
    key = _RATING_WORDS.get(_word(str(text)))
    if key is None:
        raise MotionTensorError(f"rating {_shown(str(text), 20)}: expected a grade 1 to 6 "
                                f"({', '.join(name.lower() for _, name, _ in RATING_SCALE)}) or "
                                f"'cannot tell'")
    return key


# -- rank settings ------------------------------------------------------------------

_RANK_ITEM = re.compile(r"([^\s,;=]+)\s*=\s*([^\s,;=]+)")


def _shown(text: str, limit: int = 40) -> str:
    """User input to echo in a message, cut to ``limit`` characters."""
    return repr(text if len(text) <= limit else text[:limit - 3] + "...")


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
        raise MotionTensorError(f"{where} {_shown(text)}: expected mode=rank items such as "
                                f"'frame=12 dof=16'")
    ranks: dict[str, int] = {}
    for item in items:
        mode, value = item.groups()
        if maxima is not None and mode not in maxima:
            raise MotionTensorError(f"{where} names mode {_shown(mode, 20)}; the model's modes are "
                                    f"{', '.join(maxima)}")
        if mode in ranks:
            raise MotionTensorError(f"{where} {_shown(text)} gives {mode} twice")
        if not value.lstrip("+-").isdigit():
            raise MotionTensorError(f"{where}: rank of {mode} must be a whole number, got "
                                    f"{_shown(value, 20)}")
        rank = int(value) if len(value) < 20 else None
        top = maxima[mode] if maxima is not None else math.inf
        if rank is None or not 1 <= rank <= top:
            allowed = f"1 to {top}" if maxima is not None else "at least 1"
            raise MotionTensorError(f"{where}: rank {mode}={_shown(value, 20)[1:-1]} is out of range: "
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
        raise MotionTensorError(f"rank settings {_shown(text)}: expected settings such as "
                                f"'frame=12 dof=16; actor=2'")
    settings: list[dict[str, int]] = []
    for number, part in enumerate(parts, start=1):
        ranks = parse_rank_setting(part.strip(), sizes, where=f"setting {number}")
        if ranks in settings:
            raise MotionTensorError(f"setting {number} ({format_ranks(ranks)}) repeats setting "
                                    f"{settings.index(ranks) + 1}")
        settings.append(ranks)
    return settings


# -- sessions -----------------------------------------------------------------------

@dataclass
class RatingEntry:
    """One pair of a session: a clip at one rank setting, and the rater's answer.

    ``original_side`` is where the original is shown ("A" left, "B" right);
    ``rating`` a key of :data:`RATING_SCALE` or of :data:`CANNOT_TELL`, or
    ``None`` until rated; ``seconds_watched`` how long the pair was watched.
    """

    clip: str
    ranks: dict[str, int]
    original_side: str
    rating: str | None = None
    seconds_watched: float = 0.0

    def to_dict(self) -> dict:
        return {"clip": self.clip, "ranks": dict(self.ranks), "original_side": self.original_side,
                "rating": self.rating, "seconds_watched": self.seconds_watched}

    @classmethod
    def from_dict(cls, data, where: str = "entry") -> "RatingEntry":
        if not isinstance(data, Mapping):
            raise MotionTensorError(f"{where}: expected an object with clip, ranks, original_side")
        missing = [k for k in ("clip", "ranks", "original_side") if k not in data]
        if missing:
            raise MotionTensorError(f"{where}: missing {', '.join(missing)}")
        unknown = sorted(map(str, set(data) - {"clip", "ranks", "original_side", "rating",
                                               "seconds_watched"}))
        if unknown:
            raise MotionTensorError(f"{where}: unknown field(s) {', '.join(map(_shown, unknown))}")
        clip, ranks, side = data["clip"], data["ranks"], data["original_side"]
        if not isinstance(clip, str) or not clip:
            raise MotionTensorError(f"{where}: clip must be a non-empty text, got {clip!r}")
        if not isinstance(ranks, Mapping) or not ranks or any(
                not isinstance(r, int) or isinstance(r, bool) or r < 1 for r in ranks.values()):
            raise MotionTensorError(f"{where}: ranks must map modes to whole numbers >= 1, got {ranks!r}")
        if side not in SIDES:
            raise MotionTensorError(f"{where}: original_side must be 'A' or 'B', got {side!r}")
        rating = data.get("rating")
        if rating is not None and rating != CANNOT_TELL[0] and rating not in _GRADES:
            raise MotionTensorError(f"{where}: rating {rating!r} is not one of {', '.join(_GRADES)}, "
                                    f"{CANNOT_TELL[0]} or null")
        seconds = data.get("seconds_watched", 0.0)
        if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or \
                not math.isfinite(seconds) or seconds < 0:
            raise MotionTensorError(f"{where}: seconds_watched must be a number >= 0, got {seconds!r}")
        return cls(clip, {str(m): int(r) for m, r in ranks.items()}, side, rating, float(seconds))


@dataclass
class RatingSession:
    """A planned rating session: who rates, how it was shuffled, and its pairs in showing order."""

    rater: str
    seed: int
    blind: bool
    entries: list[RatingEntry] = field(default_factory=list)

    @property
    def n_rated(self) -> int:
        return sum(entry.rating is not None for entry in self.entries)

    def progress(self, index: int) -> str:
        """``"7 / 24"`` for the pair at 0-based ``index``."""
        return f"{index + 1} / {len(self.entries)}"

    def to_dict(self) -> dict:
        return {"format": SESSION_FORMAT, "format_version": SESSION_FORMAT_VERSION,
                "rater": self.rater, "seed": self.seed, "blind": self.blind,
                "entries": [entry.to_dict() for entry in self.entries]}

    @classmethod
    def from_dict(cls, data, where: str = "session") -> "RatingSession":
        """The session :meth:`to_dict` describes; a foreign or damaged one raises, naming ``where``."""
        if not isinstance(data, Mapping) or data.get("format") != SESSION_FORMAT:
            raise MotionTensorError(f"{where}: not a MotionTensor rating session (expected format "
                                    f"{SESSION_FORMAT!r})")
        version = data.get("format_version")
        if not isinstance(version, int) or isinstance(version, bool) or version < 1:
            raise MotionTensorError(f"{where}: format_version must be a whole number >= 1, got {version!r}")
        if version > SESSION_FORMAT_VERSION:
            raise MotionTensorError(f"{where}: session format version {version} is newer than this "
                                    f"MotionTensor reads ({SESSION_FORMAT_VERSION}); update MotionTensor")
        rater, seed, blind, entries = (data.get(k) for k in ("rater", "seed", "blind", "entries"))
        if not isinstance(rater, str):
            raise MotionTensorError(f"{where}: rater must be a text, got {rater!r}")
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise MotionTensorError(f"{where}: seed must be a whole number >= 0, got {seed!r}")
        if not isinstance(blind, bool):
            raise MotionTensorError(f"{where}: blind must be true or false, got {blind!r}")
        if not isinstance(entries, list):
            raise MotionTensorError(f"{where}: entries must be a list")
        parsed = [RatingEntry.from_dict(e, f"{where}: entry {k + 1}") for k, e in enumerate(entries)]
        seen: dict[tuple, int] = {}
        for number, entry in enumerate(parsed, start=1):
            key = _pair_key(entry.clip, entry.ranks)
            if key in seen:
                raise MotionTensorError(f"{where}: entry {number} repeats entry {seen[key]} "
                                        f"({entry.clip} at {format_ranks(entry.ranks)})")
            seen[key] = number
        return cls(rater, seed, blind, parsed)

    def save(self, path: str | os.PathLike) -> None:
        """Write the session as JSON atomically (e.g. as the key file, :func:`key_path`)."""
        with atomic_write(path, "w") as file:
            json.dump(self.to_dict(), file, indent=1)
            file.write("\n")


def load_session(path: str | os.PathLike) -> RatingSession:
    """The session saved at ``path`` by :meth:`RatingSession.save`."""
    shown = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as file:
            data = json.load(file)
    except OSError as err:
        raise MotionTensorError(f"{shown}: cannot read the session: {err.strerror or err}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise MotionTensorError(f"{shown}: not a JSON session file ({err})") from None
    return RatingSession.from_dict(data, where=shown)


def _pair_key(clip: str, ranks: Mapping[str, int]) -> tuple:
    """A (clip, ranks) pair independent of the order the ranks' modes were written in."""
    return clip, frozenset(ranks.items())


def _clip_cells(model) -> dict[str, tuple[int, ...]]:
    """Clip name -> grid cell, for the recorded (not imputed) cells of a model's tensor."""
    tensor = model.tensor
    return {str(tensor.names[cell]): cell for cell in tensor.cells()
            if tensor.observed[cell] and tensor.names[cell]}


def model_clips(model) -> list[str]:
    """The names of the clips a model was built from (its recorded cells), in grid order."""
    return list(_clip_cells(model))


def _check_pairs(model, clips: Sequence[str], settings: Sequence[Mapping[str, int]]) -> None:
    known = _clip_cells(model)
    missing = [clip for clip in clips if clip not in known]
    if missing:
        listed = ", ".join(list(known)[:8]) + (", ..." if len(known) > 8 else "")
        raise MotionTensorError(f"clip {_shown(missing[0])} is not a recorded clip of the model "
                                f"({len(known)} clips: {listed})")
    for number, ranks in enumerate(settings, start=1):
        parse_rank_setting(format_ranks(ranks), model, where=f"setting {number}")


def rating_session(clips: Sequence[str] | None, rank_settings: Sequence[Mapping[str, int]],
                   blind: bool = True, seed: int | None = None, rater: str = "",
                   model=None) -> RatingSession:
    """Plan a session rating every clip at every rank setting once.

    The pairs come in a random order drawn from ``seed``.  Blind sessions show
    the original as "A" on half the pairs and as "B" on the others (one side
    gets the odd pair), which half drawn from the seed, so the side tells the
    rater nothing; sessions that are not blind always show the original as "A".

    Parameters
    ----------
    clips : sequence of str, optional
        Clip names (:func:`model_clips`); ``None``: every clip of ``model``.
    rank_settings : sequence of mapping
        E.g. from :func:`parse_rank_settings`; modes not named keep full rank.
    blind : bool
    seed : int, optional
        Default: a fresh random seed, kept in the session so it can be replayed.
    rater : str
    model : MotionModel, optional
        When given, every clip must be a recorded clip of it and every rank
        within its mode's range.
    """
    if clips is None:
        if model is None:
            raise MotionTensorError("rating_session needs the clips, or the model to take all its clips")
        clips = model_clips(model)
    clips = list(clips)
    settings = [dict(ranks) for ranks in rank_settings]
    if not clips or not settings:
        raise MotionTensorError(f"a rating session needs clips and rank settings, got {len(clips)} "
                                f"clips and {len(settings)} settings")
    for clip in clips:
        if not isinstance(clip, str) or not clip:
            raise MotionTensorError(f"clip names must be non-empty texts, got {clip!r}")
    repeated = sorted({clip for clip in clips if clips.count(clip) > 1})
    if repeated:
        raise MotionTensorError(f"clips {', '.join(map(_shown, repeated[:5]))} are listed twice")
    for number, ranks in enumerate(settings, start=1):
        parse_rank_setting(format_ranks(ranks), where=f"setting {number}")
        if ranks in settings[:number - 1]:
            raise MotionTensorError(f"setting {number} ({format_ranks(ranks)}) repeats setting "
                                    f"{settings.index(ranks) + 1}")
    if model is not None:
        _check_pairs(model, clips, settings)
    if seed is None:
        seed = secrets.randbelow(2 ** 32)
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise MotionTensorError(f"seed must be a whole number >= 0, got {seed!r}")
    rng = np.random.default_rng(int(seed))
    pairs = [(clip, ranks) for clip in clips for ranks in settings]
    order = rng.permutation(len(pairs))
    if blind:
        first = int(rng.integers(2))
        sides = [SIDES[(first + k) % 2] for k in range(len(pairs))]
        sides = [sides[k] for k in rng.permutation(len(pairs))]
    else:
        sides = ["A"] * len(pairs)
    entries = [RatingEntry(pairs[k][0], dict(pairs[k][1]), side) for k, side in zip(order, sides)]
    return RatingSession(str(rater), int(seed), bool(blind), entries)


# -- the ratings CSV ----------------------------------------------------------------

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
    from .tensor.metrics import e_mot

    if model is not None:
        _check_pairs(model, [e.clip for e in session.entries], [e.ranks for e in session.entries])
        cells = _clip_cells(model)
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
        raise MotionTensorError(f"{where}: {column} must be a number >= {minimum:g}, got {_shown(text, 20)}")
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
        problems = [f"{kind} column{'s' * (len(names) > 1)} {', '.join(map(_shown, names))}"
                    for kind, names in (("unknown", unknown), ("missing", missing), ("repeated", repeated))
                    if names]
        raise MotionTensorError(f"{shown}:1: " + "; ".join(problems) +
                                f"; expected the columns {', '.join(columns)}")
    return shown, reader, header


def read_ratings_csv(path: str | os.PathLike) -> list[RatingRow]:
    """The rows of a ratings CSV, every cell checked.

    The header must hold exactly :data:`CSV_COLUMNS`, in any order; unknown
    and missing columns are refused, naming them.  Cells may be empty (a
    pair not rated yet) except ``clip`` and ``ranks``.  Ratings
    are read by :func:`parse_rating`.  Any bad cell raises a
    :class:`MotionTensorError` naming ``file:line``, the column and what was
    expected; nothing is returned then.
    """
    shown, reader, header = _csv_reader(path, CSV_COLUMNS)
    rows = []
    try:
        for cells in reader:
            where = f"{shown}:{reader.line_num}"
            if not any(cell.strip() for cell in cells):
                continue
            if len(cells) != len(header):
                raise MotionTensorError(f"{where}: {len(cells)} cells, expected {len(header)} "
                                        f"({', '.join(header)})")
            value = {name: cell.strip() for name, cell in zip(header, cells)}
            if not value["clip"]:
                raise MotionTensorError(f"{where}: clip is empty")
            side = value["original_side"].upper() or None
            if side is not None and side not in SIDES:
                raise MotionTensorError(f"{where}: original_side must be A or B, got "
                                        f"{_shown(value['original_side'], 20)}")
            try:
                rating = parse_rating(value["rating"]) if value["rating"] else None
            except MotionTensorError as err:
                raise MotionTensorError(f"{where}: {err}") from None
            rows.append(RatingRow(
                value["rater"], value["clip"], parse_rank_setting(value["ranks"], where=f"{where}: ranks"),
                _number(value["memory_percent"], where, "memory_percent"),
                _number(value["e_mot"], where, "e_mot"), side, rating,
                _number(value["seconds_watched"], where, "seconds_watched"), where))
    except csv.Error as err:
        raise MotionTensorError(f"{shown}:{reader.line_num}: not valid CSV ({err})") from None
    return rows


@dataclass
class SheetRow:
    """One filled row of the rater's sheet: the pair's number (1-based, showing order) and the answers."""

    pair: int
    rating: str | None
    seconds_watched: float | None
    where: str = field(default="", compare=False)


def key_path(folder: str | os.PathLike) -> Path:
    """The key file of the rater's ``folder``: beside it, ``<folder>.key.json``, not in it."""
    folder = Path(os.path.abspath(os.fspath(folder)))
    return folder.with_name(folder.name + KEY_SUFFIX)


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
    shown, reader, header = _csv_reader(path, SHEET_COLUMNS)
    rows = []
    try:
        for cells in reader:
            where = f"{shown}:{reader.line_num}"
            if not any(cell.strip() for cell in cells):
                continue
            if len(cells) != len(header):
                raise MotionTensorError(f"{where}: {len(cells)} cells, expected {len(header)} "
                                        f"({', '.join(header)})")
            value = {name: cell.strip() for name, cell in zip(header, cells)}
            if not value["pair"].isdigit() or int(value["pair"]) < 1:
                raise MotionTensorError(f"{where}: pair must be a pair number 1, 2, ..., got "
                                        f"{_shown(value['pair'], 20)}")
            try:
                rating = parse_rating(value["rating"]) if value["rating"] else None
            except MotionTensorError as err:
                raise MotionTensorError(f"{where}: {err}") from None
            rows.append(SheetRow(int(value["pair"]), rating,
                                 _number(value["seconds_watched"], where, "seconds_watched"), where))
    except csv.Error as err:
        raise MotionTensorError(f"{shown}:{reader.line_num}: not valid CSV ({err})") from None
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
    index = {_pair_key(e.clip, e.ranks): k for k, e in enumerate(session.entries)}
    updates: dict[int, RatingRow] = {}
    for row in rows:
        where = row.where or f"row for {row.clip}"
        key = _pair_key(row.clip, row.ranks)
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
            raise MotionTensorError(f"{where}: rater {_shown(row.rater, 20)} is not the session's rater "
                                    f"{_shown(session.rater, 20)}")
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


# -- analysis -----------------------------------------------------------------------

@dataclass
class SettingSummary:
    """The ratings of one rank setting (``ranks`` as first written)."""

    ranks: str
    n_rows: int
    n_rated: int
    n_cannot_tell: int
    n_unrated: int
    memory_percent: float | None
    e_mot_min: float | None
    e_mot_max: float | None
    mean_grade: float | None
    rho: float | None
    p_value: float | None


@dataclass
class RatingsAnalysis:
    """Ratings against E_mot: per rank setting, over all ratings, and the visibility threshold.

    ``points`` are ``(ranks, e_mot, grade)`` of the graded rows; ``threshold``
    is the E_mot above which raters see a difference (see
    :func:`analyse_ratings`), ``None`` when no grade reaches
    ``seen_from_grade``.
    """

    settings: list[SettingSummary]
    points: list[tuple[str, float, int]]
    n_rows: int
    n_cannot_tell: int
    n_unrated: int
    rho: float | None
    p_value: float | None
    threshold: float | None
    seen_from_grade: int


#: Up to this many points the p-value of rho is exact (all n! pairings); above, scipy's t approximation.
EXACT_P_POINTS = 8


def _spearman(e_mots: Sequence[float], grades: Sequence[int]) -> tuple[float | None, float | None]:
    """Spearman's rho and its two-sided p-value, ``None`` with fewer than 3 points or a constant side.

    A session rates few pairs per rank setting, where the t approximation
    :func:`scipy.stats.spearmanr` uses is far off (it gives p = 0 for three
    points in order; the exact p is 1/3): small samples get the exact
    permutation p-value.
    """
    from scipy.stats import permutation_test, rankdata, spearmanr
    if len(e_mots) < 3 or len(set(e_mots)) < 2 or len(set(grades)) < 2:
        return None, None
    result = spearmanr(e_mots, grades)
    if len(e_mots) > EXACT_P_POINTS:
        return float(result.statistic), float(result.pvalue)
    x = rankdata(e_mots) - (len(e_mots) + 1) / 2

    def rho(y, axis=-1):  # Pearson's r of the ranks, for every pairing at once
        y = y - y.mean(axis=axis, keepdims=True)
        return (y @ x) / np.sqrt((y * y).sum(axis=axis) * (x @ x))

    exact = permutation_test((rankdata(grades),), rho, permutation_type="pairings",
                             n_resamples=np.inf, vectorized=True)
    return float(result.statistic), float(exact.pvalue)


def visibility_threshold(e_mots: Sequence[float], grades: Sequence[int],
                         seen_from_grade: int = 3) -> float | None:
    """The smallest E_mot at which most raters see a difference, by a monotone fit.

    A rating "sees a difference" when its grade is ``seen_from_grade`` or
    worse.  The share of such ratings is fitted as a non-decreasing function
    of E_mot (isotonic regression over the distinct E_mot values, weighted by
    their number of ratings); the threshold is the smallest E_mot at which
    the fit exceeds one half.  Where the ratings get worse monotonically this
    is the first E_mot rated that badly; an isolated bad grade among good
    ones (or a good one among bad ones) moves it only when it outweighs its
    neighbours, which a rule such as "the first bad grade" would not survive.
    ``None`` when the fit never exceeds one half.
    """
    from scipy.optimize import isotonic_regression
    if not len(e_mots):
        return None
    levels, inverse, counts = np.unique(np.asarray(e_mots, dtype=float), return_inverse=True,
                                        return_counts=True)
    seen = np.bincount(inverse, weights=np.asarray(grades) >= seen_from_grade) / counts
    fitted = isotonic_regression(seen, weights=counts.astype(float), increasing=True).x
    above = np.flatnonzero(fitted > 0.5)
    return float(levels[above[0]]) if above.size else None


def analyse_ratings(rows: Iterable[RatingRow], seen_from_grade: int = 3) -> RatingsAnalysis:
    """Ratings set against E_mot, per rank setting and over all of them.

    Graded rows (grades 1-6) give Spearman's rank correlation between E_mot
    and grade (:func:`scipy.stats.spearmanr`; positive: larger errors get
    worse grades) and the visibility threshold of :func:`visibility_threshold`.
    "Cannot tell" and unrated rows are counted, not correlated.

    ``seen_from_grade`` defaults to 3: grades 1 and 2 ("no visible", "hardly
    visible differences") describe a reconstruction a viewer takes for the
    original, grade 3 ("small differences") is the first that says a
    difference is seen.  Counting grade 2 as seen would make the threshold
    follow raters who hedge between 1 and 2 on identical-looking pairs.
    """
    rows = list(rows)
    if not 1 <= seen_from_grade <= len(RATING_SCALE):
        raise MotionTensorError(f"seen_from_grade must be a grade 1 to {len(RATING_SCALE)}, got "
                                f"{seen_from_grade!r}")
    if not rows:
        raise MotionTensorError("no ratings to analyse")
    for row in rows:
        if row.grade is not None and row.e_mot is None:
            raise MotionTensorError(f"{row.where or row.clip}: a rating without e_mot cannot be set "
                                    f"against E_mot; export the ratings with the model's E_mot")
    groups: dict[frozenset, list[RatingRow]] = {}
    for row in rows:
        groups.setdefault(frozenset(row.ranks.items()), []).append(row)
    summaries, points = [], []
    for members in groups.values():
        label = format_ranks(members[0].ranks)
        graded = [r for r in members if r.grade is not None]
        memories = [r.memory_percent for r in members if r.memory_percent is not None]
        errors = [r.e_mot for r in members if r.e_mot is not None]
        rho, p_value = _spearman([r.e_mot for r in graded], [r.grade for r in graded])
        summaries.append(SettingSummary(
            label, len(members), len(graded), sum(r.rating == CANNOT_TELL[0] for r in members),
            sum(r.rating is None for r in members), float(np.mean(memories)) if memories else None,
            min(errors) if errors else None, max(errors) if errors else None,
            float(np.mean([r.grade for r in graded])) if graded else None, rho, p_value))
        points += [(label, r.e_mot, r.grade) for r in graded]
    summaries.sort(key=lambda s: (math.inf if s.e_mot_min is None else s.e_mot_min, s.ranks))
    e_mots, grades = [p[1] for p in points], [p[2] for p in points]
    rho, p_value = _spearman(e_mots, grades)
    return RatingsAnalysis(summaries, points, len(rows), sum(s.n_cannot_tell for s in summaries),
                           sum(s.n_unrated for s in summaries), rho, p_value,
                           visibility_threshold(e_mots, grades, seen_from_grade), seen_from_grade)


def _fixed(value: float | None, digits: int, kind: str = "f") -> str:
    return "–" if value is None else f"{value:.{digits}{kind}}"


def ratings_markdown(analysis: RatingsAnalysis, plot_name: str | None = "ratings.png") -> str:
    """The analysis as a markdown section: one table row per rank setting, the overall correlation."""
    lines = ["# Ratings against E_mot", "",
             f"{analysis.n_rows} rows: {len(analysis.points)} graded on the paper's scale "
             f"(1 excellent … 6 poor), {analysis.n_cannot_tell} 'cannot tell', "
             f"{analysis.n_unrated} not rated yet.", "",
             "| ranks | memory % | graded | cannot tell | unrated | E_mot min (°) | E_mot max (°) | "
             "mean grade | Spearman ρ | p |",
             "|:---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for s in analysis.settings:
        lines.append(f"| {s.ranks} | {_fixed(s.memory_percent, 2)} | {s.n_rated} | {s.n_cannot_tell} | "
                     f"{s.n_unrated} | {_fixed(s.e_mot_min, 4, 'g')} | {_fixed(s.e_mot_max, 4, 'g')} | "
                     f"{_fixed(s.mean_grade, 2)} | {_fixed(s.rho, 3)} | {_fixed(s.p_value, 3)} |")
    seen = analysis.seen_from_grade
    lines += ["", f"All graded ratings: Spearman ρ = {_fixed(analysis.rho, 3)} "
                  f"(p = {_fixed(analysis.p_value, 3)}, n = {len(analysis.points)}) between E_mot and grade.",
              "", (f"Raters see a difference (grade {seen} or worse) from E_mot = "
                   f"{analysis.threshold:.4g}° on: the smallest E_mot at which a monotone fit of the share "
                   f"of such grades exceeds one half." if analysis.threshold is not None else
                   f"No E_mot where most graded ratings are grade {seen} or worse: raters saw no "
                   f"consistent difference."), ""]
    if plot_name:
        lines += [f"![Ratings against E_mot]({plot_name})", ""]
    return "\n".join(lines)


def _plot(analysis: RatingsAnalysis, file) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4.5))
    markers = "osD^v<>pX*"
    for k, setting in enumerate(analysis.settings):
        points = [(e, g) for label, e, g in analysis.points if label == setting.ranks]
        if points:
            rho = "" if setting.rho is None else f", ρ = {setting.rho:.2f}"
            ax.scatter(*zip(*points), marker=markers[k % len(markers)], alpha=0.7,
                       label=f"{setting.ranks}{rho}")
    if analysis.threshold is not None:
        ax.axvline(analysis.threshold, color="0.4", linestyle="--",
                   label=f"difference seen from {analysis.threshold:.2f}°")
    ax.set_yticks(range(1, len(RATING_SCALE) + 1),
                  [f"{g} {name}" for g, (_, name, _) in enumerate(RATING_SCALE, start=1)])
    ax.set_ylim(len(RATING_SCALE) + 0.5, 0.5)  # best grade on top
    ax.set_xlabel("E_mot (degrees)")
    ax.set_ylabel("rating")
    rho = "" if analysis.rho is None else f" (Spearman ρ = {analysis.rho:.2f})"
    ax.set_title(f"Ratings against E_mot{rho}")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(file, format="png", dpi=120)
    plt.close(fig)


def write_ratings_analysis(ratings: RatingsAnalysis | Iterable[RatingRow], out: str | os.PathLike,
                           seen_from_grade: int = 3) -> Path:
    """Write ``out/ratings.md`` and ``out/ratings.png`` (matplotlib) for an analysis or rows.

    Returns the path of the markdown file.
    """
    analysis = ratings if isinstance(ratings, RatingsAnalysis) else \
        analyse_ratings(ratings, seen_from_grade)
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise FileWriteError(out, f"cannot make the folder ({err.strerror or err})", err.errno) from None
    picture = io.BytesIO()
    _plot(analysis, picture)
    with atomic_write(out / "ratings.png", "wb") as file:
        file.write(picture.getvalue())
    markdown = out / "ratings.md"
    with atomic_write(markdown, "w") as file:
        file.write(ratings_markdown(analysis))
    return markdown
