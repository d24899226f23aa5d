"""The world-rotation transfer: per mapped target joint, the source joint's world rotation carried
onto the target's rest pose and aimed at its mapped descendants; the root follows the mid-hip
point scaled by the ratio of leg lengths (the package notes give the whole of it)."""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..errors import MotionTensorError
from ..physics.contacts import find_floor
from ..physics.landmarks import find_landmarks
from ..rotations import (
    IDENTITY, matrix_to_quat, nearest_rotation, quat_apply, quat_conjugate, quat_multiply,
    quat_to_matrix, swing_between, up_axis_turn,
)
from ..root_motion import RootMotion, check_root_motion_mode, root_motion as _root_motion
from ..skeleton import Motion, Skeleton
from .bone_maps import _SIDES, BoneMap, _checked_pairs, find_bone_map
from .feet import feet_on_floor

__all__ = ["retarget", "leg_length"]

_LEG = ("hip", "knee", "ankle")


def leg_length(skeleton: Skeleton, landmarks: Mapping[str, int] | None = None) -> float:
    """Mean over both legs of hip-knee plus knee-ankle distance in the rest pose, metres."""
    marks = dict(landmarks) if landmarks is not None else find_landmarks(skeleton).joints()
    missing = [f"{side}_{l}" for side in _SIDES for l in _LEG if f"{side}_{l}" not in marks]
    if missing:
        raise MotionTensorError(f"skeleton with root {skeleton.names[0]!r}: cannot find the legs "
                                f"(missing landmarks {', '.join(missing)})")
    rest = skeleton.rest_positions()
    return float(np.mean([
        np.linalg.norm(rest[marks[f"{s}_hip"]] - rest[marks[f"{s}_knee"]])
        + np.linalg.norm(rest[marks[f"{s}_knee"]] - rest[marks[f"{s}_ankle"]]) for s in _SIDES]))


def _body_frame(rest: np.ndarray, marks: Mapping[str, int], what: str) -> np.ndarray:
    """Rest-pose body axes as matrix columns: left, up (mid-hip to neck), forward."""
    missing = [k for k in ("left_hip", "right_hip", "neck") if k not in marks]
    if missing:
        raise MotionTensorError(f"{what}: cannot find {', '.join(missing)} to orient the body")
    mid_hip = 0.5 * (rest[marks["left_hip"]] + rest[marks["right_hip"]])
    up = rest[marks["neck"]] - mid_hip
    left = rest[marks["left_hip"]] - rest[marks["right_hip"]]
    up = up / np.linalg.norm(up)
    left = left - (left @ up) * up
    left = left / np.linalg.norm(left)
    return np.stack([left, up, np.cross(left, up)], axis=1)


def _fit_rotation(target_dirs: np.ndarray, source_dirs: np.ndarray, prior: np.ndarray,
                  prior_weight: float) -> np.ndarray:
    """Rotations ``(F, 4)`` best taking ``target_dirs (K, 3)`` onto ``source_dirs (F, K, 3)``,
    pulled towards ``prior (F, 4)`` where the directions leave the rotation open (Kabsch)."""
    return matrix_to_quat(nearest_rotation(_fit_matrix(target_dirs, source_dirs, prior, prior_weight)))


def _fit_matrix(target_dirs: np.ndarray, source_dirs: np.ndarray, prior: np.ndarray,
                prior_weight: float) -> np.ndarray:
    """The ``(F, 3, 3)`` matrices whose nearest rotations :func:`_fit_rotation` gives."""
    return np.einsum("fki,kj->fij", source_dirs, target_dirs) + prior_weight * quat_to_matrix(prior)


@dataclass(frozen=True, eq=False)
class _Plan:
    """What retargeting one source skeleton onto one target with one map needs, per joint."""

    up: np.ndarray                # source world -> target world axes (quaternion)
    sources: np.ndarray           # per mapped target joint (M rows), its source joint
    rest: np.ndarray              # their rest alignments (M, 4), target world -> source world
    owner: np.ndarray             # per target joint, the row it turns with, or -1 for none
    single: np.ndarray            # rows aiming at one mapped descendant (A,)
    single_aims: np.ndarray       # their (source joint, source aim joint) pairs (A, 2)
    single_dirs: np.ndarray       # their target rest aim directions (A, 3)
    multi: tuple[tuple[int, np.ndarray, np.ndarray], ...]  # (row, source aim pairs, directions)
    hips: tuple[int, int]         # target hip joints
    source_hips: tuple[int, int]
    ratio: float                  # target leg length / source leg length


