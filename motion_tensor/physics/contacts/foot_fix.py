"""The contact-preserving fix (:func:`fix_foot_skate`): planted feet held where they land and on
the floor, stepping feet clear of it, the legs solved by two-bone IK whose knee turns about its
hinge; the package notes give the whole of it."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d, maximum_filter1d, minimum_filter1d

from ...errors import MotionTensorError
from ...rotations import axis_angle_quat, quat_angle, quat_apply, quat_conjugate, quat_multiply, swing_between
from ...skeleton import Motion, Skeleton
from .detect import (CONTACT_HEIGHT, CONTACT_SPEED, MIN_CONTACT, RELEASE_HEIGHT, RELEASE_SPEED, Floor, _Feet,
                     _checked_contacts, _contact_points, _feet, _horizontal, _hysteresis, _runs, _touching_speed,
                     _with_ancestors)
from .legs import (KNEE_SMOOTHING, SOFT_REACH, _common_part, _envelope_above, _envelope_below, _hinge_knees,
                   _knee_turn, _low_passed_turn, _own_pop, _rate_limited_turn, _smoothstep, _soft_reach)

__all__ = ["BLEND_SECONDS", "CATCH_UP_SPEED", "MAX_DROP", "MIN_SWING", "CLEARANCE", "SOFT_REACH", "KNEE_BEND",
           "KNEE_SMOOTHING", "BODY_SMOOTHING", "HEIGHT_SMOOTHING", "TOUCH_LIFT", "STANCE_HEIGHT", "STANCE_SHARE",
           "STANCE_SPEED", "HIP_POP_ADDED", "SLIDE_STEP", "fix_foot_skate"]

#: The correction fades in and out over this long (s) on either side of a contact ...
BLEND_SECONDS = 0.1
#: ... or longer where a foot would catch up with its own path faster than this (m/s): a
#: released foot pulled down to the floor (a blend's hovering foot) unwinds its knee's
#: correction over that long, which at 0.5 m/s popped the knee by 4 deg/frame above the
#: unfixed motion's on hop/jog actor blends (issue 22 §1).
CATCH_UP_SPEED = 0.2
#: Where a leg cannot reach its held foot, the body sinks by at most this share of the leg's
#: length; beyond it the foot is released.
MAX_DROP = 0.1
#: A foot low between two contacts for less than this (s) stays planted: too short for a step.
MIN_SWING = 0.2
#: A foot in the air clears the floor by at least this much (m), so a free foot never
#: drags along it.
CLEARANCE = CONTACT_HEIGHT
#: While planted, a foot is lifted ahead of its take-off at most this high (m): below the 3 cm
#: within which an onlooker sees it touch (:data:`motion_tensor.quality.NEAR_FLOOR`).
TOUCH_LIFT = 0.02

#: The feet's vertical shifts are low-passed over this long (s, the Gaussian's sigma).
HEIGHT_SMOOTHING = 1.0 / 30.0

#: The root's rise or sinking by what both feet share is low-passed over this long (s, the
#: Gaussian's sigma).
BODY_SMOOTHING = 0.05

#: A foot no higher than the other and below this (m) ...
STANCE_HEIGHT = RELEASE_HEIGHT
#: ... stands while it goes slower than this share of the body's horizontal speed: in a gait
#: the stance foot rests while the body passes over it and the swing foot goes at twice the
#: body's speed.
STANCE_SHARE = 0.7
#: ... and no faster than this (m/s): a blurred jog's stance foot glides at 0.3-0.9 m/s, while
#: a foot passing 1.5 m/s under a body at 2-3 m/s is taking off or landing; held there for a few
#: frames, its leg swung 5-7 cm a frame back to it and the hip popped (a 6/8 jog
#: reconstruction's femur 10.8 deg/frame against its own 3.8, issue 22 §1).
STANCE_SPEED = 1.5

#: A hip may turn this much (radians per frame) faster than the motion's own p99 pop (and its
#: own step) before its held foot slides ...
HIP_POP_ADDED = np.radians(1.5)
#: ... by the least multiple of this share of the foot's hold that brings it under.
SLIDE_STEP = 0.05

#: A knee bent less than this (radians) bends, when the fix bends it, towards its toes.
KNEE_BEND = np.radians(10.0)


def _planted(feet: _Feet, heights: np.ndarray, given: np.ndarray | None, fps: float) -> np.ndarray:
    """``(2, F)`` bool: the contacts the fix holds, found on the motion itself.

    Heights count from the floor, or from the motion's own typical lowest foot point
    where that is higher (a rig whose feet hover, e.g. a retarget onto longer feet, still
    stands).  A contact is a stretch within the looser release thresholds in which the
    foot is somewhere low and slow (:func:`foot_contacts`'s thresholds) or ``given`` (the
    source's contacts) says so: it lasts while those hold and starts where the foot came
    within them, as it settles onto the floor (held from there, the landing foot no longer
    slides in before the hold; lifted clear there, it never touched).  A foot that travels
    is free whatever ``given`` says.
    """
    typical = np.percentile(heights.min(axis=(0, 2)), 5) if heights.size else 0.0
    relative = heights - max(0.0, typical)
    height = relative.min(axis=-1)
    speed = _touching_speed(feet, relative, fps)
    strict = (height < CONTACT_HEIGHT) & (speed < CONTACT_SPEED)
    loose = (height < RELEASE_HEIGHT) & (speed < RELEASE_SPEED)
    # A stance foot of a blurred motion (a truncated reconstruction, a blend) glides at 0.3-0.9
    # m/s, too fast for a contact, while the body travels faster still and the other foot
    # swings ahead at twice the body's speed: the lower foot, low, going slower than a share
    # of the body's travel stands (lifted clear instead, such a body never touched down).
    stance = _stance(feet, height, speed, fps)
    strict |= stance
    loose |= stance
    if given is not None:
        strict |= given.T & loose
    min_frames = max(1, int(round(MIN_CONTACT * fps)))
    planted = np.stack([_hysteresis(strict[s], loose[s], min_frames, landing=True) for s in range(2)])
    # A foot that stays low between two contacts for a moment has not stepped: held on.
    gap = int(round(MIN_SWING * fps))
    for side in range(2):
        runs = _runs(planted[side])
        for (_, stop), (start, _) in zip(runs[:-1], runs[1:]):
            if start - stop < gap and np.all(height[side, stop:start] < RELEASE_HEIGHT):
                planted[side, stop:start] = True
    return planted


def _stance(feet: _Feet, height: np.ndarray, speed: np.ndarray, fps: float) -> np.ndarray:
    """``(2, F)`` bool: frames in which a foot carries the body by its gait: it is no higher than
    the other foot (within :data:`CONTACT_HEIGHT`) and below :data:`STANCE_HEIGHT`, and it goes
    slower than :data:`STANCE_SHARE` of the body's own horizontal speed (the hips' midpoint,
    low-passed over :data:`BLEND_SECONDS`) and than :data:`STANCE_SPEED`, or is at its
    slowest."""
    hips = feet.leg_points[:, :, 0].mean(axis=1)
    if len(hips) < 2:
        return np.zeros_like(height, dtype=bool)
    travel = np.linalg.norm(_horizontal(feet, np.gradient(hips, axis=0)), axis=-1) * fps
    travel = gaussian_filter1d(travel, BLEND_SECONDS * fps, mode="nearest")
    lower = (height <= height[::-1] + CONTACT_HEIGHT) & (height < STANCE_HEIGHT)
    # Or its slowest moment, below a contact's release speed and a dip (at most STANCE_SHARE of
    # its speed within MIN_SWING either side): a hop's feet glide at 0.3-0.6 m/s through their
    # landing while the body hardly travels.  Feet gliding on at one speed never dip: no step.
    blend = max(1, int(round(BLEND_SECONDS * fps)))
    slowest = speed <= minimum_filter1d(speed, 2 * blend + 1, axis=-1, mode="nearest")
    dip = speed <= STANCE_SHARE * maximum_filter1d(speed, 2 * int(round(MIN_SWING * fps)) + 1,
                                                   axis=-1, mode="nearest")
    # Or it is in the floor and braking (losing CONTACT_SPEED within BLEND_SECONDS) from less
    # than a swing's speed: a blurred hop's feet slide into their landing at 0.7-1 m/s and were
    # lifted clear, the root with them.
    braking = np.gradient(speed, axis=-1) * fps < -CONTACT_SPEED / BLEND_SECONDS
    braked = (height < 0.0) & braking & (speed < 2 * RELEASE_SPEED)
    gait = (speed < STANCE_SHARE * travel) & (speed < STANCE_SPEED)
    return lower & (gait | (slowest & dip & (speed < RELEASE_SPEED)) | braked)


def _foot_offsets(feet: _Feet, heights: np.ndarray, planted: np.ndarray, fps: float
                  ) -> np.ndarray:
    """``(2, F, 3)`` world shifts of each foot: held where it landed while planted.

    Within a contact the shift holds the point the foot stands on
    (:func:`_contact_points`) at its mean place over the contact (a blend's foot drifts
    between its clips' places: the mean halves the stretch of the leg) and puts the
    foot's lowest point on the floor, so that a rolling foot keeps its roll (a contact no
    longer than :data:`BLEND_SECONDS` is held where it lands a frame before and after it
    too).  Between two contacts of a foot the shift goes over smoothly from the one's last value to the other's first, while the foot is in the
    air; before the first and after the last it fades out over :data:`BLEND_SECONDS`,
    or slower where the foot would catch up faster than :data:`CATCH_UP_SPEED`.
    """
    n_frames = feet.points.shape[1]
    blend = max(1, int(round(BLEND_SECONDS * fps)))
    offsets = np.zeros((2, n_frames, 3))
    contacts = planted.T
    for side, found in enumerate(_contact_points(feet, contacts)):
        runs = []
        for k, (start, stop, point) in enumerate(found):
            # A contact no longer than the blend is held a frame longer on either side (not
            # where that would meet the next): the foot stands still through every frame it
            # touches, instead of sliding from it at once (a hop's two-frame touch did 0.5 m/s).
            short = stop - start <= blend
            before = found[k - 1][1] if k else -2
            after = found[k + 1][0] if k + 1 < len(found) else n_frames + 2
            first = start - 1 if short and start > max(0, before + 2) else start
            last = stop + 1 if short and stop < min(n_frames, after - 2) else stop
            track = _horizontal(feet, feet.points[side, first:last, point])
            offsets[side, first:last] = track[start - first:stop - first].mean(axis=0) - track
            offsets[side, start:stop, feet.up] = -heights[side, start:stop].min(axis=-1)
            offsets[side, first:start, feet.up] = offsets[side, start, feet.up]
            offsets[side, stop:last, feet.up] = offsets[side, stop - 1, feet.up]
            runs.append((first, last, point))
        for (_, stop, _), (start, _, _) in zip(runs[:-1], runs[1:]):
            if start > stop:
                u = _smoothstep((np.arange(stop, start) - (stop - 1)) / (start - stop + 1.0))
                offsets[side, stop:start] = ((1.0 - u)[:, None] * offsets[side, stop - 1]
                                             + u[:, None] * offsets[side, start])
        if not runs:
            continue
        for edge, room, step in ((runs[0][0], runs[0][0], -1),
                                 (runs[-1][1] - 1, n_frames - runs[-1][1], 1)):
            value = offsets[side, edge].copy()
            wanted = int(np.ceil(np.linalg.norm(value) * fps / CATCH_UP_SPEED))
            length = min(max(blend, wanted), room)
            if length <= 0:
                continue
            fade = 1.0 - _smoothstep(np.arange(1, length + 1) / (length + 1.0))
            offsets[side, edge + step * np.arange(1, length + 1)] = fade[:, None] * value
    return offsets


def fix_foot_skate(motion: Motion, contacts: np.ndarray | None = None, *,
                   floor: "float | Floor" = 0.0) -> Motion:
    """The motion with each foot held where it lands and never below the floor.

    Contacts are found on the motion itself (low and slow feet, with hysteresis); the
    caller's ``contacts`` (e.g. :func:`blended_contacts` of a synthesis's source
    clips) add frames where the foot is low and slow enough to stand, never where it
    travels.  A planted foot is held where it landed with its lowest point on the
    floor and keeps its world orientation (heel and toe roll); between its contacts
    the shift goes over smoothly while the foot is in the air.  No foot point ends
    below ``floor``: feet are lifted, smoothly.  The root keeps its path across the
    floor; it moves up or down only by what both feet share and where a leg cannot
    reach its foot.  Where even then a leg cannot reach, its foot is released
    smoothly towards its own path; where holding it would turn the hip faster than
    the motion's own pops, it slides just enough.  The legs are solved by analytic two-bone IK: the
    knee turns about its hinge axis when it has one rotation channel (never past
    straight), else in the leg's own plane; the hip takes the rest.

    Parameters
    ----------
    motion : Motion
    contacts : array_like of bool, shape (F, 2), optional
        Left and right contacts of the motion's source.
    floor : float or Floor
        Height of the floor along the skeleton's up axis (m), or a plane
        (:func:`find_floor`); heights are measured along the up axis.

    Returns
    -------
    Motion
        Hip, knee and ankle rotations and the root translation changed; everything
        else as in ``motion`` (``metadata["foot_skate_fixed"]`` is True).
    """
    given = None if contacts is None else _checked_contacts(motion, contacts)
    skel = motion.skeleton
    fps = motion.fps
    feet = _feet(motion)
    up = np.zeros(3)
    up[feet.up] = 1.0
    floor = floor if isinstance(floor, Floor) else Floor.level(floor, feet.up)
    heights = floor.heights(feet.points, feet.up)                     # (2, F, P)
    blend = max(1, int(round(BLEND_SECONDS * fps)))
    planted = _planted(feet, heights, given, fps)
    offsets = _foot_offsets(feet, heights, planted, fps)
    # No foot point below the floor, wherever the shift left one.
    lowest = heights.min(axis=-1) + offsets[..., feet.up]
    offsets[..., feet.up] += _envelope_above(np.maximum(0.0, -lowest), blend)
    # A free foot that travels over the floor faster than a contact starts clears it: lifted
    # ahead of its take-off and lowered smoothly before it lands.  Its speed is the one it
    # has once shifted (a foot released from a hold catches up with its own path, faster
    # than it went), and that holds where no foot ever stands too: a reconstruction gliding
    # both feet along the floor skated 2.2 m/s near it otherwise (issue 22 §1).
    lowest = heights.min(axis=-1) + offsets[..., feet.up]
    shifted = feet.points + offsets[:, :, None]
    shifted_speed = _touching_speed(feet, heights + offsets[:, :, None, feet.up], fps, shifted)
    stepping = ~planted & (shifted_speed > CONTACT_SPEED)
    if given is not None:
        stepping &= ~given.T
    # A planted foot touches the floor: the lift ahead of a take-off spans 2 * BLEND_SECONDS
    # and lifted short contacts whole (retargeted CMU walks; a blurred jog's stance, whose
    # feet then hovered 4 cm up through the whole gait).  The lift is capped on the contact
    # after its running mean, so the frames around it still clear the floor in full (capped
    # before the mean, a foot stepping off at 1-2 m/s skated along the floor).
    lift = _envelope_above(np.where(stepping, np.maximum(0.0, CLEARANCE - lowest), 0.0), blend)
    lift = np.where(planted, np.minimum(lift, np.maximum(0.0, TOUCH_LIFT - lowest)), lift)
    offsets[..., feet.up] += lift
    # The feet's rise and fall low-passed (the running maxima and means above kink, and a
    # short contact between lifts dropped its foot 4 cm in a frame, popping the knee 20
    # deg/frame), then again never below the floor.
    offsets[..., feet.up] = gaussian_filter1d(offsets[..., feet.up], HEIGHT_SMOOTHING * fps,
                                              axis=-1, mode="nearest")
    lowest = heights.min(axis=-1) + offsets[..., feet.up]
    offsets[..., feet.up] += _envelope_above(np.maximum(0.0, -lowest), blend)

    hips, knees, ankles = (feet.leg_points[:, :, k].transpose(1, 0, 2) for k in range(3))
    thigh = knees - hips                                              # (2, F, 3)
    shank = ankles - knees
    reach = (np.linalg.norm(thigh, axis=-1) + np.linalg.norm(shank, axis=-1)) * (1.0 - 1e-6)
    # The body rises or sinks by what both feet share, low-passed (the shared part kinks wherever the feet's shifts cross, and moving the root
    # moves every joint: it raised the blends' mean jerk 67 -> 96 m/s^3 unsmoothed) ...
    body = gaussian_filter1d(_common_part(offsets[..., feet.up]), BODY_SMOOTHING * fps,
                             mode="nearest")
    # ... and sinks further where a leg could not reach its foot otherwise:
    # (r_up + s)^2 + |r_h|^2 <= reach^2.
    goals = ankles + offsets
    r = goals - hips - body[:, None] * up
    r_up = r @ up
    r_h2 = np.maximum(np.sum(r * r, -1) - r_up ** 2, 0.0)
    drop = np.maximum(0.0, -r_up - np.sqrt(np.maximum(reach ** 2 - r_h2, 0.0)))
    drop = np.where(r_h2 < reach ** 2, np.minimum(drop, MAX_DROP * reach), 0.0).max(axis=0)
    body -= _envelope_above(drop, blend)
    own_hips = hips
    # What every solution of the legs shares, whatever share of their hold the feet give up
    # (the search below solves them once per share it tries): the moved hips, the legs' world
    # rotations, the knees' axes and flexions.
    hips = own_hips + body[:, None] * up
    fallback = ankles + body[:, None] * up
    start = fallback - hips
    c = np.sum(start * start, -1) - reach ** 2
    chains = [(_chain(skel, hip, knee), _chain(skel, knee, ankle)) for hip, knee, ankle in feet.legs]
    hip_joints, knee_joints, ankle_joints = feet.legs.T
    world, row = _world_rotations(motion, [j for pair in chains for chain in pair for j in chain]
                                  + list(skel.parents[hip_joints]) + list(ankle_joints))
    hinges = _hinge_knees(skel, feet.legs)
    left = hips[0] - hips[1]                                          # (F, 3)
    budget = _own_pop(motion)
    knee_hinges = []
    for side in range(2):
        knee = int(knee_joints[side])
        if knee in hinges:
            axis_local, sign = hinges[knee]
            axis = quat_apply(world[:, row[skel.parents[knee]]], axis_local)
            local = motion.rotations[:, knee]
            flexion_now = 2.0 * np.arctan2(local[:, 1:] @ axis_local, local[:, 0])
            flexion_now = (flexion_now + np.pi) % (2 * np.pi) - np.pi
        else:
            # The knee bends about thigh x shank, turned to the side a knee flexes to: the
            # body's left (a shank swung back from the thigh turns about it, whichever way
            # the thigh points).  A leg near straight has a bend axis of no sign, which
            # would flip from frame to frame and bend the knee backwards in every other
            # one; below KNEE_BEND the body's axis takes over smoothly.
            lengths = np.linalg.norm(thigh[side], axis=-1) * np.linalg.norm(shank[side], axis=-1)
            bent = np.cross(thigh[side], shank[side]) / np.maximum(lengths, 1e-12)[:, None]
            along_thigh = thigh[side] / np.maximum(np.linalg.norm(thigh[side], axis=-1,
                                                                  keepdims=True), 1e-12)
            straight = left - np.sum(left * along_thigh, -1, keepdims=True) * along_thigh
            straight /= np.maximum(np.linalg.norm(straight, axis=-1, keepdims=True), 1e-12)
            bent *= np.where(np.sum(bent * straight, -1) < 0.0, -1.0, 1.0)[:, None]
            room = np.maximum(0.0, np.sin(KNEE_BEND) - np.linalg.norm(bent, axis=-1))
            axis = bent + room[:, None] * straight
            axis /= np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-12)
            # Then it turns as a hinge about that axis does, never past straight: of the two
            # solutions the one bending forwards (a turn about thigh x shank bends further).
            flexion_now = np.arctan2(np.sum(np.cross(thigh[side], shank[side]) * axis, -1),
                                     np.sum(thigh[side] * shank[side], -1))
            sign = 1.0
        knee_hinges.append((axis, flexion_now, sign))

    def solve_legs(slide: np.ndarray | None) -> tuple[np.ndarray, list]:
        """The ankles' goals and per leg its swing and knee bend (world, ``(F, 4)`` each) with
        the held feet giving up the share ``slide`` (per frame) of their horizontal shift."""
        held = goals if slide is None else goals - slide[None, :, None] * _horizontal(feet, goals - ankles)
        # Where a leg still cannot reach, its foot goes part of the way back to its own path
        # (moved with the body): |fallback + k (goal - fallback) - hip| = reach.
        towards = held - fallback
        a = np.maximum(np.sum(towards * towards, -1), 1e-18)
        b = np.sum(towards * start, -1)
        share = np.clip((-b + np.sqrt(np.maximum(b * b - a * c, 0.0))) / a, 0.0, 1.0)
        share = np.clip(_envelope_below(share, blend), 0.0, 1.0)
        solved = fallback + share[..., None] * towards
        solved = hips + _soft_reach(solved - hips, thigh + shank, reach)
        # Released feet follow their own path: still never below the floor.
        lowest = heights.min(axis=-1) + (solved - ankles)[..., feet.up]
        solved[..., feet.up] += _envelope_above(np.maximum(0.0, -lowest), blend)
        turns = []
        for side, (axis, flexion_now, sign) in enumerate(knee_hinges):
            angle = _knee_turn(thigh[side], shank[side], solved[side] - hips[side], axis,
                               flexion_now, sign)
            angle = _low_passed_turn(angle, planted[side], flexion_now, sign, fps)
            angle = _rate_limited_turn(angle, flexion_now, sign, budget)
            angle = np.where(sign * (flexion_now + angle) >= 0.0, angle, -flexion_now)
            bend = axis_angle_quat(axis, angle)
            leg = quat_apply(bend, shank[side]) + thigh[side]
            turns.append((swing_between(leg, solved[side] - hips[side]), bend))
        return solved, turns

    def hip_rotations(turns: list) -> np.ndarray:
        """``(F, 2, 4)`` the hips' local rotations once the legs swing by ``turns``."""
        swings = np.stack([turn for turn, _ in turns], axis=1)
        return quat_multiply(quat_conjugate(world[:, row[skel.parents[hip_joints]]]),
                             quat_multiply(swings, world[:, row[hip_joints]]))

    # A held foot the body passes fast swings its hip faster than the motion ever does (a 6/8
    # jog reconstruction's foot gliding 1.2-1.5 m/s, held 3-5 frames: the femur 6-8 deg/frame
    # against its own 3-5): there the foot slides as far as brings the hip under its budget.
    solved, turns = _hip_slide(motion, hip_joints, solve_legs, hip_rotations, budget, blend)

    new_world = world.copy()
    for (thigh_chain, shank_chain), (turn, bend) in zip(chains, turns):
        thigh_rows, shank_rows = row[thigh_chain], row[shank_chain]
        new_world[:, thigh_rows] = quat_multiply(turn[:, None], world[:, thigh_rows])
        new_world[:, shank_rows] = quat_multiply(quat_multiply(turn, bend)[:, None],
                                                 world[:, shank_rows])
    # A foot keeps its world orientation near the floor (its roll on a contact, its toe clear of
    # the floor in a step) but turns with its shank well clear of it: there the ankle took the
    # shank's whole correction on top of its own motion (+4-6 deg/frame of pop on grab/deposit
    # reconstructions).
    clear = heights.min(axis=-1) + (solved - ankles)[..., feet.up]
    clear = gaussian_filter1d(_smoothstep(np.clip(clear / CLEARANCE - 3.0, 0.0, 1.0)),
                              BLEND_SECONDS * fps, axis=-1, mode="nearest")
    for side, (turn, bend) in enumerate(turns):
        ankle = row[ankle_joints[side]]
        spin = quat_multiply(turn, bend)
        kept, turned = world[:, ankle], quat_multiply(spin, world[:, ankle])
        turned *= np.where(np.sum(kept * turned, -1) < 0.0, -1.0, 1.0)[:, None]
        # Turned, the toe may dip below the floor the kept foot cleared (a 22-frame jog's
        # foot swinging low, -1.4 cm): the foot turns only as far as its lowest point stays
        # above the floor there (the turn's share taken as linear in the heights), smoothly.
        around = feet.points[side] - ankles[side][:, None]
        kept_low = floor.heights(solved[side][:, None] + around, feet.up).min(axis=-1)
        turned_low = floor.heights(solved[side][:, None] + quat_apply(spin[:, None], around),
                                   feet.up).min(axis=-1)
        dips = turned_low < np.minimum(kept_low, 0.0)
        allowed = np.where(dips, np.clip(kept_low, 0.0, None)
                           / np.maximum(kept_low - turned_low, 1e-12), 1.0)
        share = np.minimum(clear[side], np.clip(_envelope_below(allowed, blend), 0.0, 1.0))
        mixed = (1.0 - share)[:, None] * kept + share[:, None] * turned
        new_world[:, ankle] = mixed / np.linalg.norm(mixed, axis=-1, keepdims=True)
    rotations = motion.rotations.copy()
    leg_joints = feet.legs.reshape(-1)
    rotations[:, leg_joints] = quat_multiply(quat_conjugate(new_world[:, row[skel.parents[leg_joints]]]),
                                             new_world[:, row[leg_joints]])
    return motion.copy(rotations=rotations, root_translation=motion.root_translation + body[:, None] * up,
                       metadata={**motion.metadata, "foot_skate_fixed": True})


