"""Length units of motion files: metres per file unit, and the unit a BVH skeleton's rest size implies.

BVH files do not declare their units (ASF files do, see
:mod:`~motion_tensor.formats.asf_amc`).  :func:`length_units` picks the one
of :data:`UNIT_SCALES` that makes the rest skeleton a human size.
"""

from __future__ import annotations

import math
import os

from ..errors import MocapFormatError

__all__ = ["INCH", "UNIT_SCALES", "length_units"]

INCH = 0.0254
"""Metres per inch: ASF lengths are in units of ``1 / length`` inch."""

#: Metres per file unit of the length units BVH files are found in.  ``cmu`` is the length
#: unit of CMU's ASF files (``:units length 0.45``: 1/0.45 inch), which the most widely shared
#: BVH conversion of the CMU database keeps.
UNIT_SCALES = {"m": 1.0, "cm": 0.01, "inch": INCH, "cmu": INCH / 0.45}

# A rest skeleton's largest extent (its height, or a T-pose's arm span) in metres, for people from
# a four-year-old child (about 1 m) to a tall adult's arm span (about 2.1 m).  The range is
# narrower than the factor 2.22 between the two closest candidate units (inch and cmu), so at
# most one unit puts a file in it; rigs outside it for every unit get the unit nearest the
# typical height (ratio-wise).
PLAUSIBLE_HEIGHT_M = (0.95, 2.1)
TYPICAL_HUMAN_HEIGHT_M = 1.7


def length_units(scale: float | None, extent: float, path: str | os.PathLike) -> dict:
    """Metres per file unit, and how it was chosen, as a motion's metadata records it.

    ``{"units": name or "custom", "scale": metres per unit, "units_source": why}``: ``scale`` as
    given (checked: positive and finite, else a :class:`MocapFormatError` naming ``path``), else
    inferred from ``extent``, the rest skeleton's largest extent along one axis in file units.
    """
    if scale is not None:
        scale = float(scale)
        if not math.isfinite(scale) or scale <= 0:
            raise MocapFormatError(f"scale must be a positive number of metres per file unit, "
                                   f"got {scale}", path)
        units = next((unit for unit, s in UNIT_SCALES.items() if math.isclose(s, scale)), "custom")
        return {"units": units, "scale": scale, "units_source": "argument"}
    if not 1e-12 < extent < 1e12:
        return {"units": "m", "scale": 1.0,
                "units_source": f"default (rest height {extent:.3g} file units says nothing)"}
    heights = {unit: extent * metres for unit, metres in UNIT_SCALES.items()}
    low, high = PLAUSIBLE_HEIGHT_M
    plausible = [unit for unit, height in heights.items() if low <= height <= high]
    if plausible:
        units = plausible[0]
        reason = f"the only unit giving a human size ({low:g}-{high:g} m)"
    else:
        units = min(heights, key=lambda unit: abs(math.log(heights[unit] / TYPICAL_HUMAN_HEIGHT_M)))
        reason = (f"no unit gives a human size ({low:g}-{high:g} m); the one closest to "
                  f"{TYPICAL_HUMAN_HEIGHT_M:g} m")
    return {"units": units, "scale": UNIT_SCALES[units],
            "units_source": f"inferred from rest height {extent:.6g} file units = "
                            f"{heights[units]:.3g} m in {units}: {reason}"}
