"""Retargeting: a motion on one skeleton played on another.

:func:`find_bone_map` pairs the joints of two rigs.  The joints that
:func:`~motion_tensor.physics.landmarks.find_landmarks` recognises (hips,
knees, ankles, toes, shoulders, elbows, wrists, hand ends, neck) are paired
first, so every rig the landmarks know by name (HDM05/CMU ASF, CMU BVH,
Mixamo, Rigify, Character Creator, Unreal, generic ``LeftUpLeg``) or by shape
maps alike.  Between those anchors: the body root (the common ancestor of hips
and neck), the joints along the spine, neck and clavicle chains, paired by
their position along the chain; below the wrists and ankles, fingers and toes
by finger name and number; anything else by identical side and body-part name.
Joints left without a partner are listed, not guessed.  A map is a plain
``{source joint: target joint}`` dict: edit it, save it as a JSON preset with
:func:`save_bone_map`, read it back with :func:`load_bone_map`.

:func:`retarget` transfers world-space bone orientations relative to each
rig's rest pose.  Per mapped target joint, the source joint's world rotation
is composed with a rest alignment (the rotation taking the target's rest
bone onto the source's, about the body frame both rigs share), then turned
so that the bone points exactly at the joint it aims at (its mapped
descendant): each mapped limb points the same way in the world as in the
source whatever the rest poses (T or A pose, bone rolls, axis conventions).
Joints aiming at several mapped descendants (pelvis, chest) take the best
fit of those directions.  Unmapped target joints (extra spine or twist
bones) keep their parent's world rotation, so a chain of them turns as one
with its mapped top joint.  The root follows the source's mid-hip point
scaled by the ratio of leg lengths, so feet stay on the floor.

Examples
--------
>>> import motion_tensor as mt                                                    # doctest: +SKIP
>>> clip = mt.load("HDM_bd_grabHighR_001_120.amc")                                 # doctest: +SKIP
>>> mixamo = mt.read_bvh("test_freebvh.bvh").skeleton                              # doctest: +SKIP
>>> mapping = bone_map(clip.skeleton, mixamo)                                      # doctest: +SKIP
>>> mapping["lfemur"]                                                              # doctest: +SKIP
'mixamorig:LeftUpLeg'
>>> on_mixamo = retarget(clip, mixamo, mapping)                                    # doctest: +SKIP
"""

from __future__ import annotations

import json
import os
import re
import weakref
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from .errors import MotionTensorError
from .files import atomic_write, read_json
from .physics.landmarks import LANDMARK_NAMES, Landmarks, find_landmarks, side_and_part
from .rotations import (
    IDENTITY, matrix_to_quat, nearest_rotation, quat_apply, quat_conjugate, quat_multiply,
    quat_to_matrix, swing_between,
)
from .root_motion import RootMotion, check_root_motion_mode, root_motion as _root_motion
from .skeleton import Motion, Skeleton

__all__ = ["BoneMap", "find_bone_map", "bone_map", "save_bone_map", "load_bone_map", "floor_on_target",
           "retarget", "leg_length", "BONE_MAP_FORMAT"]

#: The ``format`` field of a bone-map preset file.
BONE_MAP_FORMAT = "motion_tensor.bone_map"
_PRESET_VERSION = 1

_SIDES = ("left", "right")
_LEG = ("hip", "knee", "ankle")
# Tips (head top, toes, hand ends) are often end sites, not joints: no partner needed.
_TIPS = ("head_top", "left_toe", "right_toe", "left_hand_end", "right_hand_end")
# Segments between consecutive landmark joints whose inner joints are paired along the chain.
_LIMB_SEGMENTS = (("hip", "knee"), ("knee", "ankle"), ("shoulder", "elbow"), ("elbow", "wrist"))
_DIGIT = re.compile(r"(thumb|index|middle|mid|ring|pinky|little|big)\D*?0*(\d*)$")
_DIGIT_SYNONYMS = {"mid": "middle", "little": "pinky"}


