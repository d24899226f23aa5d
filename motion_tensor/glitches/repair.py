"""Repairing capture glitches: the offset taken out, the limb below compensated (see the package)."""

from __future__ import annotations

import numpy as np

from ..joint_dofs import BENT, bending_hinges, dof_interpolate, dof_violation, hinge_angle, subtree
from ..rotations import (axis_angle_quat, make_continuous, quat_conjugate, quat_multiply,
                         quat_slerp, swing_twist, twist_angle)
from ..skeleton import Motion
from .detect import (FLIP_SIZE, MAX_SPREAD, _Span, _angle, _runs, _continuous, _spans, _steps, bone_axes,
                     step_limit)
from .handover import find_handovers, handover_rate, spread_handover, twist_axes
from .tracks import MAX_BRIDGE, _bridged, _continuous_between, _corrected_track, _max_step, _outside_range

__all__ = ["repair_glitches"]

#: Degrees a repair may move a 1-DOF joint off its axis (bones' rest offsets are not exactly
#: collinear: HDM05's forearm points 0.3° off the upper arm's axis).
DOF_TOLERANCE = 0.5
#: Frames from a glitch within which the joints of its limb may be smoothed
#: (:meth:`_Repair.smooth_transitions`); frames further than that stay as they are (issue 21 §2).
TRANSITION_REACH = 10
#: Degrees below which a rotation counts as unchanged (well above the float noise of an angle
#: from ``arccos``, ~1e-6°, and below anything a pose shows).
CHANGE = 1e-3