def _aims(children: list[list[int]], joint: int, mapped: set[int]) -> list[int]:
    """The first mapped joint on each path down from ``joint``."""
    found, stack = [], list(children[joint])
    while stack:
        j = stack.pop()
        if j in mapped:
            found.append(j)
        else:
            stack.extend(children[j])
    return sorted(found)


def _make_plan(source: Skeleton, target: Skeleton, pairs: Mapping[str, str]) -> _Plan:
    src_marks = find_landmarks(source).joints()
    tgt_marks = _mapped_landmarks(src_marks, pairs, source, target)
    ratio = leg_length(target, tgt_marks) / leg_length(source, src_marks)
    up = up_axis_turn(source.up_axis, target.up_axis)
    # Rest alignments take target-world vectors to source-world ones, each in its rig's axes.
    src_rest, tgt_rest = source.rest_positions(), target.rest_positions()
    body = (_body_frame(src_rest, src_marks, f"source skeleton {source.names[0]!r}")
            @ _body_frame(tgt_rest, tgt_marks, f"target skeleton {target.names[0]!r}").T)
    body_q = matrix_to_quat(body)
    tgt_to_src = {target.index(t): source.index(s) for s, t in pairs.items()}
    mapped = sorted(tgt_to_src)
    row_of = {j: r for r, j in enumerate(mapped)}
    children = [[] for _ in target.names]
    for j, p in enumerate(target.parents[1:], start=1):
        children[p].append(j)
    tolerance = 1e-3 * leg_length(target, tgt_marks)
    owner = np.full(target.n_joints, -1)
    rest = np.empty((len(mapped), 4))
    single, single_aims, single_dirs, multi = [], [], [], []
    for j in range(target.n_joints):  # parents first, so a parent's rest alignment is known
        parent = int(target.parents[j])
        inherited = rest[owner[parent]] if parent >= 0 and owner[parent] >= 0 else body_q
        if j not in row_of:
            owner[j] = owner[parent] if parent >= 0 else -1
            continue
        row, s = row_of[j], tgt_to_src[j]
        owner[j] = row
        aims, dirs, src_dirs = [], [], []
        for d in _aims(children, j, set(row_of)):
            sd = tgt_to_src[d]
            t_vec, s_vec = tgt_rest[d] - tgt_rest[j], src_rest[sd] - src_rest[s]
            if min(np.linalg.norm(t_vec), np.linalg.norm(s_vec)) < tolerance:
                continue  # a joint at its aim's place gives no direction
            aims.append((s, sd))
            dirs.append(t_vec / np.linalg.norm(t_vec))
            src_dirs.append(s_vec / np.linalg.norm(s_vec))
        if not aims:
            rest[row] = inherited
        elif len(aims) == 1:
            rest[row] = quat_multiply(
                swing_between(quat_apply(body_q, dirs[0]), src_dirs[0], body[:, 0]), body_q)
            single.append(row)
            single_aims.append(aims[0])
            single_dirs.append(dirs[0])
        else:
            rest[row] = _fit_rotation(np.array(dirs), np.array(src_dirs)[None], body_q[None],
                                      _PRIOR_WEIGHT * len(aims))[0]
            multi.append((row, np.array(aims), np.array(dirs)))
    return _Plan(up=up, sources=np.array([tgt_to_src[j] for j in mapped], dtype=np.int64),
                 rest=rest, owner=owner, single=np.array(single, dtype=np.int64),
                 single_aims=np.array(single_aims, dtype=np.int64).reshape(-1, 2),
                 single_dirs=np.array(single_dirs).reshape(-1, 3), multi=tuple(multi),
                 hips=(tgt_marks["left_hip"], tgt_marks["right_hip"]),
                 source_hips=(src_marks["left_hip"], src_marks["right_hip"]), ratio=ratio)


# A joint aiming at several descendants (pelvis, chest) fits their directions, pulled this
# much per aim towards the source joint's own orientation where the directions leave it open.
_PRIOR_WEIGHT = 0.1

_PLANS: "weakref.WeakKeyDictionary[Skeleton, weakref.WeakKeyDictionary]" = \
    weakref.WeakKeyDictionary()


