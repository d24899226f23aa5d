"""Ratings set against E_mot: Spearman's rank correlation and the E_mot from which raters see a difference."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import MotionTensorError
from ..tensor.ranks import format_ranks
from .csv_files import RatingRow
from .scale import CANNOT_TELL, RATING_SCALE

__all__ = ["SettingSummary", "RatingsAnalysis", "analyse_ratings", "visibility_threshold"]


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