@dataclass
class BoneMap:
    """Which target joint animates like which source joint, and what stayed unpaired.

    Attributes
    ----------
    pairs : dict of str to str
        ``{source joint: target joint}``, one-to-one; edit freely.
    how : dict of str to str
        Per paired source joint, how the pair was found: ``"landmark"``,
        ``"root"``, ``"chain"``, ``"digit"``, ``"name"`` or ``"preset"``.
    unmapped_source, unmapped_target : tuple of str
        Joints of either skeleton without a partner, in skeleton order.
    unmapped_landmarks : tuple of str
        Landmarks (``"left_knee"``, ``"neck"``, ...) recognised on one rig whose
        joint has no partner on the other, or recognised on neither: the limbs
        a retargeted motion cannot follow.
    """

    pairs: dict[str, str]
    how: dict[str, str] = field(default_factory=dict)
    unmapped_source: tuple[str, ...] = ()
    unmapped_target: tuple[str, ...] = ()
    unmapped_landmarks: tuple[str, ...] = ()

    def summary(self) -> str:
        """A short report: the pairs and the unmapped joints of both rigs."""
        lines = [f"{len(self.pairs)} joints paired"]
        lines += [f"  {s} -> {t} ({self.how.get(s, '?')})" for s, t in self.pairs.items()]
        lines.append("unmapped source joints: " + (", ".join(self.unmapped_source) or "none"))
        lines.append("unmapped target joints: " + (", ".join(self.unmapped_target) or "none"))
        if self.unmapped_landmarks:
            lines.append("landmarks without a partner: " + ", ".join(self.unmapped_landmarks))
        return "\n".join(lines)


# ---------------------------------------------------------------------------- matching

def _skeleton_of(rig: "Skeleton | Motion") -> Skeleton:
    return rig.skeleton if isinstance(rig, Motion) else rig


def _path_down(skel: Skeleton, ancestor: int, joint: int) -> list[int] | None:
    """Joints from ``ancestor`` down to ``joint`` (both included), or None if not an ancestor."""
    path = [joint]
    while path[-1] != ancestor:
        parent = int(skel.parents[path[-1]])
        if parent < 0:
            return None
        path.append(parent)
    return path[::-1]


def _common_ancestor(skel: Skeleton, joints: list[int]) -> int:
    chains = []
    for j in joints:
        chain = [j]
        while skel.parents[chain[-1]] >= 0:
            chain.append(int(skel.parents[chain[-1]]))
        chains.append(chain[::-1])
    common = 0
    for column in zip(*chains):
        if len(set(column)) != 1:
            break
        common = column[0]
    return common


def _chain_fractions(skel: Skeleton, path: list[int]) -> np.ndarray:
    """Position of each joint of ``path`` along it, 0 at the first joint, 1 at the last."""
    lengths = np.linalg.norm(skel.offsets[path[1:]], axis=1)
    arc = np.concatenate([[0.0], np.cumsum(lengths)])
    return arc / arc[-1] if arc[-1] > 0 else np.linspace(0.0, 1.0, len(path))


def _pair_chain(source_frac: np.ndarray, target_frac: np.ndarray) -> list[tuple[int, int]]:
    """Order-keeping pairs of inner chain joints, each joint of the shorter chain taking
    the joint of the longer one nearest in position along the chain."""
    swap = len(source_frac) > len(target_frac)
    short, long_ = (target_frac, source_frac) if swap else (source_frac, target_frac)
    pairs, start = [], 0
    for i, position in enumerate(short):
        stop = len(long_) - (len(short) - i) + 1  # leave a partner for each joint still to pair
        k = start + int(np.argmin(np.abs(long_[start:stop] - position)))
        pairs.append((k, i) if swap else (i, k))
        start = k + 1
    return pairs