def _cached_plan(source: Skeleton, target: Skeleton, pairs: Mapping[str, str]) -> _Plan:
    """The plan for this pair of skeletons and map, made once (live synthesis calls again)."""
    per_target = _PLANS.setdefault(source, weakref.WeakKeyDictionary())
    per_map = per_target.setdefault(target, {})
    key = tuple(sorted(pairs.items()))
    if key not in per_map:
        per_map.clear()
        per_map[key] = _make_plan(source, target, pairs)
    return per_map[key]


def retarget(motion: Motion, target: Skeleton,
             bone_map: "Mapping[str, str] | BoneMap | None" = None, *,
             source_pose: Motion | None = None, target_pose: Motion | None = None,
             fix_feet: bool = False, root_motion: str | None = None) -> "Motion | RootMotion":
    """The motion played on ``target``, frame for frame.

    Parameters
    ----------
    motion : Motion
    target : Skeleton
        The rig to animate (its rest pose is its joints' identity rotations).
    bone_map : dict or BoneMap, optional
        ``{source joint: target joint}``; default :func:`find_bone_map`'s.
    source_pose, target_pose : Motion, optional
        A pose (the first frame) to align the rigs in instead of their rest poses,
        for rigs whose rest offsets are not their bind pose: a BVH whose first
        frame is the T-pose, as the CMU conversions for iClone have.
    fix_feet : bool
        Plant the target's feet where the source's touch the floor
        (:func:`~motion_tensor.physics.contacts.foot_contacts` of the source on
        its own floor, :func:`~motion_tensor.physics.contacts.find_floor`: a
        capture floor may sit above height 0 or tilt), given to
        :func:`~motion_tensor.physics.contacts.fix_foot_skate` with that floor
        scaled onto the target: the target's own foot geometry (ankle height,
        foot and toe length) is compensated by putting each planted foot's
        lowest point on the floor, and no toe ends below it.
    root_motion : {"KEEP", "IN_PLACE", "OBJECT"}, optional
        Split the result's root travel as :func:`~motion_tensor.root_motion.root_motion`
        does, after the feet are fixed (so that ``'OBJECT'``'s world pose keeps them
        planted); the result is then that :class:`~motion_tensor.root_motion.RootMotion`.

    Returns
    -------
    Motion or RootMotion
        On ``target``, at the motion's frame rate, with labels kept and
        ``metadata["retargeted_from"]`` (the source skeleton's root name) and
        ``metadata["leg_length_ratio"]`` (target over source) added; a
        RootMotion of it when ``root_motion`` is given.

    Raises
    ------
    MotionTensorError
        If the map names joints either skeleton lacks or pairs a target joint
        twice, the legs or neck cannot be found on either rig, or ``root_motion``
        is not a mode.
    """
    if root_motion is not None:
        check_root_motion_mode(root_motion, f"retarget {motion.name!r}")
        return _root_motion(retarget(motion, target, bone_map, source_pose=source_pose,
                                     target_pose=target_pose, fix_feet=fix_feet), root_motion)
    if not isinstance(target, Skeleton):
        raise MotionTensorError(f"retarget: the target must be a Skeleton, got "
                                f"{type(target).__name__}")
    pairs = (find_bone_map(motion.skeleton, target).pairs if bone_map is None
             else _checked_pairs(bone_map, motion.skeleton, target, f"retarget {motion.name!r}"))
    if fix_feet:
        floor = find_floor(motion)  # first: a source without feet is refused for its feet
        moved = retarget(motion, target, pairs, source_pose=source_pose, target_pose=target_pose)
        return feet_on_floor(motion, moved, floor)
    if source_pose is None and target_pose is None:
        return _retarget(motion, target, pairs)
    # In a rig re-based on a pose, that pose is the rest: world rotations are taken
    # relative to the pose's, W' = W P^-1, and given back as W = W' P.
    if source_pose is not None:
        rebased, pose = _rebased(motion.skeleton, source_pose, "source_pose")
        world = quat_multiply(motion.world_rotations(), quat_conjugate(pose))
        motion = motion.copy(skeleton=rebased, rotations=_locals(rebased, world), offsets=None)
    on_target = target
    if target_pose is not None:
        on_target, target_rest = _rebased(target, target_pose, "target_pose")
    result = _retarget(motion, on_target, pairs)
    if target_pose is None:
        return result
    world = quat_multiply(result.world_rotations(), target_rest)
    return result.copy(skeleton=target, rotations=_locals(target, world))