class _Repair:
    """One clip's glitch repair: its skeleton, bone axes, step limit and the points a child moves."""

    def __init__(self, motion: Motion):
        self.motion = motion
        self.skeleton = motion.skeleton
        self._axes = None
        self._point_bound = None
        self._captured_point_steps = None
        self._original = None
        self.limit = step_limit(motion.fps)

    @property
    def original(self) -> np.ndarray:
        """The captured rotations, continuous in time (:func:`_continuous`), found once; not to be changed."""
        if self._original is None:
            self._original = _continuous(self.motion)
        return self._original

    @property
    def axes(self) -> np.ndarray:
        if self._axes is None:
            self._axes = bone_axes(self.skeleton)
        return self._axes

    def _largest_moves(self, trials: list[np.ndarray], windows: list[tuple[int, int]], joints: list[int]
                       ) -> list[float]:
        """Per trial rotations, the largest step (metres) within any of ``windows`` (first and last
        frame, clipped to the clip) of the points the rotations of ``joints`` place: their children's
        origins and their end sites, from one kinematics pass over the frames the windows span, the
        trials' stacked (issue 21's build time: a pass costs per tree level more than per frame).

        Points further down are left out: their own rotations are chosen after these.
        """
        n_frames = len(self.motion.rotations)
        windows = [(max(a, 0), min(b, n_frames - 1)) for a, b in windows]
        windows = [(a, b) for a, b in windows if b > a]
        children = [c for j in joints for c in self.skeleton.children(j)]
        tips = [j for j in joints if j in self.skeleton.end_sites]
        if not trials or not windows or not (children or tips):
            return [0.0] * len(trials)
        lo, hi = min(a for a, _ in windows), max(b for _, b in windows)
        points = self._stacked_points(trials, lo, hi, tips)[:, :, children + list(range(
            self.skeleton.n_joints, self.skeleton.n_joints + len(tips)))]
        steps = np.linalg.norm(np.diff(points, axis=1), axis=-1)
        return [float(max(trial_steps[a - lo:b - lo].max() for a, b in windows)) for trial_steps in steps]

    def _stacked_points(self, trials: list[np.ndarray], lo: int, hi: int, tips: list[int]) -> np.ndarray:
        """Joint origins and the end sites of ``tips`` ``(len(trials), hi - lo + 1, J + len(tips), 3)``
        of the clip with each trial's rotations between frames ``lo`` and ``hi`` (inclusive), from one
        kinematics pass over the trials' frames stacked (each frame's points are its own)."""
        window, motion, k = slice(lo, hi + 1), self.motion, len(trials)
        stacked = motion.copy(rotations=np.concatenate([q[window] for q in trials]),
                              root_translation=np.tile(motion.root_translation[window], (k, 1)),
                              offsets=None if motion.offsets is None else np.tile(motion.offsets[window], (k, 1, 1)))
        return stacked.positions(end_sites=tips).reshape(k, hi - lo + 1, -1, 3)

    def compensate(self, q: np.ndarray, joint: int, frames: np.ndarray, correction: np.ndarray,
                   about_bone: bool, respect_dofs: bool = True) -> None:
        """Give each child of ``joint`` the rotation that keeps its limb smooth after ``joint`` was corrected.

        ``correction (len(frames), 4)`` is what was taken out: ``old = new * correction``.  Of the
        candidates without a rotation step over the limit, the one whose bone steps least; on a
        tie (within a millimetre) the one that keeps the limb's points where they were.
        """
        lo, hi = int(frames[0]) - 1, int(frames[-1]) + 1
        axes = self.axes
        angle = twist_angle(correction, axes[joint]) if about_bone else None
        for child in self.skeleton.children(joint):
            own = q[frames, child]
            kept = quat_multiply(correction, own)
            candidates = [(kept, None)]
            if about_bone and axes[child].any():
                handed_on = axis_angle_quat(axes[child], angle)
                candidates.append((quat_multiply(kept, quat_conjugate(handed_on)), handed_on))
            candidates.append((own, None))
            trials = [q.copy() for _ in candidates]
            for trial, (rotations, _) in zip(trials, candidates):
                trial[frames, child] = rotations
            # Judged where the glitch goes in and out: inside it other glitches may move the limb.
            windows = [(lo, min(lo + MAX_SPREAD + 1, hi)), (max(hi - MAX_SPREAD - 1, lo), hi)]
            turns = [max(_max_step(trial[:, child], a, b) for a, b in windows) for trial in trials]
            smooth = [k for k, turn in enumerate(turns) if turn <= self.limit]
            moves = [np.inf] * len(trials)
            for k, move in zip(smooth, self._largest_moves([trials[k] for k in smooth], windows, [child])):
                moves[k] = move
            # A candidate that takes a 1-DOF child off its axis is a pose the skeleton cannot
            # hold (a knee under a thigh turned by less than half a turn): only if all do.
            off_axis = [dof_violation(self.skeleton, [child], trial, q) > DOF_TOLERANCE for trial in trials]
            if respect_dofs and not all(off_axis):
                moves = [np.inf if off else move for move, off in zip(moves, off_axis)]
                turns = [np.inf if off else turn for turn, off in zip(turns, off_axis)]
            if np.isfinite(min(moves)):
                choice = next(k for k, move in enumerate(moves) if move <= min(moves) + 1e-3)
            else:
                choice = int(np.argmin(turns))
            rotations, handed_on = candidates[choice]
            q[frames, child] = rotations
            if handed_on is not None:
                self.compensate(q, child, frames, handed_on, True, respect_dofs)

    def repaired(self, q: np.ndarray, span: _Span, respect_dofs: bool = True) -> np.ndarray:
        """``q`` with ``span``'s glitch taken out.

        A flip about the bone is also tried as an exact half turn: the only turn about a thigh or
        an upper arm that the bent hinge below it can follow with its shin or forearm kept where
        it is (the knee's angle negated); of the two, the one that keeps every 1-DOF joint of the
        limb on its axis and inside the range the rest of the clip shows, then the smoother.
        """
        plans = [self._repaired(q, span, half_turn=False, respect_dofs=respect_dofs)]
        flip_about_bone = span.about_bone and span.size >= FLIP_SIZE and not span.spike
        if respect_dofs and flip_about_bone:
            plans.append(self._repaired(q, span, half_turn=True, respect_dofs=True))
        score, best = min(((self._plan_score(q, trial, span), trial) for trial in plans), key=lambda pair: pair[0])
        if flip_about_bone and (score[1] or self._bent_back(q, best, span)):
            # the way of taking the twist out bends a hinge of the limb backwards or off its axis
            spread = self._spread(q, span)
            spread_score = self._plan_score(q, spread, span)
            if not any(other.joint == span.joint for other in self.spans(spread)) and not spread_score[0] \
                    and not spread_score[1] and not self._bent_back(q, spread, span):
                best = spread
        return best

    def _bent_back(self, before: np.ndarray, after: np.ndarray, span: _Span) -> bool:
        """Whether ``after`` bends a knee or an elbow of ``span``'s limb, inside the glitch, the other
        way than the rest of the clip bends it, in most of the frames either holds it bent (beyond
        :data:`~motion_tensor.joint_dofs.BENT`): against the sign the clip holds it at outside the
        glitch, since inside the capture may have it backwards, as HDM_bk_depositFloorR_007's knee at
        -153° under its flipped thigh."""
        outside = np.ones(len(before), bool)
        outside[span.start:span.stop] = False
        inside = after[span.start:span.stop]
        for joint in bending_hinges(self.skeleton, subtree(self.skeleton, span.joint)):
            rest, now = (hinge_angle(self.skeleton, joint, q) for q in (before[outside, joint], inside[:, joint]))
            rest, now = rest[np.abs(rest) > BENT], now[np.abs(now) > BENT]
            if len(rest) and len(now) and np.mean(np.sign(now) != np.sign(np.median(rest))) > 0.5:
                return True
        return False

    def _spread(self, q: np.ndarray, span: _Span) -> np.ndarray:
        """``q`` with the limb's fast steps into and out of ``span`` spread over the frames around
        them, its captured poses kept on either side: a twist that moves between the upper arm and
        the forearm while the elbow passes straight.

        HDM_mm_throwBasketball_011's capture straightens the elbow at 350 (24°, 20°, -1°, 15°, 27°)
        and hands 168° of twist from the forearm to the upper arm in those two frames: the same
        hand, too fast.  Taking the twist out keeps the hand only with the elbow bent backwards
        (-30°) or off its hinge (20°) for the rest of the clip; spread over the frames next to it,
        each joint of the limb interpolated in its DOF space (:func:`dof_interpolate`) between the
        poses the capture holds there, the elbow stays bent forwards on its hinge.  The window
        widens a frame on each side until no joint of the limb steps over half the limit (what
        counts as fast) and no point over its bound, at most :data:`MAX_BRIDGE` steps.
        """
        joints = subtree(self.skeleton, span.joint)
        bounds = self.point_bounds([span]) + 1e-9
        q = q.copy()
        for run in (span.entry, span.exit):
            if run is None:
                continue
            first, count = run
            best = None
            for widen in range(1, MAX_BRIDGE // 2 + 1):
                lo, hi = max(first - widen, 0), min(first + count + widen, len(q) - 1)
                trial = q.copy()
                t = (np.arange(lo, hi + 1) - lo) / (hi - lo)
                for j in joints:
                    trial[lo:hi + 1, j] = dof_interpolate(self.skeleton, j, q[lo, j], q[hi, j], t)
                fast = max(_max_step(trial[:, j], lo - 1, hi + 1) for j in joints)
                jumps = int((self._point_steps(trial, max(lo - 1, 0), min(hi + 1, len(q) - 1)) > bounds).sum())
                if best is None or (jumps, fast) < best[:2]:
                    best = (jumps, fast, trial)
                if fast <= self.limit / 2 and not jumps:
                    break
            q = best[2]
        return make_continuous(q, axis=0)

    def _plan_score(self, before: np.ndarray, after: np.ndarray, span: _Span) -> tuple[bool, bool, int, bool]:
        """(a joint of the limb steps over the limit, a 1-DOF joint of it leaves its axis, the
        largest step of the limb's points in mm, a hinge of it leaves the clip's range) where the
        glitch goes in and out.  The points' steps come before the range: keeping the hand where
        the markers put it is the nearer repair."""
        joints = subtree(self.skeleton, span.joint)
        lo, hi = max(span.start - 1 - MAX_SPREAD, 0), min(span.stop + MAX_SPREAD, len(after) - 1)
        steps = max(_max_step(after[:, j], lo, hi) for j in joints)
        outside = np.ones(len(after), bool)
        outside[span.start:span.stop] = False
        off_axis = dof_violation(self.skeleton, joints, after, before) > DOF_TOLERANCE
        out_of_range = any(
            _outside_range(self.skeleton, j, after[~outside, j], before[outside, j], before[~outside, j])
            for j in joints if len(self.skeleton.rotation_channels(j)) == 1)
        move, = self._largest_moves([after], [(lo, hi)], joints)
        return steps > self.limit, off_axis, round(1000 * move), out_of_range

    def _repaired(self, q: np.ndarray, span: _Span, half_turn: bool, respect_dofs: bool) -> np.ndarray:
        q = q.copy()
        joint, frames = span.joint, np.arange(span.start, span.stop)
        track = q[:, joint]
        new = _corrected_track(track, span)
        correction = quat_multiply(quat_conjugate(new), track[frames])
        about_bone = span.about_bone
        if about_bone:   # take out only the turn about the bone: the bone stays where it is
            _, correction = swing_twist(correction, self.axes[joint])
            if half_turn:
                turn = np.angle(np.exp(1j * twist_angle(correction, self.axes[joint])).mean())
                correction = np.broadcast_to(axis_angle_quat(self.axes[joint], np.copysign(np.pi, turn)),
                                             correction.shape).copy()
            new = quat_multiply(track[frames], quat_conjugate(correction))
        trial = track.copy()
        trial[frames] = new
        if _max_step(trial, span.start - 1, span.stop) > self.limit and 0 < span.start \
                and span.stop < len(track):
            # Not a steady offset: bridge the glitch by slerp between its neighbours.
            t = (frames - span.start + 1) / (span.stop - span.start + 1)
            new = quat_slerp(track[span.start - 1][None], track[span.stop][None], t)
            correction = quat_multiply(quat_conjugate(new), track[frames])
            about_bone = False
        q[frames, joint] = new
        self.compensate(q, joint, frames, correction, about_bone, respect_dofs)
        return _continuous_between(q, span.start, span.stop - 1)   # the frames compensate changes too

    def points_jump(self, q: np.ndarray) -> bool:
        """Whether a joint or end site steps more than both twice the clip's 99th-percentile step
        and the clip's own largest step (issue 21 §2)."""
        if self._point_bound is None:
            captured = self.captured_point_steps
            self._point_bound = np.maximum(2 * np.percentile(captured, 99, axis=0), captured.max(axis=0))
        return bool((self._point_steps(q) > self._point_bound + 1e-9).any())

    @property
    def captured_point_steps(self) -> np.ndarray:
        """:meth:`_point_steps` of the captured clip, found once (a pass of the whole skeleton's
        kinematics: issue 21's build time)."""
        if self._captured_point_steps is None:
            self._captured_point_steps = self._kinematic_point_steps([self.motion.rotations], 0,
                                                                     len(self.motion.rotations) - 1)[0]
        return self._captured_point_steps

    def _point_steps(self, q: np.ndarray, lo: int = 0, hi: int | None = None) -> np.ndarray:
        """Steps (m) of the joint origins and end sites between frames ``lo`` and ``hi`` (default: all)."""
        return self._trials_point_steps([q], lo, len(q) - 1 if hi is None else hi)[0]

    def _trials_point_steps(self, trials: list[np.ndarray], lo: int, hi: int) -> np.ndarray:
        """:meth:`_point_steps` of each trial between frames ``lo`` and ``hi``, ``(len(trials), hi - lo, P)``.

        Kinematics runs once, over the trials stacked, and only from the first to the last frame where
        a trial is not the captured clip: elsewhere its steps are the captured ones, bit for bit (a
        quaternion's sign cancels exactly in the kinematics), which a repair leaves most frames at
        (issue 21's build time)."""
        captured = self.motion.rotations[lo:hi + 1]
        steps = np.repeat(self.captured_point_steps[None, lo:hi], len(trials), axis=0)
        same = np.all([self._as_captured(q[lo:hi + 1], captured) for q in trials], axis=(0, 2))
        changed = np.flatnonzero(~same)
        if len(changed):
            first, last = max(int(changed[0]) - 1, 0), min(int(changed[-1]) + 1, hi - lo)
            steps[:, first:last] = self._kinematic_point_steps(trials, lo + first, lo + last)
        return steps

    @staticmethod
    def _as_captured(q: np.ndarray, captured: np.ndarray) -> np.ndarray:
        """Per frame and joint, whether ``q`` holds the ``captured`` rotation or its negative; the
        negative compared only where the rotation is not the captured one (most are)."""
        same = (q == captured).all(axis=-1)
        other = ~same
        same[other] = (q[other] == -captured[other]).all(axis=-1)
        return same

    def _kinematic_point_steps(self, trials: list[np.ndarray], lo: int, hi: int) -> np.ndarray:
        """:meth:`_trials_point_steps` from a kinematics pass over frames ``lo`` to ``hi``."""
        points = self._stacked_points(trials, lo, hi, sorted(self.skeleton.end_sites))
        return np.linalg.norm(np.diff(points, axis=1), axis=-1)

    def spans(self, q: np.ndarray) -> list[_Span]:
        return _spans(q, self.skeleton, self.motion.fps, lambda: self.axes)

    def handovers(self, q: np.ndarray, spans: list[_Span]):
        """The twist handovers of ``q`` not part of one of its glitches ``spans`` (:mod:`.handover`)."""
        return find_handovers(q, self.skeleton, self.motion.fps, _steps(q), self.limit, spans)

    def smooth_transitions(self, q: np.ndarray, spans: list[_Span]) -> np.ndarray:
        """``q`` with the joints the repair of ``spans`` turned, or turned the parent of, turning no
        faster near what was turned than twice their 99th-percentile step away from the glitches.

        A flip's repair gives each joint below the candidate that is smoothest where the glitch
        starts and stops, but the capture may have turned that joint fast there too: it put
        HDM_bk_depositFloorR_007's right foot along the shin, where a turn of the leg about the
        thigh does not move the toes, and turned it back by up to 14° per frame inside the glitch;
        under the repaired leg that is the foot spinning.  Such steps, within :data:`MAX_SPREAD`
        frames of a changed frame, are bridged by slerp (:func:`_bridged`) over frames within
        :data:`TRANSITION_REACH` of a glitch; steps that were not near a change (the legs' in
        a throw, or a hand that turns on its own after its glitch is over) are left as they are.
        """
        original = self.original
        n_frames = len(q)
        near = np.zeros(n_frames, bool)
        for span in spans:
            near[max(span.start - TRANSITION_REACH, 0):span.stop + TRANSITION_REACH] = True
        away = ~(near[1:] & near[:-1])
        if not spans or not away.any():
            return q
        bounds = 2.0 * np.percentile(_steps(original)[away], 99, axis=0)
        changed = _angle(q, original) > CHANGE
        parents = self.skeleton.parents
        joints = sorted({j for span in spans for j in subtree(self.skeleton, span.joint)})
        q = q.copy()
        kernel = np.ones(2 * MAX_SPREAD + 1, bool)
        jumps = None   # whether q's points jump: asked only when a trial's do
        moved = np.zeros(n_frames, bool)   # the frames a kept bridge changed
        for joint in joints:   # parents before children: a joint's steps do not depend on its children
            touched = changed[:, joint] | (changed[:, parents[joint]] if parents[joint] >= 0 else False)
            if not touched.any():
                continue
            close = np.convolve(touched, kernel, mode="same") > 0
            trial = q.copy()
            trial[:, joint] = _bridged(q[:, joint], close[1:] | close[:-1], near, max(bounds[joint], CHANGE),
                                       lambda a, b, t, joint=joint: dof_interpolate(self.skeleton, joint, a, b, t))
            # A bridge that makes the limb's points jump (HDM_tr_throwBasketball_014's fingers, 9.5 cm
            # in a frame where they moved 2 cm) is not taken: the points are what the animator sees.
            if np.array_equal(trial, q):
                continue
            trial_jumps = self.points_jump(trial)
            if trial_jumps and jumps is None:
                jumps = self.points_jump(q)
            if not (trial_jumps and not jumps):
                moved |= (trial[:, joint] != q[:, joint]).any(axis=-1)
                q, jumps = trial, trial_jumps
        changed_frames = np.flatnonzero(moved)
        return _continuous_between(q, changed_frames[0], changed_frames[-1]) if len(changed_frames) else q

    def settle(self, q: np.ndarray, spans: list[_Span]) -> np.ndarray:
        """``q`` with no joint of a repaired limb stepping, within :data:`TRANSITION_REACH` frames of a
        glitch, faster than both twice its 99th-percentile step away from the glitches and the
        captured clip's step at that frame (issue 21 §2): what the repair itself made fast.

        The candidates a repair chooses between are judged where the glitch goes in and out, so a
        child may still turn fast inside it (HDM_mm_throwBasketball_010's forearm by 25° per frame
        at 185 where the capture turned it 6°; the fingers of HDM_tr_rotateArmsBothBackward1Reps_016,
        which the capture never turned, by 14°).  Those steps are bridged in the joint's DOF space
        (:func:`dof_interpolate`), a bridge kept only when no more of the limb's points step over
        their own such bound than before.
        """
        original = self.original
        near = np.zeros(len(q), bool)
        for span in spans:
            near[max(span.start - TRANSITION_REACH, 0):span.stop + TRANSITION_REACH] = True
        away = ~(near[1:] & near[:-1])
        if not spans or not away.any():
            return q
        raw_steps = _steps(original)
        bounds = np.maximum(np.maximum(2.0 * np.percentile(raw_steps[away], 99, axis=0), raw_steps), CHANGE)
        raw_points = self.captured_point_steps
        point_bounds = np.maximum(2.0 * np.percentile(raw_points[away], 99, axis=0), raw_points) + 1e-9

        # The trials change frames near a glitch and the frame either side that a bridge's end reaches
        # (_bridged widens onto a frame next to a movable one): steps outside these frames are the same
        # in every trial, so their excess, a constant, is left out of the counts (issue 21's build time).
        touched = np.flatnonzero(near)
        first, last = max(int(touched[0]) - 2, 0), min(int(touched[-1]) + 2, len(q) - 1)

        def excess(*trials):   # per trial (steps of the limb's points over their bound, of its joints over theirs)
            points_over = (self._trials_point_steps(trials, first, last) > point_bounds[first:last]).sum(axis=(1, 2))
            return [(int(points), int((_steps(rotations[first:last + 1, joints])   # the limb's joints only
                                       > bounds[first:last, joints] + 1e-9).sum()))
                    for points, rotations in zip(points_over, trials)]
        q = q.copy()
        joints = sorted({j for span in spans for j in subtree(self.skeleton, span.joint)})
        score, = excess(q)
        for joint in joints:   # parents before children: a joint's steps do not depend on its children
            # The captured rotation back: where the glitch runs to the clip's end there is nothing to
            # bridge to, and a twist of the fingers about their own bone moves no point.
            captured = q.copy()
            captured[near, joint] = original[near, joint]
            trial_score, = excess(captured)
            if trial_score[0] <= score[0] and trial_score[1] < score[1]:
                q, score = captured, trial_score
            bridged = _bridged(q[:, joint], ~away, near, bounds[:, joint],
                               lambda a, b, t, joint=joint: dof_interpolate(self.skeleton, joint, a, b, t))
            if np.array_equal(bridged, q[:, joint]):
                continue
            alone = q.copy()
            alone[near, joint] = bridged[near]   # dof_interpolate projects even its ends onto the DOFs
            # The joints below bridged over the same frames keep the limb's end where it was at both ends.
            limb = alone.copy()
            for start, count in _runs(_angle(bridged, q[:, joint]) > CHANGE):
                lo, hi = max(start - 1, 0), min(start + count, len(q) - 1)
                t = (np.arange(lo, hi + 1) - lo) / max(hi - lo, 1)
                for below in subtree(self.skeleton, joint)[1:]:
                    limb[lo + 1:hi, below] = dof_interpolate(self.skeleton, below, q[lo, below], q[hi, below],
                                                             t)[1:-1]
            for trial, trial_score in zip((alone, limb), excess(alone, limb)):   # in one kinematics pass
                if trial_score[0] <= score[0] and trial_score[1] < score[1]:
                    q, score = trial, trial_score
                    break
        # Its trials change frames near a glitch, and the ends of a bridge reach a frame beyond.
        return _continuous_between(q, int(touched[0]) - 1, int(touched[-1]) + 1)

    def point_bounds(self, spans: list[_Span]) -> np.ndarray:
        """Per joint origin and end site (the columns of :meth:`_point_steps`), twice the 99th
        percentile of its steps (metres) in the captured clip (issue 21 §2).

        The steps that touch a frame of a glitch above the point are left out: they are the glitch,
        not the clip's motion (HDM_dg_squat1Reps_026's femur flips put 4x the clip's p99 into its
        toes'), and a bound they set would let the glitch pass itself.  Frames near a glitch stay
        in: they are captured motion (the throw the glitch happens in), and a bound without them
        is one the capture itself breaks there.
        """
        skeleton = self.skeleton
        ends = sorted(skeleton.end_sites)
        steps = self.captured_point_steps
        glitched = np.zeros(steps.shape, bool)
        for span in spans:
            below = subtree(skeleton, span.joint)
            columns = below[1:] + [skeleton.n_joints + k for k, j in enumerate(ends) if j in below]
            glitched[max(span.start - 1, 0):span.stop, columns] = True
        # The columns no glitch touches in one call, those with the same glitched steps in one call
        # each (the same percentile, column by column).
        bounds = 2.0 * np.percentile(steps, 99, axis=0)
        groups: dict[bytes, list[int]] = {}
        for c in np.flatnonzero(glitched.any(axis=0)):
            groups.setdefault(glitched[:, c].tobytes(), []).append(int(c))
        for columns in groups.values():
            kept = ~glitched[:, columns[0]]
            bounds[columns] = 2.0 * np.percentile(steps[kept][:, columns], 99, axis=0) if kept.any() else np.inf
        return bounds

    def settle_points(self, q: np.ndarray, spans: list[_Span]) -> np.ndarray:
        """``q`` with no joint origin or end site of a repaired limb stepping more than its
        :meth:`point_bounds` within :data:`TRANSITION_REACH` frames of a glitch.

        A flip's entry is often a fast swing as well as the twist the repair takes out
        (HDM_mm_throwBasketball_010's upper arm swings 33° in the frame after its flip, and the
        elbow steps 6.4 cm where the clip's p99 is 3.1): the rotation of the joint that places the
        point (its parent, nearest first, up to the glitch joint) is bridged across the step
        (:func:`_bridged`, in the joint's DOF space, its bound the largest step that leaves the
        point within its own), the joints below keeping their local rotations; a bridge is kept only
        when fewer of the limb's points step over their bounds and no joint turns over the limit.
        """
        bounds = self.point_bounds(spans) + 1e-9
        skeleton = self.skeleton
        n_joints, ends = skeleton.n_joints, sorted(skeleton.end_sites)
        near = np.zeros(len(q), bool)
        for span in spans:
            near[max(span.start - TRANSITION_REACH, 0):span.stop + TRANSITION_REACH] = True
        limb = sorted({j for span in spans for j in subtree(skeleton, span.joint)})
        glitch_joints = {span.joint for span in spans}

        def over(rotations):
            return (self._point_steps(rotations) > bounds) & (near[1:] & near[:-1])[:, None]

        def movers(column):
            """The limb joints whose rotations place a point, nearest first, up to a glitch joint."""
            joint = ends[column - n_joints] if column >= n_joints else int(skeleton.parents[column])
            chain = []
            while joint >= 0 and joint in limb:
                chain.append(joint)
                if joint in glitch_joints:
                    break
                joint = int(skeleton.parents[joint])
            return chain
        fast = over(q)
        tried: set[tuple[int, int]] = set()
        while True:
            todo = [(int(f), int(c)) for f, c in zip(*np.nonzero(fast)) if (int(f), int(c)) not in tried]
            if not todo:   # its trials change frames near a glitch only
                return _continuous_between(q, int(np.flatnonzero(near)[0]), int(np.flatnonzero(near)[-1]))
            frame, column = todo[0]
            tried.add((frame, column))
            move = self._point_steps(q)[frame, column]   # q changes only when a bridge is kept, then the loop ends
            for joint in movers(column):
                steps = _angle(q[1:, joint], q[:-1, joint])
                eligible = np.zeros(len(steps), bool)
                eligible[frame] = True
                # The joint's step scaled down to what keeps the point within its bound.
                bound = np.full(len(steps), max(float(steps[frame]) * bounds[column] / move, CHANGE))
                bridged = _bridged(q[:, joint], eligible, near, bound,
                                   lambda a, b, t, joint=joint: dof_interpolate(skeleton, joint, a, b, t))
                if np.array_equal(bridged, q[:, joint]):
                    continue
                trial = q.copy()
                trial[near, joint] = bridged[near]
                trial_fast = over(trial)
                if trial_fast.sum() < fast.sum() and _steps(trial)[:, limb].max() <= self.limit:
                    q, fast = trial, trial_fast
                    break


def repair_glitches(motion: Motion) -> Motion:
    """The clip with its capture glitches taken out (see the module docstring).

    The frame count and every frame outside the glitches are kept;
    ``metadata["glitches_repaired"]`` lists what was repaired (as
    :meth:`Glitch.to_dict`), and ``metadata["glitches_left"]`` what could not
    be (empty when all went).

    Parameters
    ----------
    motion : Motion
        At its capture rate.

    Returns
    -------
    Motion
        ``motion`` itself when it has no glitch.
    """
    skeleton = motion.skeleton
    repair = _Repair(motion)
    # Steps are the same for any signs (|dot|): a clip slower than a handover, and so than a glitch,
    # needs no continuous copy nor a search (most clips: issue 21's build time).
    if _steps(motion.rotations).max(initial=0.0) <= handover_rate(motion.fps, repair.limit):
        return motion
    q = repair.original   # every step below makes a new array of it
    spans = repair.spans(q)
    if not spans and not repair.handovers(q, spans):
        return motion
    repaired, done, failed = [], [], set()
    for _ in range(4 * len(spans) + 4):   # spans: q's glitches (found once per q: issue 21's build time)
        todo = [s for s in spans if (s.joint, s.start, s.stop) not in failed]
        if not todo:
            break
        span = min(todo, key=lambda s: (s.joint, s.start))
        trial = repair.repaired(q, span)
        if repair.points_jump(trial):
            # Where keeping the limb's hinges on their axes makes its points jump (the capture twisted
            # the forearm too: HDM_tr_rotateArmsBothBackward1Reps_016), the smooth repair wins.
            trial = repair.repaired(q, span, respect_dofs=False)
        trial_spans = repair.spans(trial)
        if any((s.joint, s.start, s.stop) == (span.joint, span.start, span.stop) for s in trial_spans):
            failed.add((span.joint, span.start, span.stop))
            continue
        q, spans = trial, trial_spans
        repaired.append(span.record(skeleton))
        done.append(span)
    if done:
        q = repair.settle_points(repair.settle(repair.smooth_transitions(q, done), done), done)
    spans = repair.spans(q)
    # Handovers last: a flip's repair may take one out, and their spreading keeps the limb's points.
    handovers = repair.handovers(q, spans)
    if handovers:
        bounds = repair.point_bounds(done + handovers) + 1e-9
        for handover in handovers:
            q = make_continuous(spread_handover(q, handover, twist_axes(skeleton), TRANSITION_REACH,
                                                repair._point_steps, bounds), axis=0)
            repaired.append(handover.record(skeleton))
        spans = repair.spans(q)
        handovers = repair.handovers(q, spans)
    left = [s.record(skeleton) for s in spans] + [h.record(skeleton) for h in handovers]
    return motion.copy(rotations=q, metadata={
        **motion.metadata, "glitches_repaired": [g.to_dict() for g in sorted(repaired, key=lambda g: g.start)],
        "glitches_left": [g.to_dict() for g in left]})
