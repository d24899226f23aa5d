"""Rigify's names, as its own ``utils/naming.py`` spells them: layer prefixes, sides, numbers, switches.

A generated rig names its layers by prefix (``ORG-`` the metarig's bones, ``MCH-`` mechanism,
``DEF-`` deform, ``VIS_`` display helpers) on the metarig bone's name, which may carry a side
(``.L``, ``_R``, ``-l``) and a number (``.001``, also a B-bone segment's); FK controls insert
``_fk`` before the side.  Nothing here reads Blender data beyond names.
"""

from __future__ import annotations

import re

ORG_PREFIX = "ORG-"
MCH_PREFIX = "MCH-"
DEF_PREFIX = "DEF-"
#: Prefixes of the bones that are no control (``VIS_``: display helpers).
MECHANISM_PREFIXES = (ORG_PREFIX, MCH_PREFIX, DEF_PREFIX, "VIS_")
#: Armature-data custom property Rigify stamps on the rigs it generates.
RIG_ID = "rig_id"
#: Name of the custom property switching a Rigify limb between IK (0) and FK (1), on the limb's
#: master (``thigh_parent.L``: the first ORG bone's name with ``_parent``, as limb_rigs.py makes it).
IK_FK = "IK_FK"
MASTER_SUFFIX = "_parent"
#: The limb master's switch between the IK chain's own twist (0) and its pole target control (1).
POLE_VECTOR = "pole_vector"
#: Follow switches and the values under which the part inherits its parent's rotation, as Rigify
#: drives them (spine_rigs.py: influence ``1 - x`` of a copy of the root's rotation; limb_rigs.py:
#: influence ``x``).  Between 0 and 1 the part blends two parents, which no single relation holds.
#: The pose-bone setting letting Blender's IK solver stretch a chain's bone.
IK_STRETCH = "ik_stretch"
FOLLOW_CHAIN = {"neck_follow": 1.0, "head_follow": 1.0, "FK_limb_follow": 0.0}
#: The face rig's top bone: a metarig's and a generated rig's (its ORG bone).
FACE = "face"
ORG_FACE = ORG_PREFIX + FACE

_NAME = re.compile(r"^(.*?)([._-][LRlr])?(\.\d+)?$")  # the name, its side and its number
_NUMBER = re.compile(r"\.\d+$")


def is_control(name: str) -> bool:
    """Whether a generated rig's bone called ``name`` is one an animator keys (no mechanism, no tweak)."""
    return not name.startswith(MECHANISM_PREFIXES) and "tweak" not in name


def base_name(name: str) -> str:
    """The metarig bone's name of a prefixed bone (``DEF-thigh.L`` -> ``thigh.L``)."""
    return name[len(DEF_PREFIX):] if name.startswith((ORG_PREFIX, DEF_PREFIX, MCH_PREFIX)) else name


def deform_name(name: str) -> str:
    """The DEF bone of a metarig (or ORG, DEF) bone's name."""
    return DEF_PREFIX + base_name(name)


def org_name(name: str) -> str:
    """The ORG bone of a metarig (or ORG, DEF) bone's name."""
    return ORG_PREFIX + base_name(name)


def fk_name(name: str) -> str:
    """The FK control of a metarig (or ORG, DEF) bone's name (``thigh.L`` -> ``thigh_fk.L``)."""
    stem, side, number = _NAME.match(base_name(name)).groups()
    return f"{stem}_fk{side or ''}{number or ''}"


def ik_name(name: str) -> str:
    """The IK control of a metarig (or ORG, DEF) bone's name (``foot.L`` -> ``foot_ik.L``)."""
    stem, side, number = _NAME.match(base_name(name)).groups()
    return f"{stem}_ik{side or ''}{number or ''}"


def pole_name(name: str) -> str:
    """The pole target control of a limb by its first bone (``thigh.L`` -> ``thigh_ik_target.L``)."""
    stem, side, number = _NAME.match(base_name(name)).groups()
    return f"{stem}_ik_target{side or ''}{number or ''}"


def limb_of_master(name: str) -> str:
    """The ORG bone a limb's master is named after (``thigh_parent.L`` -> ``ORG-thigh.L``), or ''."""
    stem, side, number = _NAME.match(name).groups()
    if not stem.endswith(MASTER_SUFFIX):
        return ""
    return f"{ORG_PREFIX}{stem[:-len(MASTER_SUFFIX)]}{side or ''}{number or ''}"


def unnumbered(name: str) -> str:
    """``name`` without its number (a B-bone segment ``DEF-thigh.L.001`` -> ``DEF-thigh.L``)."""
    return _NUMBER.sub("", name)


def property_path(bone: str, prop: str = IK_FK, custom: bool = True) -> str:
    """The data path of a pose bone's custom property (default its IK/FK switch), or of a setting."""
    return f'pose.bones["{bone}"]["{prop}"]' if custom else f'pose.bones["{bone}"].{prop}'
