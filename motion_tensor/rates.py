"""When two frame rates are the same: the one rule every comparison of rates uses.

A clip's rate comes from its file (a BVH ``Frame Time``, an HDM05 name, a
default), a model's from its clips, a scene's from ``fps / fps_base``; they
meet when clips go into one tensor, when a new clip is analysed against a
model and when a clip is keyed.  :func:`same_rate` says whether resampling
from one to the other would change anything worth a resampling's blur.
"""

from __future__ import annotations

__all__ = ["RATE_TOLERANCE", "same_rate"]

#: Rates within this relative difference are the same.  Over a clip of up to 500,000 frames
#: (more than an hour at 120 Hz) no frame moves by half a frame between the two, so resampling
#: would only interpolate between neighbouring frames; a rate written with fewer digits (a BVH
#: Frame Time of 0.033333 is 30.0003 fps) differs by more and is resampled.
RATE_TOLERANCE = 1e-6


def same_rate(a: float, b: float) -> bool:
    """Whether frame rates ``a`` and ``b`` (positive, frames per second) are the same: within a
    relative :data:`RATE_TOLERANCE` of each other.

    Examples
    --------
    >>> same_rate(30.0, 30.0 * (1 + 1e-9)), same_rate(30.0, 1 / 0.033333), same_rate(120.0, 30.0)
    (True, False, False)
    """
    return abs(a - b) <= RATE_TOLERANCE * max(abs(a), abs(b))
