"""Bone maps: which target joint animates like which source joint (:func:`find_bone_map`), and
their JSON presets (:func:`save_bone_map`, :func:`load_bone_map`); the package notes give the rules."""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from ..errors import MotionTensorError
from ..files import atomic_write, read_json
from ..physics.landmarks import LANDMARK_NAMES, Landmarks, find_landmarks, side_and_part
from ..skeleton import Motion, Skeleton

__all__ = ["BoneMap", "find_bone_map", "bone_map", "save_bone_map", "load_bone_map", "BONE_MAP_FORMAT"]

#: The ``format`` field of a bone-map preset file.
BONE_MAP_FORMAT = "motion_tensor.bone_map"
_PRESET_VERSION = 1

_SIDES = ("left", "right")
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