def _locals(skeleton: Skeleton, world: np.ndarray) -> np.ndarray:
    local = world.copy()
    local[:, 1:] = quat_multiply(quat_conjugate(world[:, skeleton.parents[1:]]), world[:, 1:])
    return local


def _rebased(skeleton: Skeleton, pose: Motion, what: str) -> tuple[Skeleton, np.ndarray]:
    """``skeleton`` with ``pose``'s first frame as its rest, and that frame's world rotations."""
    if not isinstance(pose, Motion) or pose.skeleton.names != skeleton.names or not pose.n_frames:
        raise MotionTensorError(f"retarget: {what} must be a Motion of at least one frame on the "
                                f"skeleton it poses (root {skeleton.names[0]!r})")
    first = pose[:1]
    points, rotations = first.positions()[0], first.world_rotations()[0]
    offsets = points - points[skeleton.parents]
    offsets[0] = points[0]
    return Skeleton(skeleton.names, skeleton.parents, offsets, skeleton.channels,
                    {j: quat_apply(rotations[j], v) for j, v in skeleton.end_sites.items()},
                    skeleton.up_axis, metadata=dict(skeleton.metadata)), rotations


def _retarget(motion: Motion, target: Skeleton, pairs: Mapping[str, str]) -> Motion:
    source = motion.skeleton
    plan = _cached_plan(source, target, pairs)
    n_frames = motion.n_frames
    positions = quat_apply(plan.up, motion.positions())
    # The source orientation of each mapped joint, carried onto the target's rest pose.
    prior = quat_multiply(quat_multiply(plan.up, motion.world_rotations()[:, plan.sources]),
                          plan.rest)
    mapped = prior.copy()
    if len(plan.single):
        aims = positions[:, plan.single_aims[:, 1]] - positions[:, plan.single_aims[:, 0]]
        aims /= np.maximum(np.linalg.norm(aims, axis=-1, keepdims=True), 1e-12)
        own = prior[:, plan.single]
        turned = quat_apply(own, plan.single_dirs)
        lateral = quat_apply(own, np.array([1.0, 0.0, 0.0]))
        mapped[:, plan.single] = quat_multiply(swing_between(turned, aims, lateral), own)
    if plan.multi:  # one SVD call for all of them
        fits = []
        for row, aim_pairs, dirs in plan.multi:
            aims = positions[:, aim_pairs[:, 1]] - positions[:, aim_pairs[:, 0]]
            aims /= np.maximum(np.linalg.norm(aims, axis=-1, keepdims=True), 1e-12)
            fits.append(_fit_matrix(dirs, aims, prior[:, row], _PRIOR_WEIGHT * len(aim_pairs)))
        rows = [row for row, _, _ in plan.multi]
        mapped[:, rows] = matrix_to_quat(nearest_rotation(np.stack(fits, axis=1)))
    world = np.concatenate([mapped, np.broadcast_to(IDENTITY, (n_frames, 1, 4))], axis=1)
    world = world[:, plan.owner]  # unmapped joints turn with their mapped chain (row -1: none)
    local = _locals(target, world)

    mid_hip = sum(_from_root(target, world, hip) for hip in plan.hips) / 2.0
    root = plan.ratio * positions[:, list(plan.source_hips)].mean(axis=1) - mid_hip
    return Motion(target, motion.fps, root, local, name=motion.name, source=motion.source,
                  labels=dict(motion.labels),
                  metadata={**motion.metadata, "retargeted_from": source.names[0],
                            "leg_length_ratio": plan.ratio})


def _from_root(skeleton: Skeleton, world: np.ndarray, joint: int) -> np.ndarray:
    """``(F, 3)`` position of ``joint`` relative to the root, from world rotations ``(F, J, 4)``."""
    offset = np.zeros((world.shape[0], 3))
    while joint > 0:
        parent = int(skeleton.parents[joint])
        offset += quat_apply(world[:, parent], skeleton.offsets[joint])
        joint = parent
    return offset


def _mapped_landmarks(src_marks: Mapping[str, int], pairs: Mapping[str, str],
                      source: Skeleton, target: Skeleton) -> dict[str, int]:
    """The target's landmark joints: the images of the source's through the map, then the
    target's own recognition for those the map does not carry over."""
    marks = find_landmarks(target).joints()
    for landmark, j in src_marks.items():
        image = pairs.get(source.names[j])
        if image is not None:
            marks[landmark] = target.index(image)
    return marks