def _hip_slide(motion: Motion, hips: np.ndarray, solve_legs, hip_rotations, budget: float, blend: int
               ) -> tuple[np.ndarray, list]:
    """``solve_legs(slide)`` for the share ``slide`` ``(F,)`` of the held feet's horizontal
    shift to give up, per frame (None: none): where ``solve_legs(None)`` turns a hip
    (``hip_rotations`` of its turns) faster than ``budget`` (the motion's own p99 pop) plus
    :data:`HIP_POP_ADDED` and than the hip's own step, the least share (in steps of
    :data:`SLIDE_STEP`, eased in and out over ``blend`` frames) with which it no longer does."""
    solved = solve_legs(None)
    if motion.n_frames < 2:
        return solved

    def steps(rotations):                                             # (F, 2, 4) -> (2, F - 1)
        return quat_angle(rotations[1:], rotations[:-1]).T

    limit = np.maximum(budget + HIP_POP_ADDED, steps(motion.rotations[:, hips]))
    over = (steps(hip_rotations(solved[1])) > limit).any(axis=0)
    if not over.any():
        return solved
    frames = np.arange(motion.n_frames)
    # Per run of popping steps (step t goes from frame t to t + 1): its frames, eased out
    # either side, the frames it is judged on and its share so far.
    bumps = []
    for start, stop in _runs(over):
        ease = np.minimum(frames - (start - blend), stop + blend - frames) / blend
        bumps.append((_smoothstep(np.clip(ease, 0.0, 1.0)),
                      slice(max(0, start - blend), stop + blend)))
    shares = np.zeros(len(bumps))
    popping = np.ones(len(bumps), dtype=bool)
    while popping.any() and shares.min() < 1.0:
        shares = np.where(popping, np.minimum(shares + SLIDE_STEP, 1.0), shares)
        slide = np.max([share * profile for share, (profile, _) in zip(shares, bumps)], axis=0)
        solved = solve_legs(slide)
        still = (steps(hip_rotations(solved[1])) > limit).any(axis=0)
        popping &= np.array([still[judged].any() for _, judged in bumps]) & (shares < 1.0)
    return solved


