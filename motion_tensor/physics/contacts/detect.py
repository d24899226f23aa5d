"""Where the feet are and when they touch the floor: the floor a capture stands on
(:func:`find_floor`), the contacts (:func:`foot_contacts`, with hysteresis), the skate during
them (:func:`foot_skate`) and a synthesis's contacts from its clips' (:func:`cell_contacts`,
:func:`blended_contacts`); the package notes give the rules."""

from __future__ import annotations

import weakref
from collections import OrderedDict
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from ...errors import MotionTensorError
from ...rotations import quat_apply
from ...skeleton import Motion, Skeleton
from ..anthropometry import segment_map
from ..landmarks import BODY_SIDES, find_landmarks

__all__ = ["CONTACT_HEIGHT", "CONTACT_SPEED", "RELEASE_HEIGHT", "RELEASE_SPEED", "MIN_CONTACT", "MIN_SLOPE_SPAN",
           "Floor", "find_floor", "foot_contacts", "foot_skate", "cell_contacts", "blended_contacts"]

#: A contact starts below this height above the floor (m) ...
CONTACT_HEIGHT = 0.04
#: ... and this horizontal speed (m/s) of the lowest foot point.
CONTACT_SPEED = 0.3
#: It lasts while the point stays below this height (m) ...
RELEASE_HEIGHT = 0.06
#: ... and this speed (m/s).
RELEASE_SPEED = 0.6
#: Contacts shorter than this (s) are dropped.
MIN_CONTACT = 0.05

#: A floor is tilted along a horizontal direction only where the feet rest at places this far
#: apart along it (m); a capture floor's tilt is a few cm per metre.
MIN_SLOPE_SPAN = 1.0


@dataclass(frozen=True)
class Floor:
    """A floor plane: the points ``p`` with ``normal @ p == offset`` (``normal`` unit, up).

    A capture's floor need not be the plane ``height == 0``: CMU subject 02's
    walks rise 1.8 cm per metre along the walk, and its planted toes sit 0-5 cm
    up.  :func:`find_floor` fits one to a motion's resting feet.
    """

    normal: np.ndarray
    offset: float

    @classmethod
    def level(cls, height: float, up: int) -> "Floor":
        return cls(np.eye(3)[up], float(height))

    def heights(self, points: np.ndarray, up: int) -> np.ndarray:
        """Height along axis ``up`` of ``points`` (``(..., 3)``) above the plane."""
        return (points @ self.normal - self.offset) / self.normal[up]

    def moved(self, scale: float = 1.0, rotation: np.ndarray | None = None) -> "Floor":
        """The plane after the world is scaled by ``scale`` and then turned by the
        quaternion ``rotation`` (w first), as :func:`~motion_tensor.retarget.retarget`
        carries a motion's positions onto another rig."""
        normal = self.normal if rotation is None else quat_apply(rotation, self.normal)
        return Floor(normal, float(self.offset * scale))


def find_floor(motion: Motion) -> Floor:
    """The floor ``motion`` stands on: a plane through its feet's lowest points where they
    rest (slower than :data:`CONTACT_SPEED`, the lowest half of those frames), tilted only
    along horizontal directions in which they rest :data:`MIN_SLOPE_SPAN` apart, else level;
    level at the typical lowest foot point (5th percentile) when the feet never rest."""
    feet = _feet(motion)
    up = feet.up
    lowest = np.take_along_axis(feet.points, np.argmin(feet.points[..., up], axis=-1)[..., None, None],
                                axis=2)[:, :, 0]                              # (2, F, 3)
    heights = lowest[..., up]
    if not heights.size:
        return Floor.level(0.0, up)
    speed = _touching_speed(feet, feet.points[..., up] - heights.min(), motion.fps)
    resting = speed < CONTACT_SPEED
    if resting.sum() < 3:
        return Floor.level(float(np.percentile(heights.min(axis=0), 5)), up)
    points = lowest[resting]
    # Both feet rest at a place at once: keep the lower half, the foot on the floor.
    points = points[points[:, up] <= np.median(points[:, up])]
    across = [k for k in range(3) if k != up]
    flat = points[:, across] - points[:, across].mean(axis=0)
    _, _, directions = np.linalg.svd(flat, full_matrices=False)
    along = flat @ directions.T                                               # principal axes
    spans = np.percentile(along, 95, axis=0) - np.percentile(along, 5, axis=0)
    tilted = spans >= MIN_SLOPE_SPAN
    design = np.column_stack([along[:, tilted], np.ones(len(points))])
    coefficients, *_ = np.linalg.lstsq(design, points[:, up], rcond=None)
    slope = np.zeros(2)
    slope[tilted] = coefficients[:-1]
    # height = slope @ (directions @ (p_across - mean)) + c  ->  normal @ p = offset
    gradient = np.zeros(3)
    gradient[across] = directions.T @ slope
    normal = np.eye(3)[up] - gradient
    height_at_zero = coefficients[-1] - gradient[across] @ points[:, across].mean(axis=0)
    size = np.linalg.norm(normal)
    return Floor(normal / size, float(height_at_zero / size))


