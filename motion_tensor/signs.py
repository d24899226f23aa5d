"""Quaternion signs and calibration twists made consistent across clips, so that they blend.

q and -q are one rotation, and a joint whose clip sits half a turn about its bone from the
other clips' (an actor's calibration, not motion) is the same limb pose on another branch:
a linear blend of such clips passes through near-zero quaternions and spins the joint.
:func:`consistent_quaternions` makes a set of clips' tracks continuous in time, turns such
joints back with their limbs kept in place and gives each clip one sign per joint against a
robust mean of all clips (:func:`mean_tracks`), never per frame against one reference clip.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .glitches import bone_axes
from .joint_dofs import BENT, bending_hinges, dof_error, hinge_angle, subtree
from .rotations import (axis_angle_quat, make_continuous, quat_angle, quat_apply, quat_conjugate,
                        quat_multiply, quat_normalize, twist_angle)
from .skeleton import Skeleton

__all__ = ["CALIBRATION_TWIST", "mean_tracks", "consistent_quaternions"]


#: Degrees about its bone from which a clip's joint is taken to sit on another calibration than the
#: other clips' (an actor's, not a motion's): issue 21 found 160-180° on HDM05, motions within 90°.
CALIBRATION_TWIST = 120.0


def mean_tracks(rotations: np.ndarray) -> np.ndarray:
    """A robust per-frame mean of each joint over clips ``(n, F, J, 4)`` (each continuous in time).

    Per joint, the clip closest to all others (the medoid, by mean ``|<q_a, q_b>|``) sets the
    signs, one per clip, and the mean is taken over the clips within 120° of it, so that clips on
    another calibration do not pull it.
    """
    by_frame = rotations.transpose(1, 2, 0, 3)                                               # (F, J, n, 4)
    closeness = np.abs(by_frame @ by_frame.transpose(0, 1, 3, 2)).mean(axis=0).transpose(1, 2, 0)  # (n, n, J)
    medoid = np.argmax(closeness.sum(axis=1), axis=0)                                        # (J,)
    joints = np.arange(rotations.shape[2])
    reference = rotations[medoid, :, joints].transpose(1, 0, 2)                              # (F, J, 4)
    signs = np.sign(np.einsum("nfjc,fjc->nj", rotations, reference))
    signs[signs == 0] = 1.0
    near = closeness[medoid, :, joints].T >= np.cos(np.radians(CALIBRATION_TWIST / 2))      # (n, J)
    return quat_normalize(np.einsum("nj,nfjc->fjc", signs * near, rotations))


#: Degrees by which turning a joint may move a 1-DOF joint below it off its axis: the bones' rest
#: offsets are not exactly collinear (HDM05's forearm points 0.3° off the upper arm's axis).
DOF_TOLERANCE = 0.5
#: Metres by which turning a joint may move a point of its limb (the same non-collinear offsets:
#: 0.3° on a 0.3 m forearm is 1.6 mm).
POINT_TOLERANCE = 0.003


class _Limb:
    """One clip's rotations ``(F, J, 4)`` as they were, and how a turned version of them scores."""

    def __init__(self, q: np.ndarray, skeleton: Skeleton, axes: np.ndarray, mean: np.ndarray,
                 rotating: np.ndarray):
        self.original, self.skeleton, self.axes, self.mean, self.rotating = q, skeleton, axes, mean, rotating
        self._plans: dict[int, _LimbPlan] = {}

    def plan(self, joint: int) -> _LimbPlan:
        """``joint``'s limb, laid out once per clip and joint: every trial of a turn scores it."""
        if joint not in self._plans:
            self._plans[joint] = _LimbPlan(self, joint)
        return self._plans[joint]

    def points(self, q: np.ndarray, joint: int) -> np.ndarray:
        """The origins of ``joint``'s limb's joints and their end sites ``(F, P, 3)``, in the frame of
        ``joint``'s parent at ``joint``'s origin: what a turn of the limb must keep.

        The joints above, which place that frame, are the same in every trial, so a point moves in
        the world as far as it moves here; and the limb alone is a few products where the whole
        skeleton's kinematics was a pass per level (issue 21: build time)."""
        plan = self.plan(joint)
        orientation = np.empty((len(q), len(plan.joints), 4))
        origin = np.zeros((len(q), len(plan.joints), 3))
        orientation[:, 0] = q[:, joint]
        for rows, parents, below, offsets in plan.levels:   # its joints' places and orientations in one product each
            origin[:, rows] = origin[:, parents] + quat_apply(orientation[:, parents], offsets)
            orientation[:, rows] = quat_multiply(orientation[:, parents], q[:, below])
        if plan.tips is None:
            return origin
        rows, tips = plan.tips
        tips = origin[:, rows] + quat_apply(orientation[:, rows], tips)
        return np.concatenate([origin, tips], axis=1)

    def score(self, q: np.ndarray, joint: int) -> _Score:
        """How ``q`` leaves ``joint``'s limb: (a 1-DOF joint bent the other way, moved off its axis,
        a point moved, summed mean distance of the limb's joints to the other clips' mean); smaller
        is better, compared as a tuple is, each part found only when the parts before tie."""
        return _Score(self.plan(joint), q)

    def compensated(self, q: np.ndarray, joint: int, angle: float) -> np.ndarray:
        """``q`` with ``joint``'s children given rotations for ``joint`` turned by ``-angle`` about its bone.

        Each rotating child either keeps its world orientation or hands the turn on about its own
        bone (its points stay either way), whichever leaves its limb better by :meth:`score`: a
        1-DOF joint kept on its axis first (a half turn about the upper arm flips the elbow's hinge
        axis, so the elbow keeps its hinge only by handing the turn on: ``R_y(π) R_x(θ) R_y(π)⁻¹ =
        R_x(−θ)``, and the wrist, which twists about the forearm, takes it), then its points where
        they were, then nearness to the other clips' mean.
        """
        correction = axis_angle_quat(self.axes[joint], angle)
        for child in self.skeleton.children(joint):
            if not self.rotating[child]:
                continue
            kept = q.copy()
            kept[:, child] = quat_multiply(correction, q[:, child])
            trials = [kept]
            if self.axes[child].any():
                handed = kept.copy()
                handed[:, child] = quat_multiply(kept[:, child], quat_conjugate(axis_angle_quat(self.axes[child], angle)))
                trials.append(self.compensated(handed, child, angle))
            q = min(trials, key=lambda trial: self.score(trial, child))
        return q


