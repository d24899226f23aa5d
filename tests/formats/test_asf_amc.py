"""ASF/AMC reader: semantics on small hand-written files, a reference formula on real clips,
quirks of real files, and the errors bad input gets."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from motion_tensor import MocapFormatError, MocapFormatWarning, Skeleton
from motion_tensor.errors import MissingSkeletonError
from motion_tensor.formats.asf_amc import find_skeleton, read_amc, read_asf
from motion_tensor.formats.asf_amc.amc import _frames_scan, _frames_uniform, _Layout, _read_header
from motion_tensor.formats.asf_amc.text import read_lines

INCH = 0.0254

# A root, a bone "a" along +x with axis z=90 and dof rx, and a DOF-less leaf "b" along +y.
# length 0.45 with ":units length 0.45" is one inch.
TINY_ASF = """\
# tiny test skeleton
:version 1.10
:name tiny
:units
  mass 1.0
  length 0.45
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name a
     direction 1 0 0
     length 0.45
     axis 0 0 90 XYZ
    dof rx
    limits (-180.0 180.0)
  end
  begin
     id 2
     name b
     direction 0 1 0
     length 0.9
     axis 0 0 0 XYZ
  end
:hierarchy
  begin
    root a
    a b
  end
"""

TINY_AMC = """\
:FULLY-SPECIFIED
:DEGREES
1
root 0 0 0 0 0 0
a 0
2
root 4.5 0 0 0 0 0
a 90
"""


def kinematics_tolerance(motion, max_angle: float = 4 * np.pi) -> float:
    """Float64 rounding of positions computed two ways (ours and a reference), from the data.

    Per tree level a rotation is built from angles up to ``max_angle`` radians
    (cos/sin err about eps times the angle; the clips' angles stay within
    +-720 degrees), composed, and an offset rotated and added: a few
    operations, each off by eps relative to the figure's size; 16 eps per
    level and pass bounds them.
    """
    skeleton = motion.skeleton
    levels = np.zeros(skeleton.n_joints, dtype=int)
    for joint in range(1, skeleton.n_joints):
        levels[joint] = levels[skeleton.parents[joint]] + 1
    size = max(1.0, float(np.abs(motion.positions()).max()))
    return 2 * (levels.max() + 1) * np.finfo(float).eps * size * (16 + 3 * max_angle)


def write(path: Path, text: str | bytes) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(text, str):
        text = text.encode("latin-1")
    path.write_bytes(text)
    return path


@pytest.fixture
def tiny(tmp_path):
    return write(tmp_path / "tiny.asf", TINY_ASF), write(tmp_path / "clip.amc", TINY_AMC)


def test_tiny_skeleton_structure(tiny):
    skeleton = read_asf(tiny[0])
    assert skeleton.names == ("root", "a", "b")
    assert list(skeleton.parents) == [-1, 0, 1]
    # Joint a starts at the root; joint b at a's end, a's direction x length in metres.
    np.testing.assert_allclose(skeleton.offsets, [[0, 0, 0], [0, 0, 0], [INCH, 0, 0]])
    np.testing.assert_allclose(skeleton.end_sites[2], [0, 2 * INCH, 0])
    assert skeleton.channels == (("Xposition", "Yposition", "Zposition",
                                  "Xrotation", "Yrotation", "Zrotation"), ("Xrotation",), ())
    np.testing.assert_allclose(skeleton.axis_rotations[1],
                               [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])
    assert skeleton.metadata["metres_per_unit"] == pytest.approx(INCH / 0.45)
    assert skeleton.metadata["dof_limits"] == {"a": [(-180.0, 180.0)]}


def test_tiny_motion_follows_c_m_c_inverse(tiny):
    motion = read_amc(tiny[1], read_asf(tiny[0]))
    assert motion.n_frames == 2 and motion.fps == 120.0
    positions = motion.positions()
    tolerance = kinematics_tolerance(motion)
    np.testing.assert_allclose(positions[0, 2], [INCH, 0, 0], rtol=0, atol=tolerance)
    # rx = 90 about a's axis frame C = Rz(90) is a rotation about C x = +y: a's +x turns to -z.
    np.testing.assert_allclose(positions[1, 0], [10 * INCH, 0, 0], rtol=0, atol=tolerance)
    np.testing.assert_allclose(positions[1, 2], [10 * INCH, 0, -INCH], rtol=0, atol=tolerance)
    # b has no DOFs: its end site (+y) is carried by a's rotation, which leaves y alone.
    np.testing.assert_allclose(motion.end_site_positions()[2][1], [10 * INCH, 2 * INCH, -INCH],
                               rtol=0, atol=tolerance)


def test_root_order_and_radians(tmp_path):
    asf = TINY_ASF.replace("order TX TY TZ RX RY RZ", "order RZ TX TY TZ")
    amc = ":RADIANS\n1\nroot 1.5707963267948966 0 0 0\na 0\n"
    motion = read_amc(write(tmp_path / "c.amc", amc), read_asf(write(tmp_path / "t.asf", asf)))
    assert motion.skeleton.channels[0] == ("Zrotation", "Xposition", "Yposition", "Zposition")
    assert motion.metadata["angle_unit"] == "rad"
    # The root's z rotation by 90 degrees turns joint b's +x offset to +y.
    np.testing.assert_allclose(motion.positions()[0, 2], [0, INCH, 0], rtol=0,
                               atol=kinematics_tolerance(motion))


def test_fps_precedence(tmp_path, tiny):
    skeleton = read_asf(tiny[0])
    stated = write(tmp_path / "HDM_xx_walk_001_60.amc", ":SAMPLES-PER-SECOND 30\n" + TINY_AMC)
    named = write(tmp_path / "HDM_xx_walk_001_60b.amc", TINY_AMC)
    hdm_named = write(tmp_path / "HDM_xx_walk_002_60.amc", TINY_AMC)
    assert read_amc(stated, skeleton, fps=25).fps == 30
    assert read_amc(hdm_named, skeleton, fps=25).fps == 60
    assert read_amc(hdm_named, skeleton).metadata["fps_source"] == "name"
    assert read_amc(named, skeleton, fps=25).fps == 25
    assert read_amc(named, skeleton).fps == 120


def test_file_quirks_latin1_crlf_exponents_and_large_angles(tmp_path, tiny):
    skeleton = read_asf(tiny[0])
    plain = read_amc(tiny[1], skeleton)
    quirky = ("#!OML:ASF X:\\f\xfcr Bonn\\x.ASF\r\n:FULLY-SPECIFIED\r\n:DEGREES\r\n1\n"
              "root 0 0 0 0 0 0\r\na\t0.0e-014 \r\n2\nroot  4.5E+000 0 0 0 0 720\r\na 450\r\n")
    motion = read_amc(write(tmp_path / "quirky.amc", quirky), skeleton)
    np.testing.assert_allclose(motion.positions(), plain.positions(), rtol=0,
                               atol=kinematics_tolerance(motion))


@pytest.fixture(scope="module")
def hdm_clip(mocap_dir):
    amc = mocap_dir / "hdm05/cut_amc/squat1Reps/HDM_bd_squat1Reps_001_120.amc"
    return mocap_dir / "hdm05/cut_amc/asf/HDM_bd.asf", amc


def _reference_bone_ends(asf_path: Path, amc_path: Path, frame: int) -> dict[str, np.ndarray]:
    """Bone end points by the classic AMC-viewer recursion with scipy matrices:
    R_b = R_parent C_b M_b C_b^-1, end_b = start_b + R_b direction_b length_b."""
    text = asf_path.read_text(encoding="latin-1")
    scale = INCH / float(re.search(r"length\s+(\S+)", text.split(":root")[0]).group(1))
    bones = {}
    for block in re.findall(r"begin(.*?)end", text.split(":bonedata")[1].split(":hierarchy")[0],
                            re.S):
        name = re.search(r"name\s+(\S+)", block).group(1)
        direction = np.array(re.search(r"direction\s+(\S+)\s+(\S+)\s+(\S+)", block).groups(), float)
        axis = re.search(r"axis\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)", block).groups()
        dof = re.search(r"dof\s+([^\n]+)", block)
        bones[name] = dict(
            vector=direction / np.linalg.norm(direction)
            * float(re.search(r"length\s+(\S+)", block).group(1)) * scale,
            C=Rotation.from_euler(axis[3].lower(), np.array(axis[:3], float), degrees=True),
            dofs=dof.group(1).split() if dof else [])
    parent = {}
    for line in text.split(":hierarchy")[1].splitlines():
        tokens = line.split()
        if len(tokens) > 1:
            for child in tokens[1:]:
                parent[child] = tokens[0]
    lines = amc_path.read_text(encoding="latin-1").splitlines()
    start = lines.index(str(frame))
    values = {}
    for line in lines[start + 1:]:
        tokens = line.split()
        if tokens[0].isdigit():
            break
        values[tokens[0]] = np.array(tokens[1:], float)
    root = values["root"]
    rotation = {"root": Rotation.from_euler("xyz", root[3:], degrees=True)}
    end = {"root": root[:3] * scale}

    def solve(name):
        if name in end:
            return
        solve(parent[name])
        bone = bones[name]
        if bone["dofs"]:
            seq = "".join(d[1] for d in bone["dofs"])
            motion_part = Rotation.from_euler(seq, values[name], degrees=True)
        else:
            motion_part = Rotation.identity()
        rotation[name] = rotation[parent[name]] * bone["C"] * motion_part * bone["C"].inv()
        end[name] = end[parent[name]] + rotation[name].apply(bone["vector"]).reshape(3)

    for name in bones:
        solve(name)
    return end


#: One clip of every ASF skeleton in the data (each has its own axis frames and lengths).
REAL_PAIRS = [
    ("hdm05/cut_amc/asf/HDM_bd.asf", "hdm05/cut_amc/squat1Reps/HDM_bd_squat1Reps_001_120.amc"),
    ("hdm05/cut_amc/asf/HDM_bk.asf", "hdm05/cut_amc/lieDownFloor/HDM_bk_lieDownFloor_005_120.amc"),
    ("hdm05/cut_amc/asf/HDM_dg.asf", "hdm05/cut_amc/squat1Reps/HDM_dg_squat1Reps_025_120.amc"),
    ("hdm05/cut_amc/asf/HDM_mm.asf",
     "hdm05/cut_amc/jogLeftCircle4StepsRstart/HDM_mm_jogLeftCircle4StepsRstart_011_120.amc"),
    ("hdm05/cut_amc/asf/HDM_tr.asf",
     "hdm05/cut_amc/rotateArmsBothBackward1Reps/HDM_tr_rotateArmsBothBackward1Reps_014_120.amc"),
    ("cmu_asfamc/02/02.asf", "cmu_asfamc/02/02_04.amc"),
    ("cmu_asfamc/03/03.asf", "cmu_asfamc/03/03_01.amc"),
]


@pytest.mark.parametrize("asf_name, amc_name", REAL_PAIRS,
                         ids=[Path(a).stem for _, a in REAL_PAIRS])
def test_matches_reference_recursion_on_real_clips(mocap_dir, asf_name, amc_name):
    asf, amc = mocap_dir / asf_name, mocap_dir / amc_name
    motion = read_amc(amc, read_asf(asf))
    skeleton = motion.skeleton
    tips = motion.end_site_positions()
    tolerance = kinematics_tolerance(motion)
    for frame in (1, motion.n_frames // 2 + 1):
        positions = motion.positions()[frame - 1]
        ends = _reference_bone_ends(asf, amc, frame)
        for joint in range(1, skeleton.n_joints):
            # Our joint for bone b sits at b's start, the end of b's parent bone.
            parent_name = skeleton.names[skeleton.parents[joint]]
            np.testing.assert_allclose(positions[joint], ends[parent_name], rtol=0,
                                       atol=tolerance)
            if joint in tips:
                np.testing.assert_allclose(tips[joint][frame - 1], ends[skeleton.names[joint]],
                                           rtol=0, atol=tolerance)


def test_real_pairs_cover_every_asf_skeleton(mocap_dir):
    assert {asf for asf, _ in REAL_PAIRS} == {p.relative_to(mocap_dir).as_posix()
                                              for p in mocap_dir.rglob("*.asf")}


def test_uniform_parse_equals_scan_and_reordered_frames_read_the_same(hdm_clip, tmp_path):
    asf, amc = hdm_clip
    skeleton = read_asf(asf)
    lines = read_lines(amc, "AMC")
    while not lines[-1]:
        lines.pop()
    _, first = _read_header(lines, amc)
    fast = _frames_uniform(lines, first, _Layout.of(skeleton))
    scan = _frames_scan(lines, first, _Layout.of(skeleton), amc)
    assert fast is not None and fast[:2] == scan[:2] == (1, 140)
    assert fast[2].keys() == scan[2].keys()
    for joint in fast[2]:
        np.testing.assert_array_equal(fast[2][joint], scan[2][joint])

    # Frame 2 with its bones in reverse order, a comment and a blank line: irregular but valid.
    raw = amc.read_bytes().split(b"\n")
    two, three = raw.index(b"2"), raw.index(b"3")
    raw[two + 1:three] = [b"# reordered", b""] + raw[two + 1:three][::-1]
    reordered = read_amc(write(tmp_path / amc.name, b"\n".join(raw)), skeleton)
    np.testing.assert_allclose(reordered.rotations, read_amc(amc, skeleton).rotations, atol=0)


def test_real_skeleton_channels_and_dofless_bones(hdm_clip):
    skeleton = read_asf(hdm_clip[0])
    assert skeleton.n_joints == 31 and skeleton.names[0] == "root"
    for name in ("lhipjoint", "rhipjoint"):
        assert skeleton.channels[skeleton.index(name)] == ()
    assert skeleton.channels[skeleton.index("lfoot")] == ("Xrotation", "Zrotation")
    assert skeleton.channels[0][:3] == ("Xposition", "Yposition", "Zposition")
    assert skeleton.up_axis == "y"
    motion = read_amc(hdm_clip[1], skeleton)
    np.testing.assert_array_equal(motion.rotations[:, skeleton.index("lhipjoint")],
                                  np.tile([1.0, 0, 0, 0], (motion.n_frames, 1)))


# --------------------------------------------------------------------------- lookup


def test_skeleton_lookup_conventions(tmp_path):
    write(tmp_path / "asf/HDM_xx.asf", TINY_ASF)
    hdm = write(tmp_path / "walk/HDM_xx_walk_001_120.amc", TINY_AMC)
    assert find_skeleton(hdm) == tmp_path / "asf/HDM_xx.asf"
    write(tmp_path / "walk/HDM_xx.asf", TINY_ASF)
    assert find_skeleton(hdm) == tmp_path / "walk/HDM_xx.asf"
    write(tmp_path / "cmu/07.asf", TINY_ASF)
    write(tmp_path / "cmu/other.asf", TINY_ASF)
    cmu = write(tmp_path / "cmu/07_03.amc", TINY_AMC)
    assert find_skeleton(cmu) == tmp_path / "cmu/07.asf"
    assert read_amc(cmu).metadata["skeleton_source"] == str(tmp_path / "cmu/07.asf")
    lone = write(tmp_path / "lone/take.amc", TINY_AMC)
    with pytest.raises(MissingSkeletonError, match="no .asf file") as missing:
        find_skeleton(lone)
    assert missing.value.advice not in missing.value.message  # an interface can give its own advice
    write(tmp_path / "lone/body.asf", TINY_ASF)
    assert find_skeleton(lone) == tmp_path / "lone/body.asf"
    stray = write(tmp_path / "cmu/08_01.amc", TINY_AMC)
    with pytest.raises(MissingSkeletonError, match=r"08\.asf.*found 2 \.asf files"):
        find_skeleton(stray)
    with pytest.raises(MissingSkeletonError, match="does not come from an ASF file"):
        read_amc(stray, skeleton=Skeleton.from_dict({**read_asf(tmp_path / "cmu/07.asf").to_dict(),
                                                     "metadata": {}}))


# --------------------------------------------------------------------------- errors

# Three frames: damage in frame 2 has a complete frame after it, so it is refused.
THREE_FRAMES = TINY_AMC + "3\nroot 1 0 0 0 0 0\na 45\n"

BAD_AMC = [
    # (description, AMC text, expected line, message fragment)
    ("non-number", THREE_FRAMES.replace("a 90", "a 9O"), 8, "expected a number"),
    ("non-finite", THREE_FRAMES.replace("a 90", "a 1e999"), 8, "finite"),
    ("underscore digits", THREE_FRAMES.replace("a 90", "a 9_0"), 8, "expected a number"),
    ("unknown bone", THREE_FRAMES.replace("a 90", "lfemur 90"), 8, "unknown bone 'lfemur'"),
    ("bone twice", TINY_AMC.replace("a 0\n", "a 0\na 0\n"), 6, "appears twice"),
    ("frame out of sequence", THREE_FRAMES.replace("\n2\n", "\n4\n"), 6, "expected frame number 2"),
    ("wrong value count", THREE_FRAMES.replace("a 90", "a 90 1"), 8, "expects 1 values, found 2"),
    ("values for a DOF-less bone", THREE_FRAMES.replace("a 90", "a 90\nb 1"), 9,
     "bone 'b' expects 0"),
    ("frame lacking a bone", THREE_FRAMES.replace("a 90\n", ""), 6, "lacks bones"),
    ("bone before any frame", "root 0 0 0 0 0 0\n1\n", 1, "expected a header line"),
    ("no frames", ":FULLY-SPECIFIED\n:DEGREES\n", 2, "no frames"),
    ("no complete frame", TINY_AMC[:TINY_AMC.index("a 0")], 3, "lacks bones"),
    ("bad rate", ":SAMPLES-PER-SECOND fast\n" + TINY_AMC, 1, "frame rate"),
    ("huge frame number", THREE_FRAMES.replace("\n2\n", "\n" + "2" * 5000 + "\n"), 6,
     "5000 digits"),
]

DAMAGED_END_AMC = [
    # (description, AMC text, frames loaded, line of the warning, message fragment)
    ("cut off mid-line", TINY_AMC[:TINY_AMC.rindex("root 4.5") + 8], 1, 7,
     "expects 6 values, found 1"),
    ("cut off after a frame number", TINY_AMC[:TINY_AMC.rindex("root")], 1, 6, "lacks bones"),
    ("a bad value in the last frame", TINY_AMC.replace("a 90", "a 9O"), 1, 8, "expected a number"),
    ("garbage after the last frame", TINY_AMC + "<html>\n", 2, 9, "unknown bone '<html>'"),
]


@pytest.mark.parametrize("description, text, n_frames, line, fragment", DAMAGED_END_AMC,
                         ids=[case[0] for case in DAMAGED_END_AMC])
def test_damaged_amc_ends_load_the_complete_frames_with_a_warning(tmp_path, tiny, description,
                                                                  text, n_frames, line, fragment):
    path = write(tmp_path / "cut.amc", text)
    skeleton = read_asf(tiny[0])
    with pytest.warns(MocapFormatWarning) as caught:
        motion = read_amc(path, skeleton)
    warning = caught[0].message
    assert motion.n_frames == n_frames and (warning.path, warning.line) == (str(path), line)
    assert fragment in warning.message
    assert motion.metadata["warnings"] == [f"line {line}: {warning.message}"]
    whole = read_amc(write(tmp_path / "whole.amc", TINY_AMC), skeleton)
    np.testing.assert_array_equal(motion.rotations, whole.rotations[:n_frames])


@pytest.mark.parametrize("description, text, line, fragment", BAD_AMC,
                         ids=[case[0] for case in BAD_AMC])
def test_bad_amc_errors_name_line_and_expectation(tmp_path, tiny, description, text, line,
                                                  fragment):
    path = write(tmp_path / "bad.amc", text)
    with pytest.raises(MocapFormatError, match=re.escape(fragment)) as caught:
        read_amc(path, read_asf(tiny[0]))
    assert caught.value.path == str(path)
    assert caught.value.line == line


BAD_ASF = [
    ("missing hierarchy", TINY_ASF[:TINY_ASF.index(":hierarchy")], 29,
     "file ends without section :hierarchy"),
    ("missing bonedata", TINY_ASF.replace(":bonedata", ":skin"), 34,
     "file ends without section :bonedata"),
    ("bone without end", TINY_ASF.replace("  end\n  begin", "  begin", 1), 22, "has no 'end'"),
    ("short direction", TINY_ASF.replace("direction 1 0 0", "direction 1 0"), 17,
     "expected 3 numbers for a direction"),
    ("non-number length", TINY_ASF.replace("length 0.9", "length O.9"), 27, "expected a number"),
    ("unknown dof", TINY_ASF.replace("dof rx", "dof rw"), 20, "expected a dof"),
    ("translation dof", TINY_ASF.replace("dof rx", "dof tx"), 20, "only the root translates"),
    ("limits count", TINY_ASF.replace("dof rx", "dof rx ry"), 22, "2 dofs but 1 limits"),
    ("unknown bone in hierarchy", TINY_ASF.replace("a b\n", "a c\n"), 33, "'c'"),
    ("unattached bone", TINY_ASF.replace("    a b\n", ""), 23,
     "not reachable from the root in :hierarchy: b"),
    ("bad axis order", TINY_ASF.replace("0 0 90 XYZ", "0 0 90 XYW"), 19, "axis order"),
    ("zero length unit", TINY_ASF.replace("length 0.45\n  angle", "length 0\n  angle"), 6,
     "positive units length"),
    ("empty", "", 1, "empty file"),
]


@pytest.mark.parametrize("description, text, line, fragment", BAD_ASF,
                         ids=[case[0] for case in BAD_ASF])
def test_bad_asf_errors_name_line_and_expectation(tmp_path, description, text, line, fragment):
    path = write(tmp_path / "bad.asf", text)
    with pytest.raises(MocapFormatError, match=re.escape(fragment)) as caught:
        read_asf(path)
    assert caught.value.line == line


def test_binary_and_unreadable_files(tmp_path, tiny):
    binary = write(tmp_path / "binary.amc", b"1\nroot 0 0\x00\x01\x02")
    with pytest.raises(MocapFormatError, match="binary") as caught:
        read_amc(binary, read_asf(tiny[0]))
    assert caught.value.line == 2
    with pytest.raises(MocapFormatError, match="cannot read"):
        read_asf(tmp_path / "missing.asf")


def test_skeleton_mismatch(tmp_path, tiny, hdm_clip):
    with pytest.raises(MocapFormatError, match="unknown bone 'lowerback'"):
        read_amc(hdm_clip[1], read_asf(tiny[0]))
    from motion_tensor import Skeleton
    foreign = Skeleton(names=["root", "a"], parents=[-1, 0], offsets=np.zeros((2, 3)))
    with pytest.raises(MocapFormatError, match="does not come from an ASF"):
        read_amc(tiny[1], foreign)


def test_copied_hdm_folder_layout_loads(hdm_clip, tmp_path):
    asf, amc = hdm_clip
    for folder, source in (("asf", asf), ("squat", amc)):
        (tmp_path / folder).mkdir()
        shutil.copy(source, tmp_path / folder / source.name)
    copy = tmp_path / "squat" / amc.name
    assert read_amc(copy).n_frames == 140
