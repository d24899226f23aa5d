"""Visual ratings of reconstructions: blind A/B session plans, the ratings CSV, analysis against E_mot.

The paper rates a reconstruction by watching it beside the original on a
six-grade scale (Krüger et al. 2008, §4.3).  This package is the core of that
workflow; the Blender layer renders and shows what it plans.

- :mod:`.scale`: the six grades and "cannot tell" (:data:`RATING_SCALE`,
  :func:`parse_rating`, :func:`grade_of`).
- :mod:`.session`: :func:`rating_session` plans a session, every (clip,
  ranks) pair once, in a seeded random order, the original shown as "A" or
  "B" at random (balanced); a :class:`RatingSession` saves to and loads from
  JSON; the key file beside a blind rater's folder (:func:`key_path`).
- :mod:`.csv_files`: the ratings CSV (:func:`session_rows`,
  :func:`write_ratings_csv`, :func:`read_ratings_csv`, columns
  :data:`CSV_COLUMNS`), the rater's sheet of pair numbers
  (:func:`write_rating_sheet`, :data:`SHEET_COLUMNS`), and
  :func:`import_ratings`, which joins either with the session.
- :mod:`.statistics`: :func:`analyse_ratings` sets the ratings against
  E_mot: Spearman's rank correlation, and the E_mot from which raters see a
  difference (where a monotone fit of the share of grades 3-6 passes one half).
- :mod:`.page`: :func:`write_ratings_analysis` writes it as markdown and a
  plot; ``python -m motion_tensor ratings ratings.csv --out DIR`` runs both.

The rank settings a session compares are read by
:func:`~motion_tensor.tensor.ranks.parse_rank_settings` (re-exported here).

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

from ..tensor.ranks import format_ranks, parse_rank_setting, parse_rank_settings
from .csv_files import (
    CSV_COLUMNS, SHEET_COLUMNS, RatingRow, SheetRow, import_ratings, ratings_csv_text, read_rating_sheet,
    read_ratings_csv, session_rows, write_rating_sheet, write_ratings_csv,
)
from .page import ratings_markdown, write_ratings_analysis
from .scale import CANNOT_TELL, RATING_SCALE, grade_of, parse_rating
from .session import (
    SESSION_FORMAT, RatingEntry, RatingSession, key_path, load_session, model_clips, rating_session,
)
from .statistics import RatingsAnalysis, SettingSummary, analyse_ratings, visibility_threshold

__all__ = [
    "RATING_SCALE", "CANNOT_TELL", "CSV_COLUMNS", "SESSION_FORMAT", "grade_of", "parse_rating",
    "format_ranks", "parse_rank_setting", "parse_rank_settings", "RatingEntry", "RatingSession",
    "rating_session", "model_clips", "load_session", "RatingRow", "session_rows", "ratings_csv_text",
    "write_ratings_csv", "read_ratings_csv", "SHEET_COLUMNS", "SheetRow", "key_path", "write_rating_sheet",
    "read_rating_sheet", "import_ratings", "SettingSummary", "RatingsAnalysis",
    "analyse_ratings", "visibility_threshold", "ratings_markdown", "write_ratings_analysis",
]
