"""Anthropometric segment model: de Leva's mass fractions mapped onto a skeleton.

A body is cut into 14 rigid segments (head and neck, trunk, and per side
upper arm, forearm, hand, thigh, shank, foot).  Each segment runs from a
*proximal* point (its rotation point) to a *distal* point; its centre of mass
(COM) lies at a fixed fraction of that line and it carries a fixed fraction of
the body mass.  The fractions are de Leva's adjustment of the Zatsiorsky–
Seluyanov data, for men and for women.

Points are :class:`~.landmarks.BodyPoint` s: affine combinations of joint
origins and end sites, so that e.g. the trunk's lower end, the mid-point of
the two hip joint centres, is ``{"lfemur": 0.5, "rfemur": 0.5}``.  All segment
COMs of a motion are then one matrix product of its joint and end-site
positions with a ``(segments, points)`` weight matrix
(:meth:`SegmentMap.com_weights`).

:func:`segment_map` puts the segments between the landmarks that
:func:`~.landmarks.find_landmarks` recognises (from ASF bone names, other
rigs' joint names or the skeleton's shape).  On ASF skeletons (each ASF bone
is a joint at the bone's start): thigh = femur, shank = tibia, foot = foot
start → toes start, upper arm = humerus, forearm = radius start → wrist end,
hand = hand, head and neck = lowerneck start → head end, trunk = thorax end →
mid-point of the two femur starts.  Hip joints, toes, fingers, thumbs and
clavicles carry no mass of their own.  A user override (a dict, or the path
of a JSON file holding one) fixes landmarks or whole segments.

References
----------
.. [1] P. de Leva, "Adjustments to Zatsiorsky-Seluyanov's segment inertia
   parameters", Journal of Biomechanics 29(9), 1223–1230, 1996.
   doi:10.1016/0021-9290(95)00178-6
.. [2] V. M. Zatsiorsky, V. N. Seluyanov, L. G. Chugunova, "Methods of
   determining mass-inertial characteristics of human body segments", in
   Contemporary Problems of Biomechanics, CRC Press, 272–291, 1990.

Examples
--------
>>> import motion_tensor as mt
>>> smap = segment_map(mt.read_asf("HDM_bd.asf"))                     # doctest: +SKIP
>>> smap.names[:3], smap["trunk"].proximal                            # doctest: +SKIP
(['head', 'trunk', 'left_upper_arm'], BodyPoint(terms=(('lfemur', 0.5), ('rfemur', 0.5))))
>>> float(smap.mass_fractions.sum())                                  # doctest: +SKIP
1.0
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from typing import Any, Mapping

import numpy as np

from ..errors import MotionTensorError
from ..files import read_json
from ..skeleton import Motion, Skeleton
from .landmarks import END_SITE_SUFFIX, BodyPoint, combine, end_site_ref, find_landmarks

__all__ = ["DE_LEVA_1996", "BodyPoint", "Segment", "SegmentMap", "segment_map"]

#: de Leva (1996), Table 4: segment mass (% of body mass) and longitudinal COM
#: position (% of segment length from the *origin* endpoint), per sex.
#: Endpoints: head VERT→CERV (vertex to 7th cervical vertebra, neck included),
#: trunk CERV→MIDH (mid-point of the hip joint centres), upper arm SJC→EJC,
#: forearm EJC→WJC, hand WJC→MET3 (3rd metacarpale), thigh HJC→KJC,
#: shank KJC→LMAL (lateral malleolus), foot HEEL→TTIP (tip of longest toe).
#: Keys: part → (origin, endpoint, {sex: (mass %, COM % from origin)}).
DE_LEVA_1996: dict[str, tuple[str, str, dict[str, tuple[float, float]]]] = {
    "head":      ("VERT", "CERV", {"male": (6.94, 50.02), "female": (6.68, 48.41)}),
    "trunk":     ("CERV", "MIDH", {"male": (43.46, 44.86), "female": (42.57, 41.51)}),
    "upper_arm": ("SJC", "EJC", {"male": (2.71, 57.72), "female": (2.55, 57.54)}),
    "forearm":   ("EJC", "WJC", {"male": (1.62, 45.74), "female": (1.38, 45.59)}),
    "hand":      ("WJC", "MET3", {"male": (0.61, 79.00), "female": (0.56, 74.74)}),
    "thigh":     ("HJC", "KJC", {"male": (14.16, 40.95), "female": (14.78, 36.12)}),
    "shank":     ("KJC", "LMAL", {"male": (4.33, 44.59), "female": (4.81, 44.16)}),
    "foot":      ("HEEL", "TTIP", {"male": (1.37, 44.15), "female": (1.29, 40.14)}),
}

# Each part runs between two landmarks, proximal (the rotation point) first.  Head and
# trunk are listed in de Leva's orientation reversed: their rotation points are the
# neck base and the hips, so their COM fraction is measured from that end.
_PART_LANDMARKS = {
    "head": ("neck", "head_top"),
    "trunk": ("mid_hip", "neck"),
    "upper_arm": ("shoulder", "elbow"),
    "forearm": ("elbow", "wrist"),
    "hand": ("wrist", "hand_end"),
    "thigh": ("hip", "knee"),
    "shank": ("knee", "ankle"),
    "foot": ("ankle", "toe"),
}
_REVERSED_PARTS = {"head", "trunk"}
_LIMB_PARTS = ("upper_arm", "forearm", "hand", "thigh", "shank", "foot")
_SIDES = ("left", "right")

#: Segment order of every map: head, trunk, then the limbs, left before right.
SEGMENT_NAMES = ("head", "trunk") + tuple(f"{side}_{part}" for part in _LIMB_PARTS
                                          for side in _SIDES)
# Hands and feet are small; a rig without them still gives a usable COM when their
# mass goes to the neighbouring segment.  Everything else must be found.
_MERGE_INTO = {"hand": "forearm", "foot": "shank"}
ESSENTIAL_SEGMENTS = tuple(n for n in SEGMENT_NAMES if n.split("_", 1)[-1] not in _MERGE_INTO)


@dataclass(frozen=True)
class Segment:
    """One rigid body segment.

    Attributes
    ----------
    name : str
        ``"head"``, ``"trunk"`` or ``"<side>_<part>"``, e.g. ``"left_thigh"``.
    part : str
        The row of :data:`DE_LEVA_1996` it follows.
    mass_fraction : float
        Share of the whole body mass; the fractions of a map sum to 1.
    proximal, distal : BodyPoint
        Ends of the segment; the proximal end is its rotation point.
    com_fraction : float
        COM position along proximal → distal, as a fraction of the length.
    """

    name: str
    part: str
    mass_fraction: float
    proximal: BodyPoint
    distal: BodyPoint
    com_fraction: float

    @property
    def com(self) -> BodyPoint:
        """The COM as a body point, ``(1 - f) proximal + f distal``."""
        return combine([(self.proximal, 1.0 - self.com_fraction),
                         (self.distal, self.com_fraction)])


@dataclass(frozen=True, eq=False)
class SegmentMap:
    """The segments of one skeleton and how they were found.

    Attributes
    ----------
    skeleton : Skeleton
    segments : tuple of Segment
        In :data:`SEGMENT_NAMES` order, without the missing ones.
    sex : str
        ``"male"`` or ``"female"``: the de Leva table used.
    sources : dict of str to str
        Per landmark (``"left_knee"``, ``"neck"``, ...), how it was found:
        ``"asf"``, ``"name"``, ``"topology"``, ``"extrapolated"`` or ``"override"``.
    missing : tuple of str
        Segments that could not be mapped; their mass went to a neighbour.
    notes : tuple of str
        Human-readable remarks: guesses, merges, what could not be mapped.
    joint_segments : tuple of str
        Per joint, the segment whose body it lies in (``""`` for none).
    foot_points : tuple of (tuple of BodyPoint, tuple of BodyPoint)
        Left and right: the points a foot stands on (ankle, toes, toe tip when
        the skeleton has one), for ground contact.
    """

    skeleton: Skeleton
    segments: tuple[Segment, ...]
    sex: str
    sources: dict[str, str] = field(default_factory=dict)
    missing: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    joint_segments: tuple[str, ...] = ()
    foot_points: tuple[tuple[BodyPoint, ...], ...] = ((), ())

    @property
    def names(self) -> list[str]:
        return [s.name for s in self.segments]

    @property
    def mass_fractions(self) -> np.ndarray:
        """``(S,)`` mass fractions, summing to 1."""
        return np.array([s.mass_fraction for s in self.segments])

    def __getitem__(self, name: str) -> Segment:
        for segment in self.segments:
            if segment.name == name:
                return segment
        raise MotionTensorError(
            f"segment map has no segment {name!r}; it has {', '.join(self.names)}")

    def __contains__(self, name: str) -> bool:
        return any(s.name == name for s in self.segments)

    def end_site_joints(self) -> list[int]:
        """Joints whose end site the map refers to, in point-column order after the joints."""
        points = [p for s in self.segments for p in (s.proximal, s.distal)]
        points += [p for side in self.foot_points for p in side]
        refs = {ref for p in points for ref, _ in p.terms}
        return [j for j in sorted(self.skeleton.end_sites)
                if end_site_ref(self.skeleton.names[j]) in refs
                and self.skeleton.names[j] + END_SITE_SUFFIX not in self.skeleton.names]

    def point_weights(self, points: list[BodyPoint]) -> np.ndarray:
        """``(len(points), J + E)`` weights over joint origins, then the end sites of
        :meth:`end_site_joints`."""
        columns = {name: j for j, name in enumerate(self.skeleton.names)}
        for k, j in enumerate(self.end_site_joints()):
            columns.setdefault(end_site_ref(self.skeleton.names[j]), self.skeleton.n_joints + k)
        weights = np.zeros((len(points), len(columns)))
        for row, point in enumerate(points):
            for ref, w in point.terms:
                weights[row, columns[ref]] += w
        return weights

    def com_weights(self) -> np.ndarray:
        """``(S, J + E)``: segment COMs as combinations of joint origins and end sites."""
        return self.point_weights([s.com for s in self.segments])

    def summary(self) -> str:
        """A short report: segments with mass %, how landmarks were found, what is missing."""
        lines = [f"{len(self.segments)} segments (de Leva 1996, {self.sex})"]
        for s in self.segments:
            lines.append(f"  {s.name:<16} {100 * s.mass_fraction:6.2f} %  "
                         f"{_describe(s.proximal)} -> {_describe(s.distal)}")
        lines.extend(f"  note: {n}" for n in self.notes)
        return "\n".join(lines)

    def to_json(self) -> dict[str, Any]:
        """The map as an override dict (``{"segments": {...}}``) that :func:`segment_map` reads back."""
        return {"segments": {s.name: {"proximal": s.proximal.to_json(),
                                      "distal": s.distal.to_json(),
                                      "mass_fraction": s.mass_fraction,
                                      "com_fraction": s.com_fraction}
                             for s in self.segments}}


def _describe(point: BodyPoint) -> str:
    return " + ".join(ref if w == 1.0 else f"{w:g}*{ref}" for ref, w in point.terms)


# -------------------------------------------------------------------------- public

def segment_map(skeleton: "Skeleton | Motion", sex: str = "male",
                override: "Mapping[str, Any] | str | os.PathLike | None" = None) -> SegmentMap:
    """Map de Leva's body segments onto a skeleton.

    Parameters
    ----------
    skeleton : Skeleton or Motion
        The skeleton.  Given a Motion, its first frame is the reference pose for
        the topology fallback (telling left from right); otherwise the rest pose.
    sex : {"male", "female"}
        Which de Leva table to use.
    override : dict or path, optional
        Fixes for rigs the heuristics get wrong, as a dict or the path of a JSON
        file holding one:

        - ``"landmarks"``: ``{landmark: point}`` with landmarks ``neck``,
          ``head_top``, ``<side>_hip``, ``_knee``, ``_ankle``, ``_toe``,
          ``_shoulder``, ``_elbow``, ``_wrist``, ``_hand_end`` (sides ``left``,
          ``right``) and points as in :meth:`BodyPoint.parse`
          (``"LeftKnee"``, ``"Head.end"``, ``{"HipL": 0.5, "HipR": 0.5}``);
        - ``"segments"``: ``{segment: {"proximal": ..., "distal": ...,
          "mass_fraction": ..., "com_fraction": ...}}``, any subset of fields;
          mass fractions are renormalised to sum to 1.

    Returns
    -------
    SegmentMap
        The segments (names, mass fractions summing to 1, proximal and distal
        points), how each landmark was found, and notes on what could not be mapped.

    Raises
    ------
    MotionTensorError
        If essential segments (head, trunk, thighs, shanks, upper arms,
        forearms) cannot be found; the message lists them.  Missing hands and
        feet are merged into forearms and shanks and noted instead.
    """
    motion = skeleton if isinstance(skeleton, Motion) else None
    skel = motion.skeleton if motion is not None else skeleton
    if sex not in ("male", "female"):
        raise MotionTensorError(f"segment_map: sex must be 'male' or 'female', got {sex!r}")
    override = _read_override(override)
    found = find_landmarks(skeleton, override.get("landmarks"))
    landmarks, sources, notes = dict(found.points), dict(found.sources), list(found.notes)
    if "left_hip" in landmarks and "right_hip" in landmarks:
        landmarks["mid_hip"] = combine([(landmarks["left_hip"], 0.5),
                                        (landmarks["right_hip"], 0.5)])

    segments, missing = [], []
    for name in SEGMENT_NAMES:
        part = name.split("_", 1)[1] if name.startswith(_SIDES) else name
        side = name.split("_", 1)[0] + "_" if part != name else ""
        prox_name, dist_name = _PART_LANDMARKS[part]
        prox = landmarks.get(prox_name if prox_name in ("neck", "mid_hip") else side + prox_name)
        dist = landmarks.get(dist_name if dist_name in ("neck", "head_top") else side + dist_name)
        mass, com = DE_LEVA_1996[part][2][sex]
        fraction = (100.0 - com if part in _REVERSED_PARTS else com) / 100.0
        if prox is None or dist is None:
            missing.append(name)
            continue
        segments.append(Segment(name, part, mass / 100.0, prox, dist, fraction))

    segments = _apply_segment_overrides(segments, override.get("segments", {}), sex, missing)
    _check_references(skel, segments)
    essential = [n for n in missing if n in ESSENTIAL_SEGMENTS]
    if essential:
        raise MotionTensorError(
            f"segment_map: skeleton {skel.metadata.get('source', '') or skel.names[0]!r} "
            f"({skel.n_joints} joints): could not find the essential segments "
            f"{', '.join(essential)}; pass override={{'landmarks': {{...}}}} naming their joints "
            f"(found landmarks: {', '.join(sorted(landmarks)) or 'none'})")
    segments = _merge_missing(segments, missing, sex, notes)
    total = sum(s.mass_fraction for s in segments)
    segments = [replace(s, mass_fraction=s.mass_fraction / total) for s in segments]
    smap = SegmentMap(skel, tuple(segments), sex, sources, tuple(missing), tuple(notes))
    return replace(smap, joint_segments=_joint_segments(smap),
                   foot_points=tuple(_foot_points(skel, smap, side) for side in _SIDES))


def _foot_points(skel: Skeleton, smap: SegmentMap, side: str) -> tuple[BodyPoint, ...]:
    """Ankle and toes, plus the toes' tip when it is an end site: the lowest of
    these touches the ground while the foot is down (the tip last, at push-off)."""
    if f"{side}_foot" not in smap:
        return (smap[f"{side}_shank"].distal,)
    foot = smap[f"{side}_foot"]
    points = [foot.proximal, foot.distal]
    toe = foot.distal.terms[0][0]
    if len(foot.distal.terms) == 1 and toe in skel.names and skel.index(toe) in skel.end_sites:
        points.append(BodyPoint.parse(end_site_ref(toe)))
    return tuple(points)


def _read_override(override) -> dict[str, Any]:
    if override is None:
        return {}
    if isinstance(override, (str, os.PathLike)):
        override = read_json(override, "segment override")
    if not isinstance(override, Mapping) or set(override) - {"landmarks", "segments"}:
        raise MotionTensorError(
            "segment override must be a dict with keys 'landmarks' and/or 'segments', got "
            f"{override!r:.200}")
    return dict(override)


def _apply_segment_overrides(segments, overrides, sex, missing) -> list[Segment]:
    by_name = {s.name: s for s in segments}
    for name, fields in overrides.items():
        if name not in SEGMENT_NAMES:
            raise MotionTensorError(f"segment override: unknown segment {name!r}; "
                                    f"segments are {', '.join(SEGMENT_NAMES)}")
        unknown = set(fields) - {"proximal", "distal", "mass_fraction", "com_fraction"}
        if unknown:
            raise MotionTensorError(f"segment override {name!r}: unknown fields {sorted(unknown)}")
        base = by_name.get(name)
        if base is None:
            if not {"proximal", "distal"} <= set(fields):
                raise MotionTensorError(f"segment override {name!r}: the segment was not found "
                                        "on the skeleton, so give both 'proximal' and 'distal'")
            part = name.split("_", 1)[1] if name.startswith(_SIDES) else name
            mass, com = DE_LEVA_1996[part][2][sex]
            base = Segment(name, part, mass / 100.0, BodyPoint.parse(fields["proximal"]),
                           BodyPoint.parse(fields["distal"]),
                           (100.0 - com if part in _REVERSED_PARTS else com) / 100.0)
            missing.remove(name)
        changes = {k: BodyPoint.parse(v) for k, v in fields.items() if k in ("proximal", "distal")}
        changes.update({k: float(v) for k, v in fields.items() if k.endswith("fraction")})
        by_name[name] = replace(base, **changes)
    return [by_name[n] for n in SEGMENT_NAMES if n in by_name]


def _check_references(skel: Skeleton, segments) -> None:
    names = set(skel.names)
    ends = {end_site_ref(skel.names[j]) for j in skel.end_sites}
    for s in segments:
        for point in (s.proximal, s.distal):
            for ref, _ in point.terms:
                if ref not in names and ref not in ends:
                    raise MotionTensorError(
                        f"segment {s.name!r}: {ref!r} is neither a joint of the skeleton nor an "
                        f"end site ('<joint>{END_SITE_SUFFIX}' of a joint with one)")


def _merge_missing(segments, missing, sex, notes) -> list[Segment]:
    by_name = {s.name: s for s in segments}
    for name in missing:
        side, part = name.split("_", 1)
        target = f"{side}_{_MERGE_INTO[part]}"
        host = by_name[target]
        mass = DE_LEVA_1996[part][2][sex][0] / 100.0
        by_name[target] = replace(host, mass_fraction=host.mass_fraction + mass)
        notes.append(f"{name} not found: its mass is added to {target}")
    return [by_name[n] for n in SEGMENT_NAMES if n in by_name]


def _joint_segments(smap: SegmentMap) -> tuple[str, ...]:
    """Per joint, the segment it lies in: the one starting at its nearest ancestor
    that starts a segment (fingers belong to the hand, toes to the foot)."""
    skel = smap.skeleton
    starts: dict[int, str] = {0: "trunk"} if "trunk" in smap else {}
    for s in smap.segments:
        if s.name == "trunk":
            continue
        ref = s.proximal.terms[0][0]
        if ref in skel.names:
            starts[skel.index(ref)] = s.name
        if s.part in ("foot", "hand"):
            ref = s.distal.terms[0][0]
            if ref in skel.names and len(s.distal.terms) == 1:
                starts.setdefault(skel.index(ref), s.name)
    owner = [""] * skel.n_joints
    for j in range(skel.n_joints):  # parents come first
        owner[j] = starts.get(j, owner[skel.parents[j]] if j else "")
    return tuple(owner)