class _LimbPlan:
    """A joint's limb in one clip: its kinematic levels, and its hinges and axes as the clip holds them."""

    def __init__(self, limb: _Limb, joint: int):
        skeleton, original = limb.skeleton, limb.original
        self.limb, self.joint = limb, joint
        self.joints = joints = subtree(skeleton, joint)
        row = {j: k for k, j in enumerate(joints)}
        self.levels = []
        level = [joint]
        while True:
            below = [j for j in joints if skeleton.parents[j] in level]
            if not below:
                break
            self.levels.append(([row[j] for j in below], [row[int(skeleton.parents[j])] for j in below], below,
                                skeleton.offsets[below]))
            level = below
        ends = [j for j in sorted(skeleton.end_sites) if j in row]
        self.tips = ([row[j] for j in ends], np.stack([skeleton.end_sites[j] for j in ends])) if ends else None
        # The hinges bent in the captured clip and their sides, and its DOF errors, found once for the
        # trials' checks: half a turn about the bone above a hinge keeps the limb's points only with
        # the hinge's angle negated (R_y(π) R_x(θ) R_y(π)⁻¹ = R_x(−θ)), an elbow bent 30° then -30°.
        self.hinges = []
        for j in bending_hinges(skeleton, joints):
            before = hinge_angle(skeleton, j, original[:, j])
            bent = np.abs(before) > BENT
            if bent.any():
                self.hinges.append((j, bent, np.sign(before[bent])))
        self.dof_errors = [(j, dof_error(skeleton, j, original[:, j])) for j in joints
                           if len(skeleton.rotation_channels(j)) == 1]
        self.rotating = [j for j in joints if limb.rotating[j]]
        self._points_before = None

    @property
    def points_before(self) -> np.ndarray:
        if self._points_before is None:
            self._points_before = self.limb.points(self.limb.original, self.joint)
        return self._points_before


class _Score:
    """:meth:`_Limb.score` of one trial: its four parts, each computed when a comparison reaches it."""

    def __init__(self, plan: _LimbPlan, q: np.ndarray):
        self.plan, self.q = plan, q
        self._parts: list = []

    def part(self, k: int):
        plan, q, skeleton = self.plan, self.q, self.plan.limb.skeleton
        while len(self._parts) <= k:
            n = len(self._parts)
            if n == 0:   # a hinge bent the other way in most frames the captured clip holds it bent
                value = any(np.mean(np.sign(hinge_angle(skeleton, j, q[:, j])[bent]) != sign) > 0.5
                            for j, bent, sign in plan.hinges)
            elif n == 1:   # dof_violation against the captured clip, its side found once
                worst = 0.0
                for j, before in plan.dof_errors:
                    worst = max(worst, float((dof_error(skeleton, j, q[:, j]) - before).max(initial=0.0)))
                value = worst > DOF_TOLERANCE
            elif n == 2:
                moved = float(np.linalg.norm(plan.limb.points(q, plan.joint) - plan.points_before, axis=-1).max())
                value = moved > POINT_TOLERANCE
            else:
                mean = plan.limb.mean
                value = sum(float(quat_angle(q[:, j], mean[:, j]).mean()) for j in plan.rotating)
            self._parts.append(value)
        return self._parts[k]

    def __lt__(self, other: _Score) -> bool:
        for k in range(4):   # as tuples compare: the first parts that differ decide
            mine, theirs = self.part(k), other.part(k)
            if mine != theirs:
                return mine < theirs
        return False


