"""Feet on the target: the source's floor carried onto the retargeted rig, and the target's
feet planted on it where the source's touch theirs (``retarget(..., fix_feet=True)``)."""

from __future__ import annotations

from ..physics.contacts import fix_foot_skate, foot_contacts
from ..quality import toe_contacts
from ..rotations import up_axis_turn
from ..skeleton import Motion

__all__ = ["floor_on_target"]


def floor_on_target(floor, motion: Motion, result: Motion):
    """The floor ``motion`` stands on (a :class:`~motion_tensor.physics.contacts.Floor`, e.g.
    :func:`~motion_tensor.physics.contacts.find_floor`'s) where :func:`~motion_tensor.retarget.retarget` carries it onto
    ``result``, the motion retargeted: scaled by the leg-length ratio, turned to the target's up
    axis.  ``retarget(..., fix_feet=True)`` plants the target's feet on it."""
    return floor.moved(result.metadata["leg_length_ratio"],
                       up_axis_turn(motion.skeleton.up_axis, result.skeleton.up_axis))


def feet_on_floor(motion: Motion, moved: Motion, floor) -> Motion:
    """``moved`` (``motion`` retargeted) with its feet planted where the source's touch ``floor``,
    the floor the source stands on (:func:`~motion_tensor.physics.contacts.find_floor`'s),
    carried onto the target (:func:`floor_on_target`).  The source touches where
    :func:`~motion_tensor.physics.contacts.foot_contacts` or an onlooker
    (:func:`~motion_tensor.quality.toe_contacts`) sees it touch: a run's feet land faster
    than a contact of the former starts."""
    contacts = foot_contacts(motion, floor) | toe_contacts(motion, floor)
    return fix_foot_skate(moved, contacts, floor=floor_on_target(floor, motion, moved))
