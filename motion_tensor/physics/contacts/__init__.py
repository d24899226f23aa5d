"""Foot contacts, foot skate, and a contact-preserving fix by two-bone IK.

A foot touches the floor where its foot points (the points
:attr:`~.anthropometry.SegmentMap.foot_points` lists: ankle, toes, toe tip) are
near the floor and the one it pivots on is slow (the slowest of those near the
floor, so that a foot rolling from heel to toe counts as standing).
:func:`foot_contacts` finds those frames with hysteresis: a contact starts
where the lowest point is within :data:`CONTACT_HEIGHT` of the floor and the
pivot slower than :data:`CONTACT_SPEED`, and lasts while they stay within the
looser :data:`RELEASE_HEIGHT` and :data:`RELEASE_SPEED`.  The floor is the
clip's typical lowest foot point (the 5th percentile over frames), as for
:func:`~.features.flight_phases`.

:func:`foot_skate` is the mean horizontal speed, during given contacts, of the
point each foot stands on (the foot point lowest in most of the contact's
frames): a measure against contacts.  What an animator sees is measured
without them by :func:`motion_tensor.quality.motion_quality` (the toe speed
near the floor, the lowest toe, knees off their hinge).

:func:`fix_foot_skate` finds the contacts on the motion itself (the caller's,
e.g. a synthesis's source cells, add frames where the foot is low and slow
enough to stand; a blurred gait's stance foot stands too: the lower foot going
slower than the body passes over it, up to :data:`STANCE_SPEED`, at its slowest,
or braking in the floor).  It holds each planted foot at its place with its
lowest point on the floor, lifts feet that would end below the floor and free
feet that travel over it (as they move once shifted) clear of it, and solves the
legs by two-bone IK whose knee turns about its hinge when it has one rotation
channel (never past straight).  The root keeps its path across the floor: held
feet never pull the body back; where a leg cannot reach, the body sinks a
little, then the foot is released smoothly, and where holding it would turn the
hip faster than the motion's own p99 pop (plus :data:`HIP_POP_ADDED`) it slides
just enough.  Every correction fades in and out over :data:`BLEND_SECONDS`, and
a knee's correction turns it no faster than that pop wherever its own motion
does not.  Only the hip, knee and ankle rotations and the root translation
change; the feet keep their world orientation near the floor (turning with the
shank well clear of it) and the upper body its joint rotations.

:func:`find_floor` finds the floor a capture stands on (a plane through its
resting feet: a capture floor may sit above height 0 or tilt); ``retarget(...,
fix_feet=True)`` plants the target's feet on the source's floor carried over.
:func:`motion_tensor.quality.toe_contacts` are the contacts an onlooker sees.

A synthesized motion skates because averaging clips averages their foot
paths; its contacts come from the clips it mixes: :func:`cell_contacts` finds
the contacts of every cell of a tensor once, :func:`blended_contacts` weighs
them with the synthesis weights.

Examples
--------
>>> clip = motion_tensor.load("HDM_bd_grabHighR_001_120.amc")          # doctest: +SKIP
>>> contacts = foot_contacts(clip)                                   # doctest: +SKIP
>>> round(foot_skate(fix_foot_skate(clip), contacts), 3)             # doctest: +SKIP
0.0
"""

from .detect import (CONTACT_HEIGHT, CONTACT_SPEED, MIN_CONTACT, MIN_SLOPE_SPAN, RELEASE_HEIGHT, RELEASE_SPEED,
                     Floor, blended_contacts, cell_contacts, find_floor, foot_contacts, foot_skate)
from .foot_fix import (BLEND_SECONDS, BODY_SMOOTHING, CATCH_UP_SPEED, CLEARANCE, HEIGHT_SMOOTHING, HIP_POP_ADDED,
                       KNEE_BEND, KNEE_SMOOTHING, MAX_DROP, MIN_SWING, SLIDE_STEP, SOFT_REACH, STANCE_HEIGHT,
                       STANCE_SHARE, STANCE_SPEED, TOUCH_LIFT, fix_foot_skate)

__all__ = ["CONTACT_HEIGHT", "CONTACT_SPEED", "RELEASE_HEIGHT", "RELEASE_SPEED", "MIN_CONTACT",
           "BLEND_SECONDS", "CATCH_UP_SPEED", "MAX_DROP", "MIN_SWING", "CLEARANCE", "SOFT_REACH",
           "MIN_SLOPE_SPAN", "KNEE_BEND", "KNEE_SMOOTHING", "BODY_SMOOTHING", "HEIGHT_SMOOTHING",
           "TOUCH_LIFT", "STANCE_HEIGHT", "STANCE_SHARE", "STANCE_SPEED", "HIP_POP_ADDED",
           "SLIDE_STEP", "Floor", "find_floor", "foot_contacts", "foot_skate", "fix_foot_skate",
           "cell_contacts", "blended_contacts"]
