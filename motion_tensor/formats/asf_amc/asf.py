"""Reading Acclaim ASF skeleton files (see :mod:`motion_tensor.formats.asf_amc` for the conventions)."""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...errors import MocapFormatError
from ...rotations import euler_to_quat
from ...skeleton import Skeleton
from ..units import INCH
from .text import decoded, finite_number, read_lines

__all__ = ["read_asf"]

_CHANNEL_OF_DOF = {"rx": "Xrotation", "ry": "Yrotation", "rz": "Zrotation",
                   "tx": "Xposition", "ty": "Yposition", "tz": "Zposition"}

def _floats(tokens: list[str], count: int, path: Path, line: int, what: str) -> list[float]:
    if len(tokens) != count:
        raise MocapFormatError(f"expected {count} numbers for {what}, found {len(tokens)}",
                               path, line)
    return [finite_number(t, path, line, what) for t in tokens]


def _axis_order(token: str, path: Path, line: int, what: str) -> str:
    order = token.lower()
    if len(order) != 3 or set(order) != set("xyz"):
        raise MocapFormatError(f"expected an axis order such as 'XYZ' for {what}, found {token!r}",
                               path, line)
    return order


@dataclass
class _Bone:
    name: str
    line: int
    direction: np.ndarray | None = None
    length: float | None = None
    axis: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis_order: str = "xyz"
    dofs: tuple[str, ...] = ()
    limits: list[tuple[float, float]] = field(default_factory=list)


def _limit_pairs(text: str, path: Path, line: int) -> list[tuple[float, float]]:
    pairs = re.findall(r"\(([^()]*)\)", text)
    if not pairs or re.sub(r"\([^()]*\)", "", text).strip():
        raise MocapFormatError(f"expected limits as '(min max)' pairs, found {text!r}", path, line)
    result = []
    for pair in pairs:
        bounds = pair.split()
        if len(bounds) != 2:
            raise MocapFormatError(f"expected two bounds in a limit, found {pair!r}", path, line)
        # Limits may be unbounded ('-inf', 'inf'); they are kept for reference only.
        lo, hi = (float(b) if b.lower().lstrip("+-") == "inf" else finite_number(b, path, line, "a limit")
                  for b in bounds)
        result.append((lo, hi))
    return result


def read_asf(path: str | os.PathLike) -> Skeleton:
    """Read an Acclaim skeleton file.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.asf`` file.

    Returns
    -------
    Skeleton
        Joints ``root`` and one per bone (in depth-first :hierarchy order),
        rest offsets in metres, BVH-style channels (``Xposition`` ...
        for the root's ``order``, ``Xrotation`` ... for each ``dof``), the
        ``axis`` frames as :attr:`Skeleton.axis_rotations`, end sites on
        leaf bones, up axis ``y``.  ``metadata`` records ``format``,
        ``length_unit`` (the declared ``:units length``), ``metres_per_unit``,
        ``angle_unit`` (``"deg"`` or ``"rad"``), ``mass_unit``, ``units`` (a
        readable summary), ``dof_limits`` (per bone, in file angle units)
        and ``source``.

    Raises
    ------
    MocapFormatError
        Empty or binary file, a missing ``:root``, ``:bonedata`` or
        ``:hierarchy``, a malformed or non-numeric value, an unsupported DOF,
        a bone missing from or unknown to the hierarchy, or a cycle.
    """
    path = Path(path)
    lines = read_lines(path, "ASF")
    reader = _AsfReader(path)
    for index, raw in enumerate(lines):
        text = decoded(raw).split("#", 1)[0].strip()
        if text:
            reader.line(text, index + 1)
    # Errors about what the file lacks point at its last line, where it ends.
    return reader.finish(next((i + 1 for i in range(len(lines) - 1, -1, -1) if lines[i]), 1))