def _world_rotations(motion: Motion, joints) -> tuple[np.ndarray, np.ndarray]:
    """World orientations ``(F, K, 4)`` of ``joints`` and their ancestors (K of them, in
    skeleton order), and per joint of the skeleton its row there (-1: not computed)."""
    parents = motion.skeleton.parents
    order = _with_ancestors(motion.skeleton, joints)
    row = np.full(motion.skeleton.n_joints, -1)
    row[order] = np.arange(len(order))
    # Joints as deep in the tree as each other are turned in one product.
    depth = np.zeros(len(order), dtype=np.int64)
    for k, joint in enumerate(order):
        depth[k] = 0 if parents[joint] < 0 else depth[row[parents[joint]]] + 1
    world = np.empty((motion.n_frames, len(order), 4))
    world[:, depth == 0] = motion.rotations[:, order[depth == 0]]
    for level in range(1, int(depth.max(initial=0)) + 1):
        joints_there = order[depth == level]
        world[:, depth == level] = quat_multiply(world[:, row[parents[joints_there]]],
                                                 motion.rotations[:, joints_there])
    return world, row


def _chain(skel: Skeleton, first: int, stop: int) -> list[int]:
    """Joints from ``first`` down to ``stop``'s parent: those turning with the segment."""
    chain = []
    joint = int(skel.parents[stop])
    while joint != first:
        if joint < 0:
            raise MotionTensorError(f"{skel.names[first]!r} is not an ancestor of "
                                    f"{skel.names[stop]!r}: not a leg")
        chain.append(joint)
        joint = int(skel.parents[joint])
    return [first] + chain[::-1]