@dataclass(frozen=True, eq=False)
class _FootRig:
    """Where the feet are on one skeleton: the foot points and the leg joints.

    Their positions need only the legs and their ancestors: ``lower_body`` is the
    skeleton cut to those joints, ``kept`` their indices in the whole skeleton.
    """

    lower_body: Skeleton
    kept: np.ndarray         # (K,) joints of the skeleton in lower_body
    weights: np.ndarray      # (P, K + E) foot points from lower_body's joints and end sites
    end_sites: list[int]     # the E joints of lower_body whose end sites the points use
    counts: tuple[int, int]  # foot points per side
    legs: np.ndarray         # (2, 3) hip, knee, ankle joints per side, in the whole skeleton
    lower_legs: np.ndarray   # the same joints in lower_body
    up: int


@dataclass(frozen=True, eq=False)
class _Feet:
    """Where the feet are in a motion: per side, the foot points' tracks and the leg joints."""

    points: np.ndarray       # (2, F, P, 3) foot points per side (ankle, toes, toe tip)
    legs: np.ndarray         # (2, 3) hip, knee, ankle joints per side
    up: int
    leg_points: np.ndarray   # (F, 2, 3, 3) hip, knee and ankle positions per side


class _SkeletonCache:
    """Values found once per skeleton, looked up by the skeleton or by its contents: the live
    path fixes the same rig's feet on every slider change, through a copy scaled to the source's
    size that :func:`~motion_tensor.retarget.feet.feet_on_floor` builds anew each time (found
    again each time, its foot rig took 1.4 ms of the 4.4 ms fix of a 78-frame walk).  Entries
    go with their skeletons; of the contents, the last :attr:`SIZE` looked up are kept."""

    SIZE = 8

    def __init__(self):
        self._by_skeleton: "weakref.WeakKeyDictionary[Skeleton, object]" = weakref.WeakKeyDictionary()
        self._by_contents: "OrderedDict[tuple, object]" = OrderedDict()

    @staticmethod
    def _contents(skel: Skeleton) -> tuple:
        rotations = None if skel.axis_rotations is None else np.asarray(skel.axis_rotations).tobytes()
        return (tuple(skel.names), np.asarray(skel.parents).tobytes(), np.asarray(skel.offsets).tobytes(),
                tuple(skel.channels), skel.up_axis, rotations,
                tuple((int(j), np.asarray(v).tobytes()) for j, v in sorted(skel.end_sites.items())))

    def get(self, skel: Skeleton):
        found = self._by_skeleton.get(skel)
        if found is None:
            key = self._contents(skel)
            found = self._by_contents.get(key)
            if found is not None:
                self._by_contents.move_to_end(key)
                self._by_skeleton[skel] = found
        return found

    def put(self, skel: Skeleton, value) -> None:
        self._by_skeleton[skel] = value
        self._by_contents[self._contents(skel)] = value
        while len(self._by_contents) > self.SIZE:
            self._by_contents.popitem(last=False)


# Found once per skeleton, unless the reference pose decided which leg is the left one.
_FOOT_RIGS = _SkeletonCache()


def _foot_rig(motion: Motion) -> _FootRig:
    skel = motion.skeleton
    cached = _FOOT_RIGS.get(skel)
    if cached is not None:
        return cached
    reference = motion[:1] if motion.n_frames else skel
    smap = segment_map(reference)
    found = find_landmarks(reference)
    joints = found.joints()
    missing = [f"{s}_{l}" for s in BODY_SIDES for l in ("hip", "knee", "ankle")
               if f"{s}_{l}" not in joints]
    if missing:
        raise MotionTensorError(f"motion {motion.name!r}: cannot find the legs (missing "
                                f"{', '.join(missing)})")
    points = [p for side in smap.foot_points for p in side]
    weights, end_sites = smap.point_weights(points), smap.end_site_joints()
    legs = np.array([[joints[f"{s}_{l}"] for l in ("hip", "knee", "ankle")] for s in BODY_SIDES])
    used = np.flatnonzero(np.any(weights != 0.0, axis=0))
    used_sites = [end_sites[c - skel.n_joints] for c in used if c >= skel.n_joints]
    kept = _with_ancestors(skel, [*legs.ravel(), *used[used < skel.n_joints], *used_sites])
    lower_body, row = _cut(skel, kept)
    lower_weights = np.zeros((len(points), len(kept) + len(used_sites)))
    for c in used:
        column = row[c] if c < skel.n_joints else len(kept) + used_sites.index(end_sites[c - skel.n_joints])
        lower_weights[:, column] = weights[:, c]
    rig = _FootRig(lower_body, kept, lower_weights, [int(row[j]) for j in used_sites],
                   tuple(len(side) for side in smap.foot_points), legs, row[legs],
                   "xyz".index(skel.up_axis))
    if not found.pose_dependent:
        _FOOT_RIGS.put(skel, rig)
    return rig


