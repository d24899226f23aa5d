"""Landmarks of a humanoid skeleton, on any rig: hips, knees, ankles, toes, shoulders,
elbows, wrists, hand ends, the neck and the top of the head.

A landmark is a :class:`BodyPoint`, an affine combination of joint origins and
end sites (usually one joint's origin; a head top may be an end site or a
point continued along the neck).  :func:`find_landmarks` recognises them in
this order:

1. ASF skeletons (HDM05 and CMU bone names; each ASF bone is a joint at the
   bone's start): hip = femur, knee = tibia, ankle = foot, toe = toes,
   shoulder = humerus, elbow = radius, wrist = hand, hand end = fingers,
   neck = lowerneck, head top = the head's end site.
2. Other humanoids by joint names: the side (``Left``, ``L``, ``_l``, ...) and
   the body part (``UpLeg``/``Thigh``, ``Leg``/``Calf``/``Knee``, ...) are read
   from the name's words (:func:`side_and_part`), so Mixamo
   (``mixamorig:LeftUpLeg``), CMU BVH (``LeftUpLeg``), 3ds Max Biped
   (``Bip01 L Thigh``), Unreal (``thigh_l``) and Character Creator / iClone
   (``CC_Base_L_Thigh``) rigs map without a table per rig.
3. What the names leave open is guessed from the topology: two mirror-image
   chains hanging from the pelvis are the legs, two mirror-image chains
   branching from the upper trunk are the arms, the chain between them is the
   neck and head; joints along a chain are chosen by their distance along it.
   Tips (head top, toes, hand ends) come from end sites, end-named children or
   the children's mean.
4. A user override fixes any landmark.

Examples
--------
>>> from motion_tensor.skeleton import Skeleton
>>> side_and_part("mixamorig:LeftUpLeg"), side_and_part("thigh_r"), side_and_part("lfemur")
(('left', 'upleg'), ('right', 'thigh'), ('left', 'femur'))
>>> side_and_part("Spine1")
(None, 'spine1')
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..errors import MotionTensorError
from ..skeleton import Motion, Skeleton

__all__ = ["BodyPoint", "Landmarks", "LANDMARK_NAMES", "BODY_SIDES", "END_SITE_SUFFIX", "find_landmarks",
           "side_and_part", "combine", "end_site_ref"]

#: What a reference to a joint's end site appends to the joint's name.
END_SITE_SUFFIX = ".end"

#: The sides a two-sided landmark's name begins with (``left_knee``, ``right_toe``).
BODY_SIDES = ("left", "right")

#: Every landmark :func:`find_landmarks` looks for.
LANDMARK_NAMES = ("neck", "head_top") + tuple(
    f"{side}_{landmark}" for side in BODY_SIDES
    for landmark in ("hip", "knee", "ankle", "toe", "shoulder", "elbow", "wrist", "hand_end"))

_ASF_LANDMARKS = {
    "neck": "lowerneck", "head_top": "head.end",
    "left_hip": "lfemur", "left_knee": "ltibia", "left_ankle": "lfoot", "left_toe": "ltoes",
    "right_hip": "rfemur", "right_knee": "rtibia", "right_ankle": "rfoot", "right_toe": "rtoes",
    "left_shoulder": "lhumerus", "left_elbow": "lradius", "left_wrist": "lhand",
    "left_hand_end": "lfingers",
    "right_shoulder": "rhumerus", "right_elbow": "rradius", "right_wrist": "rhand",
    "right_hand_end": "rfingers",
}


@dataclass(frozen=True)
class BodyPoint:
    """A point on the body: an affine combination of joint origins and end sites.

    Parameters
    ----------
    terms : tuple of (str, float)
        ``(reference, weight)`` pairs; a reference is a joint name, or a joint
        name followed by ``".end"`` for that joint's end site.  Weights sum
        to 1, so the point moves rigidly with the body.

    Examples
    --------
    >>> BodyPoint.parse({"lfemur": 0.5, "rfemur": 0.5})
    BodyPoint(terms=(('lfemur', 0.5), ('rfemur', 0.5)))
    >>> BodyPoint.parse("head.end")
    BodyPoint(terms=(('head.end', 1.0),))
    """

    terms: tuple[tuple[str, float], ...]

    @classmethod
    def parse(cls, spec: "str | Mapping[str, float] | BodyPoint") -> "BodyPoint":
        """A point from a reference string, a ``{reference: weight}`` mapping, or a point."""
        if isinstance(spec, BodyPoint):
            return spec
        if isinstance(spec, str):
            return cls(((spec, 1.0),))
        if isinstance(spec, Mapping) and spec:
            terms = tuple((str(k), float(v)) for k, v in spec.items())
            total = sum(w for _, w in terms)
            if not np.isclose(total, 1.0):
                raise MotionTensorError(
                    f"body point {dict(spec)!r}: weights must sum to 1, got {total:g}")
            return cls(terms)
        raise MotionTensorError(
            f"body point must be a joint name or a {{joint: weight}} mapping, got {spec!r}")

    def to_json(self) -> "str | dict[str, float]":
        """The JSON form :meth:`parse` reads back."""
        if len(self.terms) == 1:
            return self.terms[0][0]
        return dict(self.terms)


def end_site_ref(joint_name: str) -> str:
    """The reference to a joint's end site, ``"<joint>.end"``."""
    return joint_name + END_SITE_SUFFIX


