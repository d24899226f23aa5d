"""Finding capture glitches: a joint that turns faster than a body can, and back (see the package)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..rotations import make_continuous, quat_angle, quat_conjugate, quat_exp, quat_log, quat_multiply, swing_twist
from ..skeleton import Motion, Skeleton

__all__ = ["Glitch", "bone_axes", "step_limit", "MAX_TURN_RATE", "MAX_SPREAD", "FLIP_SIZE"]

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])

#: Degrees per second no joint turns: 45° in one frame at HDM05's 120 Hz.
MAX_TURN_RATE = 45.0 * 120.0
#: At low rates the limit per frame is capped, so that a flip still shows (180° is the most a
#: rotation can differ by).
MAX_STEP = 150.0
#: Frames a flip may be spread over.
MAX_SPREAD = 4
#: Degrees from which an offset is a flip rather than a jump.
FLIP_SIZE = 120.0
#: Child bones within this angle of each other share one bone axis (degrees).
_BONE_AGREEMENT = 15.0


@dataclass(frozen=True)
class Glitch:
    """One glitch: ``joint`` is off from frame ``start`` up to (not including) ``stop``.

    ``size`` is how far off, in degrees; ``kind`` is ``"flip"`` (at least
    :data:`FLIP_SIZE`) or ``"jump"``; ``about_bone`` says the offset turns the
    joint about its own bone (the limb is where it should be, its twist is not).
    A ``"twist handover"`` (:mod:`.handover`) is ``joint`` handing ``size``
    degrees of twist to the joint ``partner`` below it, in transit from
    ``start`` to ``stop``.
    """

    joint: str
    start: int
    stop: int
    size: float
    kind: str
    about_bone: bool
    partner: str = ""

    def describe(self) -> str:
        """``"rfemur flip, frames 138–206"``, ``"rhumerus twist handover to rwrist, frames 326–330"``."""
        partner = f" to {self.partner}" if self.partner else ""
        return f"{self.joint} {self.kind}{partner}, frames {self.start}–{self.stop}"

    def to_dict(self) -> dict:
        return asdict(self)


def step_limit(fps: float) -> float:
    """Degrees per frame at ``fps`` that no joint turns (:data:`MAX_TURN_RATE`, capped at :data:`MAX_STEP`)."""
    return float(min(MAX_TURN_RATE / float(fps), MAX_STEP))


def bone_axes(skeleton: Skeleton) -> np.ndarray:
    """Per joint, the unit direction of its bone in its own frame ``(J, 3)``; zeros where it has none.

    The bone points to the children (when their offsets agree within
    15°) or, for a leaf, to its end site: the axis a turn leaves the limb's
    points on.  Kept on the skeleton, read-only, as its kinematic plans are: every
    repair and sign stage of a build asks for them (issue 21's build time).
    """
    found = skeleton.__dict__.get("_bone_axes")
    if found is not None:
        return found
    n_joints = skeleton.n_joints
    children: list[list[int]] = [[] for _ in range(n_joints)]
    for child, parent in enumerate(skeleton.parents[1:].tolist(), start=1):
        children[parent].append(child)
    axes = np.zeros((n_joints, 3))
    lengths = np.linalg.norm(skeleton.offsets, axis=1)
    agreement = np.cos(np.radians(_BONE_AGREEMENT))
    for j in range(n_joints):
        if children[j]:
            if not lengths[children[j]].all():
                continue
            units = skeleton.offsets[children[j]] / lengths[children[j], None]
        elif j in skeleton.end_sites and np.linalg.norm(skeleton.end_sites[j]) > 0:
            units = skeleton.end_sites[j][None] / np.linalg.norm(skeleton.end_sites[j])
        else:
            continue
        mean = units.mean(axis=0)
        norm = np.linalg.norm(mean)
        if norm > 0 and (units @ (mean / norm)).min() >= agreement:
            axes[j] = mean / norm
    axes.setflags(write=False)
    skeleton.__dict__["_bone_axes"] = axes
    return axes


@dataclass
class _Span:
    """A glitch as found: the steps into and out of it (first step index, step count), or None."""

    joint: int
    n_frames: int
    start: int
    stop: int
    size: float
    about_bone: bool
    entry: tuple[int, int] | None
    exit: tuple[int, int] | None
    spike: bool = False

    def boundaries(self) -> list[int]:
        """The frames where the joint goes off and comes back (clip ends left out)."""
        return [b for b, inside in ((self.start, self.start > 0), (self.stop, self.stop < self.n_frames))
                if inside]

    def record(self, skeleton: Skeleton) -> Glitch:
        return Glitch(skeleton.names[self.joint], int(self.start), int(self.stop), round(float(self.size), 1),
                      "flip" if self.size >= FLIP_SIZE else "jump", bool(self.about_bone))


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``(first index, length)`` of the runs of True in a 1-D mask."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return list(zip(starts.tolist(), (stops - starts).tolist()))


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return quat_angle(a, b, degrees=True)


def _offset_about_bone(offset: np.ndarray, axis: np.ndarray, limit: float) -> bool:
    """Whether ``offset`` is mostly a turn about ``axis``: its swing below half the step limit."""
    if not axis.any():
        return False
    swing, _ = swing_twist(offset, axis)
    return bool(_angle(swing, IDENTITY) < limit / 2)


def _motion_step(q: np.ndarray, frame: int, towards: int) -> np.ndarray:
    """The joint's mean step per frame over up to :data:`MAX_SPREAD` frames from ``frame`` away from a
    run, towards ``frame`` (``towards`` -1: the frames before it, +1: after it); identity at a clip end."""
    if towards < 0:
        far = max(frame - MAX_SPREAD, 0)
        span, step = frame - far, quat_multiply(quat_conjugate(q[far]), q[frame]) if frame > far else None
    else:
        far = min(frame + MAX_SPREAD, len(q) - 1)
        span, step = far - frame, quat_multiply(quat_conjugate(q[frame]), q[far]) if far > frame else None
    return IDENTITY if step is None else _power(step, 1.0 / span)


def _power(step: np.ndarray, times: float) -> np.ndarray:
    return quat_exp(times * quat_log(step))


def _entry_offset(q: np.ndarray, first: int, count: int) -> np.ndarray:
    """What a run of ``count`` fast steps from frame ``first`` adds to the joint (right-multiplied),
    less the motion it would have made in those frames at the speed of the frames before."""
    expected = quat_multiply(q[first], _power(_motion_step(q, first, -1), count))
    return quat_multiply(quat_conjugate(expected), q[first + count])


def _exit_offset(q: np.ndarray, first: int, count: int) -> np.ndarray:
    """The offset a run of fast steps from frame ``first`` takes out: ``q[first] = true * offset``."""
    last = first + count
    true = quat_multiply(q[last], _power(_motion_step(q, last, 1), -count))
    return quat_multiply(quat_conjugate(true), q[first])


def _joint_spans(q: np.ndarray, joint: int, steps: np.ndarray, limit: float, axis: np.ndarray
                 ) -> list[_Span]:
    """The glitches of one joint's continuous track ``q (F, 4)`` with steps ``(F - 1,)`` degrees."""
    n_frames = len(q)
    events, spans = [], []   # events: (first step, steps, offset quaternion)
    for first, count in _runs(steps > limit / 2):
        if count > MAX_SPREAD:
            continue   # a long fast run is motion, however fast, not a glitch that comes back
        net = float(_angle(q[first], q[first + count]))
        if net / count > limit:
            events.append((first, count, _entry_offset(q, first, count)))
        elif count >= 2:
            inner = _angle(q[first], q[first + 1:first + count])
            if inner.max() > limit:   # out and straight back within the run
                peak = first + 1 + int(np.argmax(inner))
                offset = quat_multiply(quat_conjugate(q[first]), q[peak])
                spans.append(_Span(joint, n_frames, first + 1, first + count, float(inner.max()),
                                   _offset_about_bone(offset, axis, limit), None, None, spike=True))
    open_event, cumulative = None, None
    for event in events:
        if open_event is None:
            open_event, cumulative = event, event[2]
            continue
        cumulative = quat_multiply(cumulative, event[2])
        if _angle(cumulative, IDENTITY) < limit:
            first, count, offset = open_event
            spans.append(_Span(joint, n_frames, first + 1, event[0] + event[1], float(_angle(offset, IDENTITY)),
                               _offset_about_bone(offset, axis, limit), (first, count), event[:2]))
            open_event = None
    if open_event is not None:   # never undone: off up to the nearer end of the clip
        first, count, offset = open_event
        size = float(_angle(offset, IDENTITY))
        about = _offset_about_bone(offset, axis, limit)
        if n_frames - first - 1 <= first + count:
            spans.append(_Span(joint, n_frames, first + 1, n_frames, size, about, (first, count), None))
        else:
            spans.append(_Span(joint, n_frames, 0, first + count, size, about, None, (first, count)))
    return spans


def _ancestors(skeleton: Skeleton, joint: int) -> set[int]:
    out, j = set(), int(skeleton.parents[joint])
    while j >= 0:
        out.add(j)
        j = int(skeleton.parents[j])
    return out


def _steps(q: np.ndarray) -> np.ndarray:
    """Degrees between neighbouring frames of unit quaternions ``(F, J, 4)``: ``(F - 1, J)``."""
    dots = np.abs(np.einsum("fjc,fjc->fj", q[1:], q[:-1]))
    return np.degrees(2.0 * np.arccos(np.minimum(dots, 1.0)))


def _spans(q: np.ndarray, skeleton: Skeleton, fps: float, axes) -> list[_Span]:
    """All glitches of continuous unit rotations ``q (F, J, 4)``, consequences of an ancestor's left out.

    ``axes``: the skeleton's :func:`bone_axes`, or a function giving them (called only for a clip
    with a step over the limit).
    """
    if len(q) < 2:
        return []
    limit = step_limit(fps)
    steps = _steps(q)
    if steps.max() <= limit:
        return []
    axes = axes() if callable(axes) else axes
    spans = []
    for j in skeleton.rotating_joints():
        if steps[:, j].max() > limit:
            spans += _joint_spans(q[:, j], int(j), steps[:, j], limit, axes[j])
    own = []
    for span in spans:
        above = _ancestors(skeleton, span.joint)
        causes = [b for other in spans if other.joint in above for b in other.boundaries()]
        if not all(any(abs(b - cause) <= MAX_SPREAD for cause in causes) for b in span.boundaries()):
            own.append(span)
    return sorted(own, key=lambda s: (s.start, s.joint))


def _continuous(motion: Motion) -> np.ndarray:
    """The clip's rotations (unit quaternions, as :class:`Motion` keeps them), continuous in time."""
    return make_continuous(motion.rotations, axis=0)