def _digit_key(skel: Skeleton, joint: int, hand: int | None, foot: int | None):
    side, core = side_and_part(skel.names[joint])
    match = _DIGIT.search(core)
    if match is None:
        return None
    ancestor = int(skel.parents[joint])
    while ancestor >= 0 and ancestor not in (hand, foot):
        ancestor = int(skel.parents[ancestor])
    if ancestor < 0:
        return None
    kind = _DIGIT_SYNONYMS.get(match[1], match[1])
    return side, "hand" if ancestor == hand else "foot", kind, int(match[2] or 1)


class _Matcher:
    """Accumulates one-to-one pairs between two skeletons, first come first kept."""

    def __init__(self, source: Skeleton, target: Skeleton):
        self.source, self.target = source, target
        self.pairs: dict[int, int] = {}
        self.how: dict[int, str] = {}
        self.taken: set[int] = set()

    def add(self, s: int, t: int, how: str) -> None:
        if s not in self.pairs and t not in self.taken:
            self.pairs[s], self.how[s] = t, how
            self.taken.add(t)


def _landmark_pairs(m: _Matcher, src: dict[str, int], tgt: dict[str, int]) -> None:
    for name in sorted(src.keys() & tgt.keys()):
        m.add(src[name], tgt[name], "landmark")


def _body_root(skel: Skeleton, marks: dict[str, int]) -> int | None:
    needed = [marks.get(k) for k in ("left_hip", "right_hip", "neck")]
    return None if None in needed else _common_ancestor(skel, needed)


def _head_end(skel: Skeleton, found: Landmarks) -> int | None:
    """The joint the head top belongs to: the joint itself, the owner of its end site,
    or the joint the head top is extrapolated from."""
    point = found.points.get("head_top")
    if point is None:
        return None
    ref = max(point.terms, key=lambda term: term[1])[0]
    if ref.endswith(".end"):
        return skel.index(ref.removesuffix(".end"))
    if ref not in skel.names:
        return None
    joint = skel.index(ref)
    # A head-top joint (``HeadTop_End``) is the tip, not the head: its parent is.
    return int(skel.parents[joint]) if not skel.has_children[joint] else joint


def _chains(skel: Skeleton, found: Landmarks) -> dict[str, list[int]]:
    """Named anchor-to-anchor paths whose inner joints are paired by position."""
    marks = found.joints()
    root = _body_root(skel, marks)
    chains: dict[str, list[int]] = {}
    if root is not None:
        chains["spine"] = _path_down(skel, root, marks["neck"])
        head = _head_end(skel, found)
        if head is not None:
            path = _path_down(skel, marks["neck"], head)
            if path is not None:
                chains["head"] = path
        for side in _SIDES:
            shoulder = marks.get(f"{side}_shoulder")
            if shoulder is not None:
                branch = _common_ancestor(skel, [shoulder, marks["neck"]])
                chains[f"{side}_clavicle"] = _path_down(skel, branch, shoulder)
    for side in _SIDES:
        for a, b in _LIMB_SEGMENTS:
            ja, jb = marks.get(f"{side}_{a}"), marks.get(f"{side}_{b}")
            if ja is not None and jb is not None:
                path = _path_down(skel, ja, jb)
                if path is not None:
                    chains[f"{side}_{a}_{b}"] = path
    return chains