def _with_ancestors(skel: Skeleton, joints) -> np.ndarray:
    """``joints`` and all their ancestors, in skeleton order (parents first)."""
    needed = set()
    for joint in joints:
        joint = int(joint)
        while joint >= 0 and joint not in needed:
            needed.add(joint)
            joint = int(skel.parents[joint])
    return np.array(sorted(needed), dtype=np.int64)


def _cut(skel: Skeleton, kept: np.ndarray) -> tuple[Skeleton, np.ndarray]:
    """The skeleton of the joints ``kept`` (a root-containing, ancestor-closed set), and per
    joint of ``skel`` its index there (-1: cut)."""
    row = np.full(skel.n_joints, -1, dtype=np.int64)
    row[kept] = np.arange(len(kept))
    parents = np.where(skel.parents[kept] < 0, -1, row[skel.parents[kept]])
    return Skeleton([skel.names[j] for j in kept], parents, skel.offsets[kept],
                    end_sites={int(row[j]): v for j, v in skel.end_sites.items() if row[j] >= 0},
                    up_axis=skel.up_axis), row


def _feet(motion: Motion) -> _Feet:
    rig = _foot_rig(motion)
    counts = rig.counts
    offsets = None if motion.offsets is None else motion.offsets[:, rig.kept]
    lower_body = Motion(rig.lower_body, motion.fps, motion.root_translation,
                        motion.rotations[:, rig.kept], offsets=offsets)
    positions = lower_body.positions(end_sites=rig.end_sites)
    tracks = np.einsum("pk,fkc->fpc", rig.weights, positions)
    width = max(counts)
    per_side = np.empty((2, motion.n_frames, width, 3))
    for side, (start, count) in enumerate(zip((0, counts[0]), counts)):
        per_side[side, :, :count] = tracks[:, start:start + count]
        per_side[side, :, count:] = tracks[:, start + count - 1:start + count]  # repeat the last
    return _Feet(per_side, rig.legs, rig.up, positions[:, rig.lower_legs])


def _heights(feet: _Feet) -> np.ndarray:
    """``(2, F, P)`` height of each foot point above the floor: the clip's typical lowest
    foot point (5th percentile over frames of the lower foot's lowest point)."""
    heights = feet.points[..., feet.up]
    floor = np.percentile(heights.min(axis=(0, 2)), 5) if heights.size else 0.0
    return heights - floor


def _horizontal(feet: _Feet, vectors: np.ndarray) -> np.ndarray:
    vectors = vectors.copy()
    vectors[..., feet.up] = 0.0
    return vectors


def _touching_speed(feet: _Feet, heights: np.ndarray, fps: float,
                    points: np.ndarray | None = None) -> np.ndarray:
    """``(2, F)`` horizontal speed of each foot's slowest point near the floor (its pivot:
    a rolling foot turns about the point it stands on); the lowest point's if none is near.
    ``points`` (default the feet's own) are the foot points where a fix moves them."""
    points = feet.points if points is None else points
    if points.shape[1] < 2:
        return np.zeros(points.shape[:2])
    velocity = _horizontal(feet, np.gradient(points, axis=1)) * fps
    speed = np.linalg.norm(velocity, axis=-1)
    near = heights < RELEASE_HEIGHT
    near |= heights == heights.min(axis=-1, keepdims=True)
    return np.where(near, speed, np.inf).min(axis=-1)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2])]


def _hysteresis(strict: np.ndarray, loose: np.ndarray, min_frames: int,
                landing: bool = False) -> np.ndarray:
    """Contacts starting at a ``strict`` frame and lasting while ``loose`` holds; with
    ``landing`` they start where ``loose`` began (a foot settling onto the floor); contacts
    shorter than ``min_frames`` dropped."""
    out = np.zeros_like(loose)
    for start, stop in _runs(loose):
        entered = np.flatnonzero(strict[start:stop])
        first = 0 if landing or not len(entered) else entered[0]
        if len(entered) and stop - start - first >= min_frames:
            out[start + first:stop] = True
    return out