class _AsfReader:
    """The state of an ASF file being read, and one handler per section (``:units`` ...).

    :meth:`line` sends each line to the handler of the section it is in
    (``:version`` and ``:name`` hold their value on the section line itself);
    sections without a handler (``:skin``, unknown ones) carry nothing we read.
    """

    def __init__(self, path: Path):
        self.path = path
        self.units = {"length": 1.0, "angle": "deg", "mass": 1.0}
        self.info: dict[str, str] = {}
        self.root_order: list[str] | None = None
        self.root_axis = "xyz"
        self.root_position = [0.0, 0.0, 0.0]
        self.root_orientation = [0.0, 0.0, 0.0]
        self.bones: dict[str, _Bone] = {}
        self.bone: _Bone | None = None        # the bone between 'begin' and 'end'
        self.last_bone_key: str | None = None  # a ':bonedata' line may continue 'limits'
        self.children: dict[str, list[str]] = {}
        self.parent_line: dict[str, int] = {}  # :hierarchy line giving each bone its parent
        self.mention_line: dict[str, int] = {}  # first :hierarchy line naming each bone
        self.in_hierarchy_block = False
        self.section: str | None = None
        self.seen: set[str] = set()
        self.handlers = {":version": self.version, ":name": self.name, ":units": self.units_line,
                         ":documentation": self.documentation, ":root": self.root,
                         ":bonedata": self.bonedata, ":hierarchy": self.hierarchy}

    def error(self, message: str, line: int) -> MocapFormatError:
        return MocapFormatError(message, self.path, line)

    def line(self, text: str, number: int) -> None:
        tokens = text.split()
        if tokens[0].startswith(":"):
            if self.bone is not None:
                raise self.error(f"bone opened on line {self.bone.line} has no 'end'", number)
            self.section = tokens[0].lower()
            self.seen.add(self.section)
            self.last_bone_key = None
            if self.section in (":version", ":name"):  # their value follows on the same line
                self.handlers[self.section](tokens[1:], " ".join(tokens[1:]), number)
            return
        handler = self.handlers.get(self.section)
        if handler is not None:
            handler(tokens, text, number)

    # -- sections ----------------------------------------------------------------------------

    def version(self, tokens: list[str], text: str, number: int) -> None:
        self.info["asf_version"] = " ".join(tokens)

    def name(self, tokens: list[str], text: str, number: int) -> None:
        self.info["asf_name"] = " ".join(tokens)

    def documentation(self, tokens: list[str], text: str, number: int) -> None:
        """Free text for people: nothing to read."""

    def units_line(self, tokens: list[str], text: str, number: int) -> None:
        if len(tokens) != 2:
            raise self.error(f"expected '<quantity> <value>' in :units, found {text!r}", number)
        key = tokens[0].lower()
        if key == "angle":
            unit = tokens[1].lower()
            if unit not in ("deg", "rad"):
                raise self.error(f"expected angle 'deg' or 'rad', found {tokens[1]!r}", number)
            self.units["angle"] = unit
        elif key in ("length", "mass"):
            value = finite_number(tokens[1], self.path, number, f"units {key}")
            if value <= 0:
                raise self.error(f"expected a positive units {key}, found {tokens[1]}", number)
            self.units[key] = value
        # Other unit declarations carry nothing we convert.

    def root(self, tokens: list[str], text: str, number: int) -> None:
        key = tokens[0].lower()
        if key == "order":
            self.root_order = [t.upper() for t in tokens[1:]]
            bad = [t for t in self.root_order if t.lower() not in _CHANNEL_OF_DOF]
            if bad or len(set(self.root_order)) != len(self.root_order):
                raise self.error(f"expected distinct channels TX TY TZ RX RY RZ in the root order, "
                                 f"found {' '.join(tokens[1:])!r}", number)
        elif key == "axis":
            if len(tokens) != 2:
                raise self.error("expected one axis order such as 'XYZ' for the root", number)
            self.root_axis = _axis_order(tokens[1], self.path, number, "the root axis")
        elif key == "position":
            self.root_position = _floats(tokens[1:], 3, self.path, number, "the root position")
        elif key == "orientation":
            self.root_orientation = _floats(tokens[1:], 3, self.path, number,
                                            "the root orientation")
        else:
            raise self.error(f"expected 'order', 'axis', 'position' or 'orientation' in :root, "
                             f"found {key!r}", number)

    def bonedata(self, tokens: list[str], text: str, number: int) -> None:
        key = tokens[0].lower()
        bone = self.bone
        if key == "begin":
            if bone is not None:
                raise self.error(f"bone opened on line {bone.line} has no 'end'", number)
            self.bone = _Bone(name="", line=number)
        elif bone is None:
            raise self.error(f"expected 'begin' to open a bone, found {key!r}", number)
        elif key == "end":
            _check_bone(bone, self.bones, self.path, number)
            self.bones[bone.name] = bone
            self.bone = None
        elif key == "name":
            if len(tokens) != 2:
                raise self.error("expected one bone name", number)
            bone.name = tokens[1]
        elif key == "direction":
            bone.direction = np.array(_floats(tokens[1:], 3, self.path, number, "a direction"))
        elif key == "length":
            bone.length = _floats(tokens[1:], 1, self.path, number, "a length")[0]
        elif key == "axis":
            if len(tokens) != 5:
                raise self.error("expected 'axis <a> <b> <c> <order>'", number)
            bone.axis = tuple(_floats(tokens[1:4], 3, self.path, number, "an axis"))
            bone.axis_order = _axis_order(tokens[4], self.path, number, "a bone axis")
        elif key == "dof":
            bone.dofs = self.dofs(tokens[1:], text, number)
        elif key == "limits":
            bone.limits = _limit_pairs(text[len(tokens[0]):], self.path, number)
        elif key.startswith("(") and self.last_bone_key == "limits":
            bone.limits += _limit_pairs(text, self.path, number)
            key = "limits"
        elif key not in ("id", "bodymass", "cofmass"):  # bookkeeping without kinematic effect
            raise self.error(f"unexpected {key!r} in a bone", number)
        self.last_bone_key = key

    def dofs(self, tokens: list[str], text: str, number: int) -> tuple[str, ...]:
        dofs = tuple(t.lower() for t in tokens)
        for dof in dofs:
            if dof not in _CHANNEL_OF_DOF:
                raise self.error(f"expected a dof among rx ry rz, found {dof!r}", number)
            if dof.startswith("t"):
                raise self.error(f"translation dof {dof!r} on a bone is not supported: "
                                 "only the root translates", number)
        if len(set(dofs)) != len(dofs):
            raise self.error(f"repeated dof in {text!r}", number)
        return dofs

    def hierarchy(self, tokens: list[str], text: str, number: int) -> None:
        key = tokens[0].lower()
        if key == "begin":
            self.in_hierarchy_block = True
            return
        if key == "end":
            self.in_hierarchy_block = False
            return
        if not self.in_hierarchy_block:
            raise self.error(f"expected 'begin' in :hierarchy, found {key!r}", number)
        parent, kids = tokens[0], tokens[1:]
        if not kids:
            raise self.error(f"expected '<parent> <child> ...', found {text!r}", number)
        for kid in kids:
            if kid in self.parent_line:
                raise self.error(f"bone {kid!r} already has a parent (line "
                                 f"{self.parent_line[kid]})", number)
            if kid == "root":
                raise self.error("the root cannot be a child", number)
            self.parent_line[kid] = number
        for name in tokens:
            self.mention_line.setdefault(name, number)
        self.children.setdefault(parent, []).extend(kids)

    # -- end of file -------------------------------------------------------------------------

    def finish(self, end_line: int) -> Skeleton:
        """The skeleton, once every line is read; errors for what the file lacks."""
        if self.bone is not None:
            raise self.error(f"file ends inside the bone opened on line {self.bone.line}: "
                             "expected 'end'", end_line)
        for required in (":root", ":bonedata", ":hierarchy"):
            if required not in self.seen:
                raise self.error(f"file ends without section {required}", end_line)
        if self.in_hierarchy_block:
            raise self.error("file ends inside :hierarchy: expected 'end'", end_line)
        if self.root_order is None:
            raise self.error("file ends without an 'order' line in :root", end_line)
        return _build_skeleton(self.path, self.units, self.info, self.root_order, self.root_axis,
                               self.root_position, self.root_orientation, self.bones,
                               self.children, self.mention_line)