def find_bone_map(source: "Skeleton | Motion", target: "Skeleton | Motion") -> BoneMap:
    """Pair the joints of two humanoid rigs (see the module notes for the order of rules).

    Parameters
    ----------
    source, target : Skeleton or Motion
        The rigs; a Motion's first frame is the reference pose where the
        landmarks fall back on the skeleton's shape.

    Returns
    -------
    BoneMap
        The pairs, how each was found and the joints left unpaired on either side.
    """
    src_skel, tgt_skel = _skeleton_of(source), _skeleton_of(target)
    src_found, tgt_found = find_landmarks(source), find_landmarks(target)
    src_marks, tgt_marks = src_found.joints(), tgt_found.joints()
    m = _Matcher(src_skel, tgt_skel)
    _landmark_pairs(m, src_marks, tgt_marks)
    src_root, tgt_root = _body_root(src_skel, src_marks), _body_root(tgt_skel, tgt_marks)
    if src_root is not None and tgt_root is not None:
        m.add(src_root, tgt_root, "root")
    src_chains, tgt_chains = _chains(src_skel, src_found), _chains(tgt_skel, tgt_found)
    for name in sorted(src_chains.keys() & tgt_chains.keys()):
        s_path, t_path = src_chains[name], tgt_chains[name]
        s_inner, t_inner = s_path[1:-1], t_path[1:-1]
        if name == "head":  # the head's own joint ends the chain and is paired too
            s_inner, t_inner = s_path[1:], t_path[1:]
        if not s_inner or not t_inner:
            continue
        s_frac = _chain_fractions(src_skel, s_path)[1:1 + len(s_inner)]
        t_frac = _chain_fractions(tgt_skel, t_path)[1:1 + len(t_inner)]
        for i, k in _pair_chain(s_frac, t_frac):
            m.add(s_inner[i], t_inner[k], "chain")
    _digit_pairs(m, src_marks, tgt_marks)
    _name_pairs(m)
    pairs = {src_skel.names[s]: tgt_skel.names[t] for s, t in sorted(m.pairs.items())}
    how = {src_skel.names[s]: h for s, h in m.how.items()}
    lost = [name for name in LANDMARK_NAMES if name not in _TIPS and not (
        name in src_marks and name in tgt_marks and m.pairs.get(src_marks[name]) == tgt_marks[name])]
    return BoneMap(
        pairs=pairs, how=how,
        unmapped_source=tuple(n for j, n in enumerate(src_skel.names) if j not in m.pairs),
        unmapped_target=tuple(n for j, n in enumerate(tgt_skel.names) if j not in m.taken),
        unmapped_landmarks=tuple(lost))


def _digit_pairs(m: _Matcher, src_marks, tgt_marks) -> None:
    keys = []
    for skel, marks in ((m.source, src_marks), (m.target, tgt_marks)):
        per_side = {}
        for side in _SIDES:
            per_side[side] = (marks.get(f"{side}_wrist"), marks.get(f"{side}_ankle"))
        table = {}
        for j in range(skel.n_joints):
            side, _ = side_and_part(skel.names[j])
            if side is None:
                continue
            key = _digit_key(skel, j, *per_side[side])
            if key is not None:
                table.setdefault(key, j)
        keys.append(table)
    for key in sorted(keys[0].keys() & keys[1].keys()):
        m.add(keys[0][key], keys[1][key], "digit")


def _name_pairs(m: _Matcher) -> None:
    target = {}
    for j, name in enumerate(m.target.names):
        target.setdefault(side_and_part(name), j)
    for j, name in enumerate(m.source.names):
        key = side_and_part(name)
        if key[1] and key in target:
            m.add(j, target[key], "name")


def bone_map(source: "Skeleton | Motion", target: "Skeleton | Motion") -> dict[str, str]:
    """``{source joint: target joint}`` for two humanoid rigs (:func:`find_bone_map`'s pairs)."""
    return find_bone_map(source, target).pairs


# ----------------------------------------------------------------------------- presets

def save_bone_map(mapping: "Mapping[str, str] | BoneMap", path: str | os.PathLike, *,
                  source: Skeleton | None = None, target: Skeleton | None = None) -> None:
    """Write a bone map as a JSON preset (atomically).

    With ``source``/``target`` the names are checked against the skeletons
    first, and their root names are recorded for the reader's information.
    """
    pairs = _checked_pairs(mapping, source, target, str(path))
    document = {"format": BONE_MAP_FORMAT, "version": _PRESET_VERSION, "pairs": pairs}
    if source is not None:
        document["source_root"] = source.names[0]
    if target is not None:
        document["target_root"] = target.names[0]
    with atomic_write(path, "w") as f:
        json.dump(document, f, indent=1, ensure_ascii=False)
        f.write("\n")


