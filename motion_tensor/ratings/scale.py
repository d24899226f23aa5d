"""The paper's rating scale: six grades, best first, and "cannot tell" (Krüger et al. 2008, §4.3).

A rating is stored as a key (``"EXCELLENT"``); :func:`parse_rating` reads
what a rater types (a grade, a key or a name, in any case), :func:`grade_of`
turns a key into its grade 1-6.
"""

from __future__ import annotations

import re

from ..errors import MotionTensorError, quoted

__all__ = ["RATING_SCALE", "CANNOT_TELL", "GRADES", "grade_of", "parse_rating"]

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
#: Rating key -> its grade 1-6.
GRADES = {key: grade for grade, (key, _, _) in enumerate(RATING_SCALE, start=1)}


def _word(text: str) -> str:
    """A rating as typed, folded: case, spaces, underscores and hyphens do not matter."""
    return re.sub(r"[\s_-]+", " ", text.strip().lower())


_RATING_WORDS = {_word(text): key for key, name, _ in RATING_SCALE + (CANNOT_TELL,) for text in (key, name)}
_RATING_WORDS.update({str(grade): key for key, grade in GRADES.items()})


def grade_of(rating: str) -> int | None:
    """The grade 1-6 of a rating key (``"EXCELLENT"`` -> 1), ``None`` for "cannot tell"."""
    if rating == CANNOT_TELL[0]:
        return None
    if rating not in GRADES:
        raise MotionTensorError(f"unknown rating key {quoted(str(rating), 20)}; expected one of "
                                f"{', '.join(GRADES)} or {CANNOT_TELL[0]}")
    return GRADES[rating]


def parse_rating(text: str) -> str:
    """The rating key of ``text``: a grade ``1``-``6``, a key or a name (any case), or "cannot tell"."""
    key = _RATING_WORDS.get(_word(str(text)))
    if key is None:
        raise MotionTensorError(f"rating {quoted(str(text), 20)}: expected a grade 1 to 6 "
                                f"({', '.join(name.lower() for _, name, _ in RATING_SCALE)}) or "
                                f"'cannot tell'")
    return key
