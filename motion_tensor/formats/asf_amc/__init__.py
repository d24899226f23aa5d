"""Acclaim ASF (skeleton) and AMC (motion) files.

The Acclaim format describes a skeleton as *bones*: each bone has a
direction (a unit vector in global rest coordinates), a length, an ``axis``
frame ``C`` and rotational degrees of freedom.  A motion file lists, per
frame, the DOF values of every bone by name.  Following the usual reading of
the format (Lander, "Working with Motion Capture File Formats", Game
Developer 1998; the CMU Graphics Lab notes on ASF/AMC), a bone ``b`` with
parent bone ``p`` has the global rotation

    R_b = R_p · C_b · M_b · C_b⁻¹

where ``M_b`` is the product of the elementary rotations of the DOF values
about fixed axes in the order the ``dof`` line lists them, and the bone's end
is ``start_b + R_b · direction_b · length_b``.  Directions are given in rest
(global) coordinates, so rest offsets need no extra rotation.

Mapping onto :class:`~motion_tensor.skeleton.Skeleton`: each bone becomes a
joint at the bone's *start* (its parent's end), named after the bone, plus a
joint ``root``.  Joint ``b`` carries the local rotation
``L_b = C_b M_b C_b⁻¹``; a child joint of ``b`` sits at ``b``'s direction ×
length in ``b``'s frame, and leaf bones get an end site there.  Lengths are
converted to metres with the ``:units length`` declaration: a file unit is
``1 / length`` inch, so metres = value × (1 / length) × 0.0254 (HDM05 and CMU
declare ``length 0.45``: 0.056444 m per unit).

AMC frames are parsed in one vectorised pass (a byte matrix of the lines and
one float conversion of every value); a file whose frames are not uniform
(bones listed in a different order, blank lines, comments) or that is
malformed goes through a precise line-by-line scan, which reads irregular but
valid files and otherwise raises :class:`~motion_tensor.errors.MocapFormatError`
with the line number and what was expected.

Examples
--------
>>> from motion_tensor.formats.asf_amc import read_asf, read_amc  # doctest: +SKIP
>>> skeleton = read_asf("hdm05/cut_amc/asf/HDM_bd.asf")           # doctest: +SKIP
>>> motion = read_amc("hdm05/cut_amc/squat1Reps/HDM_bd_squat1Reps_001_120.amc",
...                   skeleton)                                     # doctest: +SKIP
>>> motion.positions().shape                                        # doctest: +SKIP
(140, 31, 3)
"""

from ..units import INCH
from .amc import find_skeleton, read_amc
from .asf import read_asf

__all__ = ["read_asf", "read_amc", "find_skeleton", "INCH"]