def load_bone_map(path: str | os.PathLike, *, source: Skeleton | None = None,
                  target: Skeleton | None = None) -> dict[str, str]:
    """Read a JSON bone-map preset; with ``source``/``target``, check its names against them."""
    path = os.fspath(path)
    document = read_json(path, "the bone map")
    if not isinstance(document, dict) or document.get("format") != BONE_MAP_FORMAT:
        raise MotionTensorError(f"{path}: not a bone map (expected a JSON object with "
                                f"\"format\": \"{BONE_MAP_FORMAT}\")")
    if not isinstance(document.get("version"), int) or document["version"] > _PRESET_VERSION:
        raise MotionTensorError(f"{path}: bone map version {document.get('version')!r} is not "
                                f"one this version reads (up to {_PRESET_VERSION})")
    return _checked_pairs(document.get("pairs"), source, target, path)


def _checked_pairs(mapping, source: Skeleton | None, target: Skeleton | None,
                   where: str) -> dict[str, str]:
    if isinstance(mapping, BoneMap):
        mapping = mapping.pairs
    if not isinstance(mapping, Mapping) or not all(
            isinstance(k, str) and isinstance(v, str) for k, v in mapping.items()):
        raise MotionTensorError(f"{where}: a bone map is a {{source joint: target joint}} "
                                f"mapping of names, got {mapping!r:.200}")
    pairs = dict(mapping)
    seen: set[str] = set()
    doubled = sorted({t for t in pairs.values() if t in seen or seen.add(t)})
    if doubled:
        raise MotionTensorError(f"{where}: target joints given more than one source joint: "
                                f"{', '.join(doubled)}")
    for skel, names, role in ((source, pairs.keys(), "source"), (target, pairs.values(), "target")):
        if skel is not None:
            missing = sorted(set(names) - set(skel.names))
            if missing:
                raise MotionTensorError(
                    f"{where}: the bone map names {role} joints the {role} skeleton "
                    f"({skel.n_joints} joints, root {skel.names[0]!r}) lacks: "
                    f"{', '.join(missing[:10])}" + (" ..." if len(missing) > 10 else ""))
    return pairs


# --------------------------------------------------------------------------- retargeting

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


def _up_conversion(source_up: str, target_up: str) -> np.ndarray:
    """The rotation taking source world coordinates to target world coordinates."""
    if source_up == target_up:
        return IDENTITY.copy()
    half = np.sqrt(0.5)
    # +90 degrees about x takes y-up to z-up (y -> z, z -> -y); its inverse the other way.
    return np.array([half, half if target_up == "z" else -half, 0.0, 0.0])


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
    up = _up_conversion(source.up_axis, target.up_axis)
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
        from .physics.contacts import find_floor, fix_foot_skate, foot_contacts
        floor = find_floor(motion)
        moved = retarget(motion, target, pairs, source_pose=source_pose, target_pose=target_pose)
        return fix_foot_skate(moved, foot_contacts(motion, floor),
                              floor=floor_on_target(floor, motion, moved))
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


def floor_on_target(floor, motion: Motion, result: Motion):
    """The floor ``motion`` stands on (a :class:`~motion_tensor.physics.contacts.Floor`, e.g.
    :func:`~motion_tensor.physics.contacts.find_floor`'s) where :func:`retarget` carries it onto
    ``result``, the motion retargeted: scaled by the leg-length ratio, turned to the target's up
    axis.  ``retarget(..., fix_feet=True)`` plants the target's feet on it."""
    return floor.moved(result.metadata["leg_length_ratio"],
                       _up_conversion(motion.skeleton.up_axis, result.skeleton.up_axis))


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
