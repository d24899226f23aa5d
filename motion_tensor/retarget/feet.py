"""Feet on the target: the source's floor carried onto the retargeted rig, and the target's
feet planted on it where the source's touch theirs (``retarget(..., fix_feet=True)``)."""

from __future__ import annotations

from dataclasses import replace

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


def feet_on_floor(motion: Motion, moved: Motion, floor, contacts=None) -> Motion:
    """``moved`` (``motion`` retargeted) with its feet planted where the source's touch ``floor``,
    the floor the source stands on (:func:`~motion_tensor.physics.contacts.find_floor`'s),
    carried onto the target (:func:`floor_on_target`).  The source touches where
    :func:`~motion_tensor.physics.contacts.foot_contacts` or an onlooker
    (:func:`~motion_tensor.quality.toe_contacts`) sees it touch: a run's feet land faster
    than a contact of the former starts; ``contacts`` ``(F, 2)`` replace them (a synthesis's, from
    its cells)."""
    if contacts is None:
        contacts = foot_contacts(motion, floor) | toe_contacts(motion, floor)
    on_target = floor_on_target(floor, motion, moved)
    ratio = float(moved.metadata["leg_length_ratio"])
    if ratio == 1.0:
        return fix_foot_skate(moved, contacts, floor=on_target)
    # The fix's heights and speeds are a person's (centimetres off the floor, metres a second): a rig
    # 40 times the source's size (a BVH rig in centimetres read as metres) is fixed at the source's
    # size. Its rotations do not depend on the size; the root's travel is scaled back.
    fixed = fix_foot_skate(_scaled(moved, 1.0 / ratio), contacts, floor=on_target.moved(1.0 / ratio))
    return fixed.copy(skeleton=moved.skeleton, root_translation=fixed.root_translation * ratio,
                      offsets=moved.offsets)


def _scaled(motion: Motion, factor: float) -> Motion:
    """``motion`` with its skeleton, travel and animated offsets ``factor`` times the size."""
    skeleton = motion.skeleton
    smaller = replace(skeleton, offsets=skeleton.offsets * factor,
                      end_sites={joint: offset * factor for joint, offset in skeleton.end_sites.items()})
    return motion.copy(skeleton=smaller, root_translation=motion.root_translation * factor,
                       offsets=None if motion.offsets is None else motion.offsets * factor)