def _check_bone(bone: _Bone, bones: dict[str, _Bone], path: Path, line: int) -> None:
    if not bone.name:
        raise MocapFormatError(f"bone opened on line {bone.line} has no name", path, line)
    if bone.name in bones or bone.name == "root":
        raise MocapFormatError(f"bone name {bone.name!r} is used twice", path, line)
    for attribute in ("direction", "length"):
        if getattr(bone, attribute) is None:
            raise MocapFormatError(f"bone {bone.name!r} has no {attribute}", path, line)
    norm = float(np.linalg.norm(bone.direction))
    if norm == 0.0:
        raise MocapFormatError(f"bone {bone.name!r} has a zero direction", path, line)
    # Directions are unit vectors by definition; normalise rounding so lengths stay exact.
    bone.direction = bone.direction / norm
    if bone.length < 0:
        raise MocapFormatError(f"bone {bone.name!r} has a negative length", path, line)
    if bone.limits and len(bone.limits) != len(bone.dofs):
        raise MocapFormatError(
            f"bone {bone.name!r} has {len(bone.dofs)} dofs but {len(bone.limits)} limits",
            path, line)


def _build_skeleton(path, units, info, root_order, root_axis, root_position, root_orientation,
                    bones, children, mention_line) -> Skeleton:
    for name, line in mention_line.items():
        if name != "root" and name not in bones:
            raise MocapFormatError(f":hierarchy names {name!r}, which :bonedata does not define",
                                   path, line)
    # Depth-first from the root in the hierarchy's child order: parents precede children.
    order, parents = ["root"], [-1]
    stack = [(kid, 0) for kid in reversed(children.get("root", []))]
    while stack:
        name, parent = stack.pop()
        order.append(name)
        parents.append(parent)
        stack.extend((kid, len(order) - 1) for kid in reversed(children.get(name, [])))
    unattached = sorted(set(bones) - set(order[1:]), key=lambda name: bones[name].line)
    if unattached:
        raise MocapFormatError(f"bones not reachable from the root in :hierarchy: "
                               f"{', '.join(unattached)} (the first defined here)", path,
                               bones[unattached[0]].line)

    metres = INCH / units["length"]
    degrees = units["angle"] == "deg"
    offsets = np.zeros((len(order), 3))
    offsets[0] = np.asarray(root_position) * metres
    for joint in range(1, len(order)):
        parent = parents[joint]
        if parent > 0:  # children of the root start where the root is
            parent_bone = bones[order[parent]]
            offsets[joint] = parent_bone.direction * parent_bone.length * metres
    has_child = np.zeros(len(order), dtype=bool)
    has_child[[p for p in parents if p >= 0]] = True
    end_sites = {j: bones[order[j]].direction * bones[order[j]].length * metres
                 for j in range(1, len(order)) if not has_child[j]}

    channels = [tuple(_CHANNEL_OF_DOF[c.lower()] for c in root_order)]
    axis_angles = [root_orientation]
    axis_orders = [root_axis]
    for name in order[1:]:
        channels.append(tuple(_CHANNEL_OF_DOF[d] for d in bones[name].dofs))
        axis_angles.append(bones[name].axis)
        axis_orders.append(bones[name].axis_order)
    axis_rotations = np.array([euler_to_quat(np.asarray(a, dtype=float), seq, degrees=degrees)
                               for a, seq in zip(axis_angles, axis_orders)])
    units_text = f"1/{units['length']:g} inch ({metres:.6g} m), {units['angle']}"
    metadata = {
        "format": "ASF", "source": str(path), "length_unit": units["length"],
        "metres_per_unit": metres, "angle_unit": units["angle"], "mass_unit": units["mass"],
        "units": units_text,
        "dof_limits": {name: list(bones[name].limits) for name in order[1:] if bones[name].limits},
        **info,
    }
    try:
        return Skeleton(names=order, parents=parents, offsets=offsets, channels=channels,
                        end_sites=end_sites, up_axis="y", axis_rotations=axis_rotations,
                        metadata=metadata)
    except ValueError as err:  # the Skeleton's own consistency checks
        raise MocapFormatError(f"inconsistent skeleton: {err}", path) from err