def combine(points: list[tuple[BodyPoint, float]]) -> BodyPoint:
    """The point ``sum(scale * point)`` of scaled points, its terms merged per reference."""
    weights: dict[str, float] = {}
    for point, scale in points:
        for ref, w in point.terms:
            weights[ref] = weights.get(ref, 0.0) + scale * w
    return BodyPoint(tuple(weights.items()))


# --------------------------------------------------------------------------- names

_WORDS = re.compile(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+|\d+")
_SIDE_WORDS = {"l": "left", "left": "left", "r": "right", "right": "right"}
# Leading words of rig prefixes (CC_Base_, Bip01, ValveBiped.Bip01_, DEF-, ...).
_PREFIX_WORDS = {"cc", "base", "bip", "valve", "biped", "def", "org", "mch", "rig", "jnt",
                 "sk", "mixamorig", "b"}

# Body-part words per limb landmark, in order of preference: a rig with both
# ``LeftShoulder`` and ``LeftArm`` (Mixamo) has its shoulder joint at ``Arm``; one with
# ``LeftCollar`` and ``LeftShoulder`` (some BVH exporters) at ``Shoulder``.
_LIMB_WORDS = {
    "hip": ("upleg", "thigh", "upperleg", "femur", "hip"),
    "knee": ("leg", "lowleg", "lowerleg", "calf", "shin", "knee", "tibia", "shank"),
    "ankle": ("foot", "ankle"),
    "toe": ("toebase", "toes", "toe", "ball", "toe0", "toe01"),
    "shoulder": ("upperarm", "uparm", "arm", "humerus", "shoulder"),
    "elbow": ("forearm", "lowarm", "lowerarm", "elbow", "radius"),
    "wrist": ("hand", "wrist"),
    "hand_end": ("handmiddle1", "middle1", "mid1", "middle01", "finger2", "finger21",
                 "fingerbase", "fingers", "handend", "middle"),
}
_LIMB_CHAIN = {"leg": ("hip", "knee", "ankle", "toe"),
               "arm": ("shoulder", "elbow", "wrist", "hand_end")}
_ASF_SINGLE_WORDS = {w for words in _LIMB_WORDS.values() for w in words}


# ASF style names glue a one-letter side to one lower-case word (``lfemur``, ``rclavicle``,
# ``lhipjoint``): a body-part word above, or a word starting with one of these.
_GLUED_PART_PREFIXES = ("hip", "femur", "thigh", "upleg", "leg", "knee", "tibia", "shin", "foot",
                        "ankle", "toe", "shoulder", "clavicle", "collar", "humerus", "arm", "elbow",
                        "radius", "wrist", "hand")


def side_and_part(name: str) -> tuple[str | None, str]:
    """``(side, body-part word)`` of a joint name, e.g. ``("left", "upleg")``.

    The side is ``"left"``, ``"right"`` or None when the name does not say;
    the body-part word is the name's other words, lower case, run together
    (rig prefixes such as ``mixamorig:``, ``CC_Base_`` or ``Bip01`` dropped).
    """
    words = [w.lower() for w in _WORDS.findall(name.rsplit(":", 1)[-1])]
    sides = [i for i, w in enumerate(words) if w in _SIDE_WORDS]
    if sides:
        i = sides[0]
        rest = words[i + 1:] if i + 1 < len(words) else words[:i]
        return _SIDE_WORDS[words[i]], "".join(rest)
    while words and (words[0] in _PREFIX_WORDS or words[0].isdigit()):
        words.pop(0)
    core = "".join(words)
    if core[:1] in ("l", "r") and (core[1:] in _ASF_SINGLE_WORDS
                                   or core[1:].startswith(_GLUED_PART_PREFIXES)):
        return _SIDE_WORDS[core[0]], core[1:]
    return None, core


class _Tree:
    """Tree queries on a skeleton, with a reference pose for geometry."""

    def __init__(self, skeleton: Skeleton, reference: np.ndarray):
        self.skeleton = skeleton
        self.parents = skeleton.parents
        self.positions = reference
        self.children = [[] for _ in skeleton.names]
        for j, p in enumerate(self.parents[1:], start=1):
            self.children[p].append(j)
        self.bone_lengths = np.linalg.norm(skeleton.offsets, axis=1)
        self.bone_lengths[0] = 0.0
        self.pose_used = False  # whether the reference pose decided a landmark (left from right)

    def is_ancestor(self, a: int, b: int) -> bool:
        """Whether ``a`` is a proper ancestor of ``b``."""
        b = self.parents[b]
        while b >= 0:
            if b == a:
                return True
            b = self.parents[b]
        return False

    def subtree(self, j: int) -> list[int]:
        out, stack = [], [j]
        while stack:
            k = stack.pop()
            out.append(k)
            stack.extend(self.children[k])
        return out

    def reach(self, j: int) -> tuple[float, list[int]]:
        """Longest path length below ``j`` (bone lengths plus end sites) and that path."""
        best, path = self._end_length(j), [j]
        for c in self.children[j]:
            length, sub = self.reach(c)
            if self.bone_lengths[c] + length > best:
                best, path = self.bone_lengths[c] + length, [j] + sub
        return best, path

    def _end_length(self, j: int) -> float:
        site = self.skeleton.end_sites.get(j)
        return 0.0 if site is None else float(np.linalg.norm(site))


def _by_names(tree: _Tree) -> dict[str, str]:
    """Landmarks found from joint names: ``{landmark: reference}``."""
    skel = tree.skeleton
    parts = [side_and_part(n) for n in skel.names]
    found: dict[str, str] = {}
    for side in BODY_SIDES:
        for limb, chain in _LIMB_CHAIN.items():
            previous = None
            for landmark in chain:
                joint = _first_named(parts, side, _LIMB_WORDS[landmark],
                                     lambda j: previous is None or tree.is_ancestor(previous, j))
                if joint is None:
                    break
                found[f"{side}_{landmark}"] = skel.names[joint]
                previous = joint
    necks = [j for j, (side, core) in enumerate(parts) if side is None and "neck" in core]
    heads = [j for j, (side, core) in enumerate(parts) if side is None and core == "head"]
    if necks:
        found["neck"] = skel.names[min(necks, key=lambda j: len(_ancestors(tree, j)))]
    if heads:
        head = min(heads, key=lambda j: len(_ancestors(tree, j)))
        found["head_joint"] = skel.names[head]
        # Without a neck joint the head joint sits at the top of the trunk, the neck's base.
        found.setdefault("neck", skel.names[head])
    return found


def _ancestors(tree: _Tree, j: int) -> list[int]:
    out = []
    j = tree.parents[j]
    while j >= 0:
        out.append(j)
        j = tree.parents[j]
    return out


def _first_named(parts, side, words, accept) -> int | None:
    for word in words:
        for j, (s, core) in enumerate(parts):
            if s == side and core == word and accept(j):
                return j
    return None


# ------------------------------------------------------------------------ topology

# Landmark positions along a limb chain, as fractions of its length from the chain's
# first joint to its farthest tip (adult proportions, Drillis & Contini 1966, with
# room for a pelvis or clavicle bone at the chain's start).
_CHAIN_FRACTIONS = {"leg": (0.08, 0.43, 0.80, 0.93), "arm": (0.20, 0.52, 0.78, 0.91)}


def _mirror_pairs(tree: _Tree) -> list[tuple[int, int, int]]:
    """``(branch joint, child a, child b)`` where two children carry mirror-image limbs."""
    pairs = []
    for j, kids in enumerate(tree.children):
        stats = [(len(tree.subtree(c)), tree.bone_lengths[c] + tree.reach(c)[0], c) for c in kids]
        for i, (na, la, a) in enumerate(stats):
            for nb, lb, b in stats[i + 1:]:
                if na == nb and na >= 3 and np.isclose(la, lb, rtol=0.1) and la > 0:
                    pairs.append((j, a, b))
    return pairs


def _by_topology(tree: _Tree, up: int, named: Mapping[str, str]) -> dict[str, str]:
    """Landmarks guessed from the tree shape: legs hang from the pelvis, arms branch
    from the upper trunk, the neck and head run between the arms."""
    # The two longest mirror-image pairs that do not contain each other are the limbs
    # (fingers, toes and a face rig's features form shorter pairs, however many bones
    # they have); the one branching nearer the root is the legs.
    pairs = sorted(_mirror_pairs(tree), key=lambda p: (-(tree.bone_lengths[p[1]] + tree.reach(p[1])[0]),
                                                       -len(tree.subtree(p[1]))))
    limbs = []
    for pair in pairs:
        inside = any(pair[0] in tree.subtree(c) for other in limbs for c in other[1:])
        if not inside:
            limbs.append(pair)
        if len(limbs) == 2:
            break
    found: dict[str, str] = {}
    names = tree.skeleton.names
    arms = None
    if len(limbs) == 2:
        depth = {p[0]: len(_ancestors(tree, p[0])) for p in limbs}
        legs, arms = sorted(limbs, key=lambda p: depth[p[0]])
        for limb, pair in (("leg", legs), ("arm", arms)):
            sides = _assign_sides(tree, pair[1], pair[2], legs, up)
            for side, first in zip(BODY_SIDES, sides):
                for landmark, ref in zip(_LIMB_CHAIN[limb], _chain_landmarks(tree, first, limb)):
                    found[f"{side}_{landmark}"] = ref
    # Shoulders found by name say where the arms branch off better than the shape does.
    arms = _branch(tree, named.get("left_shoulder"), named.get("right_shoulder")) or arms
    if arms is not None:
        middle = [c for c in tree.children[arms[0]] if c not in arms[1:]]
        if middle:
            found["neck"] = names[max(middle, key=lambda c: tree.reach(c)[0])]
    return found


def _branch(tree: _Tree, a: str | None, b: str | None) -> tuple[int, int, int] | None:
    """``(branch joint, child towards a, child towards b)`` where the paths to the joints
    named ``a`` and ``b`` part, or None."""
    if a is None or b is None:
        return None
    index = {n: j for j, n in enumerate(tree.skeleton.names)}
    paths = [[index[a], *_ancestors(tree, index[a])][::-1], [index[b], *_ancestors(tree, index[b])][::-1]]
    shared = 0
    while shared < min(map(len, paths)) and paths[0][shared] == paths[1][shared]:
        shared += 1
    if shared == 0 or shared == min(map(len, paths)):
        return None  # one is the other's ancestor
    return paths[0][shared - 1], paths[0][shared], paths[1][shared]


def _chain_landmarks(tree: _Tree, first: int, limb: str) -> list[str]:
    """References of the four landmarks of the limb chain starting at ``first``."""
    skel = tree.skeleton
    total, path = tree.reach(first)
    arc = np.concatenate([[0.0], np.cumsum(tree.bone_lengths[path[1:]])])
    refs, start = [], 0
    for fraction in _CHAIN_FRACTIONS[limb]:
        if start >= len(path):
            tip = path[-1]
            refs.append(end_site_ref(skel.names[tip]) if tip in skel.end_sites else skel.names[tip])
            continue
        k = start + int(np.argmin(np.abs(arc[start:] - fraction * total)))
        refs.append(skel.names[path[k]])
        start = k + 1
    return refs


def _lateral_axis(tree: _Tree, legs, up: int) -> np.ndarray:
    """The body's left direction in the reference pose: up × forward, with forward
    the direction the feet point (the leg tips lie ahead of the ankles)."""
    pos = tree.positions
    tips = [tree.reach(c)[1] for c in legs[1:]]
    forward = sum(pos[p[-1]] - pos[p[max(len(p) - 3, 0)]] for p in tips)
    forward[up] = 0.0
    up_vec = np.eye(3)[up]
    if np.linalg.norm(forward) < 1e-9:
        forward = np.eye(3)[2] if up == 1 else -np.eye(3)[1]
    return np.cross(up_vec, forward / np.linalg.norm(forward))


def _assign_sides(tree: _Tree, a: int, b: int, legs, up: int) -> tuple[int, int]:
    """``(left, right)`` of two mirror-image chains: by their names, else by the reference pose."""
    for first in (a, b):
        side, _ = side_and_part(tree.skeleton.names[first])
        if side is not None:
            return (first, b if first == a else a) if side == "left" else (b if first == a else a, first)
    tree.pose_used = True
    lateral = _lateral_axis(tree, legs, up)
    pos = tree.positions
    reach_a, reach_b = pos[tree.reach(a)[1]].mean(0), pos[tree.reach(b)[1]].mean(0)
    return (a, b) if (reach_a - reach_b) @ lateral >= 0 else (b, a)


_TIP_LANDMARKS = ("head_top", "toe", "hand_end")


def _detect(tree: _Tree, up: int, notes: list[str]):
    """Landmarks ``{name: BodyPoint}`` and how each was found."""
    skel = tree.skeleton
    names = set(skel.names)
    landmarks: dict[str, BodyPoint] = {}
    sources: dict[str, str] = {}
    asf = all(ref.removesuffix(END_SITE_SUFFIX) in names for ref in _ASF_LANDMARKS.values())
    if asf and skel.index("head") in skel.end_sites:
        for name, ref in _ASF_LANDMARKS.items():
            landmarks[name], sources[name] = BodyPoint.parse(ref), "asf"
        return landmarks, sources
    named = _by_names(tree)
    head_joint = named.pop("head_joint", None)
    for name, ref in named.items():
        landmarks[name], sources[name] = BodyPoint.parse(ref), "name"
    # Tips (head top, toes, hand ends) are often end sites, not named joints: they are
    # completed below, so only the articulations call for the topology fallback.
    wanted = ["neck"] + [f"{s}_{l}" for s in BODY_SIDES for chain in _LIMB_CHAIN.values()
                         for l in chain if l not in _TIP_LANDMARKS]
    if any(w not in landmarks for w in wanted):
        guessed = _by_topology(tree, up, named)
        for name in wanted:
            if name not in landmarks and name in guessed:
                landmarks[name], sources[name] = BodyPoint.parse(guessed[name]), "topology"
                notes.append(f"{name} guessed from the skeleton's shape: {guessed[name]}")
    _complete_tips(tree, landmarks, sources, head_joint, notes)
    return landmarks, sources


def _complete_tips(tree: _Tree, landmarks, sources, head_joint, notes) -> None:
    """Fill the distal ends that rigs often lack as joints: head top, toes, hand ends.

    Preference: the joint's end site, then a child named as an end (``HeadTop_End``,
    ``HeadNub``, ``LeftHand_End``), then the mean of its children's origins (the
    knuckles of a hand without a named middle finger).  A hand or foot with none of
    these stays unmapped (its mass goes to the forearm or shank); the head, which
    is essential, is then continued along the neck.
    """
    skel = tree.skeleton
    index = {n: j for j, n in enumerate(skel.names)}

    def tip_of(joint: int) -> tuple[BodyPoint | None, str]:
        if joint in skel.end_sites and np.linalg.norm(skel.end_sites[joint]) > 0:
            return BodyPoint.parse(end_site_ref(skel.names[joint])), "end site"
        children = [c for c in tree.children[joint] if tree.bone_lengths[c] > 0]
        for child in children:
            _, core = side_and_part(skel.names[child])
            if any(w in core for w in ("end", "top", "nub")):
                return BodyPoint.parse(skel.names[child]), "name"
        if children:
            return BodyPoint(tuple((skel.names[c], 1.0 / len(children)) for c in children)), \
                "children"
        return None, ""

    if "head_top" not in landmarks and "neck" in landmarks:
        neck = index[landmarks["neck"].terms[0][0]]
        head = index[head_joint] if head_joint is not None else neck
        point, how = tip_of(head)
        if head == neck and how != "end site":
            # No head joint by name: the far end of the longest chain above the neck.
            tip = tree.reach(neck)[1][-1]
            if tip in skel.end_sites or tip != neck:
                point = BodyPoint.parse(end_site_ref(skel.names[tip]) if tip in skel.end_sites
                                        else skel.names[tip])
                how = "topology"
        if how in ("", "children"):
            # Head and neck together are about three times the neck alone (de Leva's CERV
            # to VERT against CERV to the skull base): continue the neck twice its length.
            base = neck if head != neck else max(int(tree.parents[neck]), 0)
            factor = 2.0 if head != neck else 1.0
            point = BodyPoint(((skel.names[head], 1.0 + factor), (skel.names[base], -factor)))
            how = "extrapolated"
            notes.append("head_top extrapolated along the neck (no end site or head-top joint)")
        landmarks["head_top"], sources["head_top"] = point, how
    for side in BODY_SIDES:
        for last, before in (("toe", "ankle"), ("hand_end", "wrist")):
            key, base = f"{side}_{last}", landmarks.get(f"{side}_{before}")
            if key in landmarks or base is None:
                continue
            point, how = tip_of(index[base.terms[0][0]])
            if point is not None:
                landmarks[key], sources[key] = point, how


# -------------------------------------------------------------------------- public

@dataclass(frozen=True, eq=False)
class Landmarks:
    """The landmarks found on one skeleton and how.

    Attributes
    ----------
    skeleton : Skeleton
    points : dict of str to BodyPoint
        Per landmark of :data:`LANDMARK_NAMES` that was found, its point.
    sources : dict of str to str
        Per landmark, how it was found: ``"asf"``, ``"name"``, ``"topology"``,
        ``"end site"``, ``"children"``, ``"extrapolated"`` or ``"override"``.
    notes : tuple of str
        Human-readable remarks on guesses.
    pose_dependent : bool
        Whether the reference pose decided a landmark (which of two unnamed
        mirror-image limbs is the left one); otherwise the landmarks are the
        same in every pose of the skeleton.
    """

    skeleton: Skeleton
    points: dict[str, BodyPoint]
    sources: dict[str, str]
    notes: tuple[str, ...] = ()
    pose_dependent: bool = False

    def joints(self) -> dict[str, int]:
        """Per landmark that is one joint's origin, that joint's index in the skeleton."""
        index = {name: j for j, name in enumerate(self.skeleton.names)}
        return {name: index[point.terms[0][0]] for name, point in self.points.items()
                if len(point.terms) == 1 and point.terms[0][0] in index}


def find_landmarks(skeleton: "Skeleton | Motion",
                   override: "Mapping[str, str | Mapping[str, float] | BodyPoint] | None" = None
                   ) -> Landmarks:
    """Recognise the landmarks of a humanoid skeleton from its names and its shape.

    Parameters
    ----------
    skeleton : Skeleton or Motion
        The skeleton.  Given a Motion, its first frame is the reference pose
        for the topology fallback (telling left from right); otherwise the
        rest pose.
    override : dict, optional
        ``{landmark: point}`` fixing landmarks the recognition gets wrong;
        landmarks as in :data:`LANDMARK_NAMES`, points as
        :meth:`BodyPoint.parse` reads them (``"LeftKnee"``, ``"Head.end"``,
        ``{"HipL": 0.5, "HipR": 0.5}``).

    Returns
    -------
    Landmarks
        What was found (landmarks that could not be found are absent), how,
        and notes on guesses.

    Examples
    --------
    >>> skel = Skeleton(["Hips", "LeftUpLeg", "LeftLeg", "RightUpLeg", "RightLeg"],
    ...                 [-1, 0, 1, 0, 3], [[0, 1, 0], [.1, 0, 0], [0, -.4, 0], [-.1, 0, 0],
    ...                                    [0, -.4, 0]])
    >>> found = find_landmarks(skel)
    >>> found.joints()["left_knee"], found.sources["right_hip"]
    (2, 'name')
    """
    motion = skeleton if isinstance(skeleton, Motion) else None
    skel = motion.skeleton if motion is not None else skeleton
    reference = (motion[:1].positions()[0] if motion is not None and motion.n_frames
                 else skel.rest_positions())
    notes: list[str] = []
    tree = _Tree(skel, reference)
    points, sources = _detect(tree, "xyz".index(skel.up_axis), notes)
    if override is not None and not isinstance(override, Mapping):
        raise MotionTensorError(f"landmark override must be a dict {{landmark: point}}, got "
                                f"{override!r:.200}")
    for name, spec in (override or {}).items():
        if name not in LANDMARK_NAMES:
            raise MotionTensorError(f"landmark override: unknown landmark {name!r}; landmarks "
                                    f"are {', '.join(LANDMARK_NAMES)}")
        points[name], sources[name] = BodyPoint.parse(spec), "override"
    return Landmarks(skel, points, sources, tuple(notes), tree.pose_used)