def _turn_back(q: np.ndarray, skeleton: Skeleton, axes: np.ndarray, joint: int, angle: float,
               mean: np.ndarray, rotating: np.ndarray) -> tuple[np.ndarray, float | None]:
    """One clip ``q (F, J, 4)`` with ``joint`` turned back by ``angle`` about its bone, its limb kept.

    Tried: the turn by ``angle`` and by a half turn the same way (the only turn about the upper arm
    that a bent hinge elbow below it can follow, see :meth:`_Limb.compensated`); the one that
    bends no knee or elbow of the limb the other way, keeps its 1-DOF joints on their axes and its
    points in place and is nearest the mean, or no turn when neither keeps them.  A turn that keeps
    the points only with a bent hinge below negated (tr's rhumerus in depositFloorR, half a turn
    from the other actors' above an elbow bent forwards like theirs) is the limb held another way,
    not a calibration: the elbow would read bent backwards.  Returns the rotations and the turn made (None: none).
    """
    limb = _Limb(q, skeleton, axes, mean, rotating)
    plans = [(limb.score(q, joint), None, q)]
    for turn in sorted({float(angle), float(np.copysign(np.pi, angle))}):
        trial = q.copy()
        trial[:, joint] = quat_multiply(q[:, joint], quat_conjugate(axis_angle_quat(axes[joint], turn)))
        trial = limb.compensated(trial, joint, turn)
        plans.append((limb.score(trial, joint), turn, trial))
    score, turn, best = min(plans, key=lambda plan: plan[0])
    return best, turn


def consistent_quaternions(rotations: np.ndarray, skeletons: Sequence[Skeleton], mean: np.ndarray | None = None
                           ) -> tuple[np.ndarray, list[list[tuple[str, float]]], np.ndarray]:
    """Clips' local rotations ``(n, F, J, 4)`` made blendable: continuous, on one calibration, one sign.

    1. each clip's track continuous in time (no sign change between neighbouring frames);
    2. a joint that sits more than :data:`CALIBRATION_TWIST` degrees about its bone from the
       robust mean of all clips (:func:`mean_tracks`; or ``mean`` given, e.g. a tensor's) is
       turned back by its mean offset, its limb kept where it is (:func:`_turn_back`);
    3. each clip gets one sign per joint, the one nearer the mean over all its frames.

    Never per frame against one reference clip: a blend of two clips then passes through no
    near-zero quaternion.  Returns the rotations, per clip the ``(joint, degrees)`` turned back,
    and the mean.
    """
    q = make_continuous(quat_normalize(rotations), axis=1)
    if mean is None:
        mean = mean_tracks(q)
    rotating = np.zeros(q.shape[2], bool)
    rotating[skeletons[0].rotating_joints()] = True
    axes_of = {}
    for skeleton in skeletons:
        if id(skeleton) not in axes_of:
            axes = bone_axes(skeleton).copy()
            # Only joints whose children all rotate: a turn handed on must have somewhere to go.
            axes[[j for j in range(skeleton.n_joints) if not rotating[j]
                  or not all(rotating[c] for c in skeleton.children(j))]] = 0.0
            axes_of[id(skeleton)] = axes
    clip_axes = np.stack([axes_of[id(s)] for s in skeletons])                       # (n, J, 3)

    def calibration_offsets(clips) -> np.ndarray:
        """Per clip and joint, the circular mean over frames of its turn about the bone from the mean."""
        offsets = quat_multiply(quat_conjugate(mean), q[clips])
        return np.angle(np.exp(1j * twist_angle(offsets, clip_axes[clips, None])).mean(axis=1))

    limit = np.radians(CALIBRATION_TWIST)
    turned = [[] for _ in skeletons]
    for k in np.flatnonzero((np.abs(calibration_offsets(slice(None))) > limit).any(axis=1)):
        skeleton, axes = skeletons[k], clip_axes[k]
        angles = calibration_offsets([k])[0]
        for j in range(q.shape[2]):   # parents first: a turn handed on changes the children's offsets
            if abs(angles[j]) > limit and axes[j].any():
                q[k], turn = _turn_back(q[k], skeleton, axes, j, float(angles[j]), mean, rotating)
                if turn is not None and not any(name == skeleton.names[skeleton.parents[j]]
                                                for name, _ in turned[k]):
                    # a child turned after its parent is the same calibration, reported once
                    turned[k].append((skeleton.names[j], round(float(np.degrees(turn)), 1)))
                angles = calibration_offsets([k])[0]
    signs = np.sign(np.einsum("nfjc,fjc->nj", q, mean))
    signs[signs == 0] = 1.0
    return q * signs[:, None, :, None], turned, mean