def foot_contacts(motion: Motion, floor: "Floor | None" = None) -> np.ndarray:
    """``(F, 2)`` bool: whether the left and the right foot touch the floor, per frame.

    Heights count from ``floor`` (e.g. :func:`find_floor`'s, for a capture whose floor is
    tilted), by default from the clip's typical lowest foot point."""
    feet = _feet(motion)
    heights = _heights(feet) if floor is None else floor.heights(feet.points, feet.up)
    height = heights.min(axis=-1)
    speed = _touching_speed(feet, heights, motion.fps)
    min_frames = max(1, int(round(MIN_CONTACT * motion.fps)))
    return np.stack([
        _hysteresis((height[s] < CONTACT_HEIGHT) & (speed[s] < CONTACT_SPEED),
                    (height[s] < RELEASE_HEIGHT) & (speed[s] < RELEASE_SPEED), min_frames)
        for s in range(2)], axis=1)


def _checked_contacts(motion: Motion, contacts) -> np.ndarray:
    if contacts is None:
        return foot_contacts(motion)
    contacts = np.asarray(contacts)
    if contacts.shape != (motion.n_frames, 2):
        raise MotionTensorError(f"motion {motion.name!r}: contacts must have shape "
                                f"({motion.n_frames}, 2) (left, right per frame), got "
                                f"{contacts.shape}")
    return contacts.astype(bool)


def _contact_points(feet: _Feet, contacts: np.ndarray) -> list[list[tuple[int, int, int]]]:
    """Per side, the contacts as ``(start, stop, foot point)``: the point a foot stands on
    in a contact is the foot point lowest in most of its frames."""
    lowest = np.argmin(feet.points[..., feet.up], axis=-1)
    n_points = feet.points.shape[2]
    return [[(start, stop, int(np.argmax(np.bincount(lowest[side, start:stop],
                                                     minlength=n_points))))
             for start, stop in _runs(contacts[:, side])] for side in range(2)]


def foot_skate(motion: Motion, contacts: np.ndarray | None = None) -> float:
    """Mean horizontal speed (m/s) of the feet while in contact.

    A foot in contact (``contacts``, default :func:`foot_contacts`) stands on
    one foot point, the one lowest in most of the contact's frames; the mean
    of that point's horizontal speed between consecutive contact frames, over
    both feet.  0 when no foot stays in contact two frames.
    """
    contacts = _checked_contacts(motion, contacts)
    feet = _feet(motion)
    slides = []
    for side, runs in enumerate(_contact_points(feet, contacts)):
        for start, stop, point in runs:
            steps = _horizontal(feet, np.diff(feet.points[side, start:stop, point], axis=0))
            slides.append(np.linalg.norm(steps, axis=-1))
    slides = np.concatenate(slides) if slides else np.zeros(0)
    return float(slides.mean() * motion.fps) if slides.size else 0.0


# ------------------------------------------------------------------- synthesized motions

def cell_contacts(tensor) -> np.ndarray:
    """Contacts of every cell of a :class:`~motion_tensor.tensor.MotionTensor`,
    ``(n_1, ..., n_N, F, 2)`` bool, from its aligned clips."""
    grid = np.zeros(tuple(tensor.grid_shape) + (tensor.n_frames, 2), dtype=bool)
    for cell in tensor.cells():
        grid[cell] = foot_contacts(tensor.motion(cell))
    return grid


def blended_contacts(contacts: np.ndarray,
                     weights: "Mapping[str, Sequence[float]] | Sequence[Sequence[float]]"
                     ) -> np.ndarray:
    """``(F, 2)`` contacts of a synthesis: the cells' contacts weighted by the synthesis weights.

    Parameters
    ----------
    contacts : ndarray of bool, shape (n_1, ..., n_N, F, 2)
        :func:`cell_contacts` of the tensor.
    weights : mapping or sequence
        One weight row per natural mode, in the tensor's mode order: a synthesized
        motion's ``model.weight_rows(motion.metadata["weights"])``, or one-hot rows for a reconstructed cell.

    Returns
    -------
    ndarray of bool
        A foot is in contact where the weighted share of cells with it in contact,
        weights normalised per mode, is at least one half.
    """
    rows = list(weights.values()) if isinstance(weights, Mapping) else list(weights)
    contacts = np.asarray(contacts, dtype=float)
    grid = contacts.shape[:-2]
    if len(rows) != len(grid) or any(len(r) != n for r, n in zip(rows, grid)):
        raise MotionTensorError(f"blended_contacts: weights of lengths "
                                f"{[len(r) for r in rows]} do not fit the tensor grid {grid}")
    share = contacts
    for row in rows:
        row = np.asarray(row, dtype=float)
        total = row.sum()
        if not np.isfinite(total) or abs(total) < 1e-12:
            raise MotionTensorError(f"blended_contacts: a mode's weights must have a non-zero "
                                    f"finite sum, got {row}")
        share = np.tensordot(row / total, share, axes=(0, 0))
    return share >= 0.5
