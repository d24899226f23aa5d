"""BVH reader and writer: hand-written files, errors, round trips on the real clips."""

from __future__ import annotations

import os
import random
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from motion_tensor import FileWriteError, MocapFormatError, MocapFormatWarning, Motion, MotionTensorError, Skeleton, load
from motion_tensor import rotations as rot
from motion_tensor.formats.bvh import read_bvh, save_bvh

# Lengths in cm (rest height 175), three rotation orders, a named End Site,
# tabs and spaces mixed, a brace on the JOINT line.
WALKER = """\
HIERARCHY
ROOT Hips
{
\tOFFSET 0 90 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Spine
\t{
\t\tOFFSET 0 10 0
\t\tCHANNELS 3 Yrotation Zrotation Xrotation
\t\tJOINT Head {
\t\t\tOFFSET 0 60 5
\t\t\tCHANNELS 3 Xrotation Yrotation Zrotation
\t\t\tEnd Site top
\t\t\t{
\t\t\t\tOFFSET 0 15 0
\t\t\t}
\t\t}
\t}
    JOINT LeftLeg
    {
        OFFSET 10 -5 0
        CHANNELS 3 Zrotation Yrotation Xrotation
        End Site
        {
            OFFSET 0 -85 0
        }
    }
}
MOTION
Frames:\t2
Frame Time:\t0.04
1 90 2 10 20 30 5 -40 60 170 -80 200 15 25 -35
-1\t91 3 -10 -20 -30 45 40 -60 -170 80 -200 0 0 0
"""
WALKER_ORDERS = ["ZXY", "YZX", "XYZ", "ZYX"]
WALKER_PARENTS = [-1, 0, 1, 0]
WALKER_OFFSETS_CM = np.array([[0, 90, 0], [0, 10, 0], [0, 60, 5], [10, -5, 0]], dtype=float)


def write(tmp_path, text, name="clip.bvh", newline="\n"):
    path = tmp_path / name
    path.write_bytes(text.replace("\n", newline).encode("utf-8"))
    return path


def reference_positions(frame_values, orders, parents, offsets, position_joints=(0,)):
    """World joint positions of one frame by scipy, joint by joint: the textbook BVH reading."""
    world, pos, column = [], [], 0
    for joint, order in enumerate(orders):
        local_offset = offsets[joint]
        if joint in position_joints:
            local_offset = frame_values[column:column + 3]
            column += 3
        local = Rotation.from_euler(order, frame_values[column:column + 3], degrees=True)
        column += 3
        if parents[joint] < 0:
            world.append(local)
            pos.append(np.asarray(local_offset, dtype=float))
        else:
            world.append(world[parents[joint]] * local)
            pos.append(pos[parents[joint]] + world[parents[joint]].apply(local_offset))
    return np.array(pos)


def frame_rows(text):
    lines = text.split("\n")
    start = next(i for i, line in enumerate(lines) if line.startswith("Frame Time")) + 1
    return [np.array(line.split(), dtype=float) for line in lines[start:] if line.strip()]


def human_motion(seed=0, n_frames=30, animated_offsets=False):
    """A human-sized random motion (rest height ~1.7 m, so units infer as metres)."""
    rng = np.random.default_rng(seed)
    names = ["pelvis", "spine", "neck", "head", "l_hip", "l_knee", "l_foot", "r_hip", "r_knee"]
    parents = [-1, 0, 1, 2, 0, 4, 5, 0, 7]
    offsets = [[0, 0.95, 0], [0, 0.2, 0], [0, 0.35, 0], [0, 0.1, 0.02],
               [0.1, -0.05, 0], [0, -0.42, 0], [0, -0.43, 0.02], [-0.1, -0.05, 0], [0, -0.42, 0]]
    skeleton = Skeleton(names=names, parents=parents, offsets=offsets,
                        end_sites={3: [0, 0.15, 0], 6: [0, -0.05, 0.12]})
    root = np.array([0, 0.95, 0]) + np.cumsum(rng.normal(scale=0.01, size=(n_frames, 3)), axis=0)
    rotations = rot.quat_normalize(rng.normal(size=(n_frames, len(names), 4)))
    offsets_f = None
    if animated_offsets:
        offsets_f = skeleton.offsets + rng.normal(scale=0.01, size=(n_frames, len(names), 3))
    return Motion(skeleton, fps=120, root_translation=root, rotations=rotations,
                  name="random", offsets=offsets_f)


EPS = np.finfo(float).eps


def depth(skeleton: Skeleton) -> int:
    """Joints on the longest root-to-leaf chain."""
    levels = np.zeros(skeleton.n_joints, dtype=int)
    for joint in range(1, skeleton.n_joints):
        levels[joint] = levels[skeleton.parents[joint]] + 1
    return int(levels.max()) + 1


def kinematics_tolerance(motion: Motion, max_angle: float = 4 * np.pi) -> float:
    """Float64 rounding of positions computed two ways (ours and a reference), from the data.

    Per tree level, a rotation built from angles up to ``max_angle`` radians
    (cos/sin of an angle err by about eps times the angle) is composed and an
    offset rotated and added: a few operations, each off by eps relative to
    the figure's size; 16 eps per level and each way bounds them.
    """
    size = max(1.0, float(np.abs(motion.positions()).max()))
    return 2 * depth(motion.skeleton) * EPS * size * (16 + 3 * max_angle)


def written_bound(motion: Motion, scale: float = 1.0) -> float:
    """The largest joint position change writing ``motion`` to BVH text can make, metres.

    save_bvh writes lengths to ``ceil(9 + log10(scale))`` decimals of the file
    unit and angles to 1e-8 degrees.  Along a chain, each joint adds its
    offset's rounding (half a unit in three axes) and its three angles'
    rounding acting over the lever of everything below it (at most the sum of
    all offsets and end sites); plus float64 rounding of both kinematics.
    """
    length = 0.5 * 10.0 ** -max(0, np.ceil(9 + np.log10(scale))) * scale
    angle = np.radians(0.5e-8)
    offsets = motion.local_offsets()[:, 1:]
    reach = float(np.linalg.norm(offsets, axis=-1).sum(axis=1).max(initial=0.0)) + sum(
        float(np.linalg.norm(tip)) for tip in motion.skeleton.end_sites.values())
    chain = depth(motion.skeleton)
    return chain * (np.sqrt(3) * length + 3 * angle * reach) + kinematics_tolerance(motion)


def rounding_bound(values: np.ndarray, resolution: float) -> float:
    """Largest error of ``values`` written to ``resolution`` (one unit of the last decimal) and
    read back: half the resolution, plus float64 rounding relative to the values' size."""
    return 0.5 * resolution + 4 * EPS * float(np.abs(values).max(initial=0.0))


def same_positions_error(a: Motion, b: Motion) -> float:
    """Largest world position difference of joints matched by name, metres."""
    index = [b.skeleton.names.index(name) for name in a.skeleton.names]
    return float(np.abs(a.positions() - b.positions()[:, index]).max())


# --------------------------------------------------------------------------- reading

def test_walker_structure_units_and_metadata(tmp_path):
    motion = read_bvh(write(tmp_path, WALKER))
    skel = motion.skeleton
    assert skel.names == ("Hips", "Spine", "Head", "LeftLeg")
    assert skel.parents.tolist() == WALKER_PARENTS
    assert skel.channels[0] == ("Xposition", "Yposition", "Zposition",
                                "Zrotation", "Xrotation", "Yrotation")
    assert skel.channels[1] == ("Yrotation", "Zrotation", "Xrotation")
    assert np.allclose(skel.offsets, WALKER_OFFSETS_CM * 0.01)
    assert sorted(skel.end_sites) == [2, 3]
    assert np.allclose(skel.end_sites[2], [0, 0.15, 0]) and np.allclose(skel.end_sites[3], [0, -0.85, 0])
    assert skel.up_axis == "y"
    assert motion.n_frames == 2 and motion.fps == pytest.approx(25.0)
    assert motion.metadata["units"] == "cm" and motion.metadata["scale"] == 0.01
    assert skel.metadata["units"] == "cm"
    assert motion.offsets is None
    assert motion.name == "clip"


def test_walker_positions_match_scipy_reference(tmp_path):
    motion = read_bvh(write(tmp_path, WALKER))
    for frame, values in enumerate(frame_rows(WALKER)):
        expected = reference_positions(values, WALKER_ORDERS, WALKER_PARENTS, WALKER_OFFSETS_CM)
        assert np.allclose(motion.positions()[frame], expected * 0.01, rtol=0,
                           atol=kinematics_tolerance(motion))
    assert np.allclose(motion.root_translation, [[0.01, 0.90, 0.02], [-0.01, 0.91, 0.03]])


@pytest.mark.parametrize("order", ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"])
def test_every_rotation_order_is_intrinsic_in_channel_order(tmp_path, order):
    rotations = " ".join(f"{axis}rotation" for axis in order)
    text = WALKER.replace("CHANNELS 3 Yrotation Zrotation Xrotation", f"CHANNELS 3 {rotations}")
    motion = read_bvh(write(tmp_path, text))
    orders = ["ZXY", order, "XYZ", "ZYX"]
    for frame, values in enumerate(frame_rows(text)):
        expected = reference_positions(values, orders, WALKER_PARENTS, WALKER_OFFSETS_CM)
        assert np.allclose(motion.positions()[frame], expected * 0.01, rtol=0,
                           atol=kinematics_tolerance(motion))


def elementary_products(angles: np.ndarray, seq: str) -> np.ndarray:
    """Euler angles (degrees) to quaternions the general way: Hamilton products of the zero-filled
    elementary quaternions, starting from the identity (``euler_to_quat`` before its closed form)."""
    half = 0.5 * np.radians(angles)
    result = np.broadcast_to(rot.IDENTITY, angles.shape[:-1] + (4,))
    for k, axis in enumerate(seq.lower()):
        elementary = np.zeros(angles.shape[:-1] + (4,))
        elementary[..., 0] = np.cos(half[..., k])
        elementary[..., 1 + "xyz".index(axis)] = np.sin(half[..., k])
        result = rot.quat_multiply(result, elementary) if seq.isupper() \
            else rot.quat_multiply(elementary, result)
    return result


TAIT_BRYAN_ORDERS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]
PROPER_EULER_ORDERS = ["XYX", "XZX", "YXY", "YZY", "ZXZ", "ZYZ"]


@pytest.mark.parametrize("seq", [order for upper in TAIT_BRYAN_ORDERS + PROPER_EULER_ORDERS
                                 for order in (upper, upper.lower())] + ["X", "zy", "XXY", "xyzx"])
def test_euler_to_quat_matches_the_elementary_products_and_scipy(seq):
    rng = np.random.default_rng(12)
    angles = rng.uniform(-400, 400, size=(50, 7, len(seq)))
    angles[:10] = rng.choice([0.0, 90.0, -90.0, 180.0, 360.0], size=(10, 7, len(seq)))  # gimbal lock
    q = rot.euler_to_quat(angles, seq, degrees=True)
    assert q.shape == angles.shape[:-1] + (4,) and q.flags.c_contiguous
    # The closed form leaves out the products with exact zeros and ones of the elementary products
    # and keeps the order of the rest; a quaternion product of unit factors rounds by at most 2 eps
    # per component (Higham §3.5), and two of them make a rotation of three axes.
    np.testing.assert_allclose(q, elementary_products(angles, seq), rtol=0, atol=4 * EPS)
    if len(seq) == 3 and seq[0] != seq[1] != seq[2]:
        # scipy rounds its own half-angle sines and cosines: eps times the half angle each, more.
        expected = rot.from_scipy(Rotation.from_euler(seq, angles.reshape(-1, 3), degrees=True),
                                  angles.shape[:-1])
        tolerance = EPS * (4 + 3 * np.abs(np.radians(angles)).max() / 2)
        np.testing.assert_allclose(rot.align_signs(q, expected), expected, rtol=0, atol=tolerance)


def test_six_channel_joint_replaces_its_offset(tmp_path):
    text = WALKER.replace("CHANNELS 3 Yrotation Zrotation Xrotation",
                          "CHANNELS 6 Xposition Yposition Zposition Yrotation Zrotation Xrotation")
    lines = text.split("\n")
    lines[-3] = "1 90 2 10 20 30 1 12 -2 5 -40 60 170 -80 200 15 25 -35"
    lines[-2] = "-1 91 3 -10 -20 -30 0 8 1 45 40 -60 -170 80 -200 0 0 0"
    text = "\n".join(lines)
    motion = read_bvh(write(tmp_path, text))
    assert motion.offsets is not None and motion.offsets.shape == (2, 4, 3)
    assert np.allclose(motion.offsets[:, 1], [[0.01, 0.12, -0.02], [0, 0.08, 0.01]])
    assert np.allclose(motion.offsets[:, 2], WALKER_OFFSETS_CM[2] * 0.01)
    assert motion.skeleton.channels[1][:3] == ("Xposition", "Yposition", "Zposition")
    for frame, values in enumerate(frame_rows(text)):
        expected = reference_positions(values, WALKER_ORDERS, WALKER_PARENTS, WALKER_OFFSETS_CM,
                                       position_joints=(0, 1))
        assert np.allclose(motion.positions()[frame], expected * 0.01, rtol=0,
                           atol=kinematics_tolerance(motion))


def test_joints_with_fewer_channels_and_a_still_root(tmp_path):
    text = WALKER.replace("CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
                          "CHANNELS 3 Zrotation Xrotation Yrotation")
    text = text.replace("CHANNELS 3 Xrotation Yrotation Zrotation", "CHANNELS 1 Xrotation")
    text = text.replace("CHANNELS 3 Zrotation Yrotation Xrotation", "CHANNELS 0")
    lines = text.split("\n")
    lines[-3] = "10 20 30 5 -40 60 170"
    lines[-2] = "-10 -20 -30 45 40 -60 -170"
    motion = read_bvh(write(tmp_path, "\n".join(lines)))
    assert np.allclose(motion.root_translation, [[0, 0.9, 0]] * 2)
    assert np.allclose(motion.rotations[:, 3], [1, 0, 0, 0])
    head = Rotation.from_euler("X", [170, -170], degrees=True)
    assert np.allclose(rot.align_signs(rot.to_scipy(motion.rotations[:, 2]).as_quat(), head.as_quat()),
                       head.as_quat())
    again = read_bvh(save(motion, tmp_path / "again.bvh"))
    assert same_positions_error(motion, again) <= written_bound(motion)
    assert again.skeleton.rotation_channels(2) == ("Xrotation", "Yrotation", "Zrotation")


def save(motion, path, **options):
    save_bvh(motion, path, **options)
    return path


def test_crlf_cr_blank_lines_and_trailing_space(tmp_path):
    reference = read_bvh(write(tmp_path, WALKER, "lf.bvh")).positions()
    text = WALKER.replace("MOTION\n", "MOTION\n\n   \n").replace("Frame Time:\t0.04\n", "Frame Time:\t0.04\n\n")
    for newline in ("\r\n", "\r"):
        motion = read_bvh(write(tmp_path, text.replace("\n", " \n"), "other.bvh", newline=newline))
        assert np.allclose(motion.positions(), reference)


@pytest.mark.parametrize("units, scale", [("cm", 0.01), ("inch", 0.0254), ("m", 1.0)])
def test_units_inferred_from_rest_height(tmp_path, units, scale):
    walker = read_bvh(write(tmp_path, WALKER))
    motion = read_bvh(save(walker, tmp_path / "u.bvh", scale=scale))
    assert motion.metadata["units"] == units and motion.metadata["scale"] == scale
    assert motion.skeleton.metadata["units"] == units
    assert motion.metadata["units_source"].startswith("inferred")
    assert same_positions_error(walker, motion) <= written_bound(walker, scale)


def test_at_most_one_unit_gives_a_human_size():
    from motion_tensor.formats import units
    low, high = units.PLAUSIBLE_HEIGHT_M
    closest = min(a / b for a in units.UNIT_SCALES.values() for b in units.UNIT_SCALES.values() if a > b)
    assert high / low < closest


def test_cmu_asf_unit_bvh_is_detected_and_scale_overrides(mocap_dir, tmp_path):
    """Issue 12 #5: a CMU clip exported in ASF units (1/0.45 inch) read as inches was 0.6 m tall."""
    import subprocess
    import sys
    from motion_tensor.formats.bvh import UNIT_SCALES
    motion = load(mocap_dir / "cmu_asfamc/02/02_01.amc")
    folder = tmp_path / "asf_units"
    folder.mkdir()
    path = save(motion[:20], folder / "02_01.bvh", scale=UNIT_SCALES["cmu"])
    again = read_bvh(path)
    assert again.metadata["units"] == "cmu" and again.metadata["scale"] == UNIT_SCALES["cmu"]
    assert "human size" in again.metadata["units_source"]
    assert same_positions_error(motion[:20], again) <= written_bound(motion[:20], UNIT_SCALES["cmu"])
    as_inches = read_bvh(path, scale=0.0254)
    assert as_inches.metadata["units"] == "inch" and as_inches.metadata["units_source"] == "argument"
    # Lengths are written to 8 decimals of the file unit here; read as inches they shrink by 0.45.
    assert np.abs(as_inches.skeleton.offsets - motion.skeleton.offsets * 0.45).max() \
        <= rounding_bound(motion.skeleton.offsets, 1e-8 * 0.0254)
    result = subprocess.run([sys.executable, "-m", "motion_tensor", "info", "--data", str(folder)],
                            cwd=Path(__file__).resolve().parents[2], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    row = next(line for line in result.stdout.splitlines() if line.startswith("02_01.bvh")).split()
    assert row[1] == "BVH" and row[-1] == "cmu" and 1.45 < float(row[-2]) < 1.9


def test_scale_and_fps_arguments_override(tmp_path):
    motion = read_bvh(write(tmp_path, WALKER), scale=0.001, fps=50)
    assert motion.fps == 50 and motion.metadata["frame_time"] == 0.04
    assert motion.metadata["units_source"] == "argument"
    assert np.allclose(motion.skeleton.offsets, WALKER_OFFSETS_CM * 0.001)
    with pytest.raises(MocapFormatError, match="scale"):
        read_bvh(write(tmp_path, WALKER), scale=-1)


# --------------------------------------------------------------------------- errors

def replace_line(text, number, new):
    lines = text.split("\n")
    lines[number - 1] = new
    return "\n".join(lines)


ERROR_CASES = {
    "empty": ("", 1, "empty file"),
    "whitespace only": ("  \n\n", 1, "empty file"),
    "no HIERARCHY": (WALKER.replace("HIERARCHY\n", ""), 1, "expected 'HIERARCHY'"),
    "no MOTION": (WALKER.split("MOTION")[0], 28, "missing MOTION"),
    "MOTION header without frames": (WALKER.split("Frames:")[0], 29, "Frames:"),
    "frame count not a number": (WALKER.replace("Frames:\t2", "Frames:\ttwo"), 30, "frame count"),
    "frame time missing": (WALKER.replace("Frame Time:\t0.04", "1 2 3"), 31, "Frame Time"),
    "truncated in the hierarchy": ("\n".join(WALKER.split("\n")[:14]), 14, "file ends inside"),
    "value missing on a frame": (replace_line(WALKER, 32, "1 90 2 10 20 30 5 -40 60 170 -80 200 15 25"),
                                 32, "has 14 values; expected 15"),
    "value too many on a frame": (replace_line(WALKER, 32, "1 90 2 10 20 30 5 -40 60 170 -80 200 15 25 -35 1"),
                                  32, "has 16 values; expected 15"),
    # the right number of values in all, one of them on the wrong line: a parser blind to line ends takes it
    "value moved to the next frame": (replace_line(replace_line(WALKER, 32, "1 90 2 10 20 30 5 -40 60 170 -80 200 15 25"),
                                                   33, "-35 -1 91 3 -10 -20 -30 45 40 -60 -170 80 -200 0 0 0"),
                                      32, "has 14 values; expected 15"),
    "not a number on a frame": (replace_line(WALKER, 32, "1 90 2 10 20 30 5 -40 x 170 -80 200 15 25 -35"),
                                32, "Spine Xrotation"),
    "not finite on a frame": (replace_line(WALKER, 32, "1 90 2 10 20 30 5 -40 60 170 -80 nan 15 25 -35"),
                              32, "Head Zrotation"),
    "offset not a number": (WALKER.replace("OFFSET 0 60 5", "OFFSET 0 6o 5"), 11, "OFFSET y value"),
    "unknown channel": (WALKER.replace("Yrotation Zrotation Xrotation", "Yrotation Wrotation Xrotation"),
                        9, "channel name"),
    "channel count not a number": (WALKER.replace("CHANNELS 3 Yrotation", "CHANNELS three Yrotation"),
                                   9, "channel count"),
    "missing brace": (WALKER.replace("JOINT Spine\n\t{", "JOINT Spine"), 7, "expected '{'"),
    "duplicate joint": (WALKER.replace("JOINT LeftLeg", "JOINT Spine"), 19, "duplicate joint"),
    "missing OFFSET": (WALKER.replace("\t\tOFFSET 0 10 0\n", ""), 17, "no OFFSET"),
    "second ROOT": (WALKER.replace("MOTION", "ROOT Other\n{\n}\nMOTION"), 29, "second ROOT"),
    "stray word": (WALKER.replace("\tJOINT Spine", "\tJIONT Spine"), 6, "JIONT"),
}


@pytest.mark.parametrize("case", sorted(ERROR_CASES))
def test_bad_files_raise_with_line_and_expectation(tmp_path, case):
    text, line, fragment = ERROR_CASES[case]
    path = write(tmp_path, text)
    with pytest.raises(MocapFormatError) as caught:
        read_bvh(path)
    error = caught.value
    assert isinstance(error, ValueError)
    assert error.path == str(path) and error.line == line, str(error)
    assert fragment in error.message
    assert str(error).startswith(f"{path}:{line}: ")


FIRST_FRAME = "1 90 2 10 20 30 5 -40 60 170 -80 200 15 25 -35"
LENIENT_CASES = {
    # name: (text, frames loaded, line of the warning, fragment of the warning)
    "cut off between frames": ("\n".join(WALKER.split("\n")[:32]), 1, 32, "ends after 1 of the 2"),
    "cut off mid-frame": (WALKER.rstrip("\n")[:-8], 1, 33, "frame 2 has 12 values"),
    "cut off inside a number": (WALKER.rstrip("\n")[:-1], 1, 33, "frame 2 has 14 values"),
    "garbage after the last frame": (WALKER + "<html>404</html>\n\x7f\n", 2, 34, "ignored the lines"),
    "a zero-filled end": (WALKER + "\0" * 300, 2, 34, "ignored the lines"),
    "zeros instead of the last frame": (WALKER[:WALKER.rindex("-1\t91")] + "\0" * 300, 1, 33,
                                        "frame 2 has 1 values"),
    "zero-filled lines at the end": (WALKER + "\0" * 30 + "\n" + "\0" * 30 + "\n", 2, 34,
                                     "ignored the lines"),
    "a frame more than declared": (WALKER + FIRST_FRAME + "\n", 2, 34, "ignored the lines"),
    "a bad last line": (replace_line(WALKER, 33, "-1 91 3 -10 -20 -30 45 40 x -170 80 -200 0 0 0"),
                        1, 33, "Spine Xrotation"),
    "garbage instead of the last frame": (replace_line(WALKER, 33, "}}}") + "junk\n", 1, 33,
                                          "frame 2 has 1 values"),
}


@pytest.mark.parametrize("case", sorted(LENIENT_CASES))
def test_damaged_ends_load_the_complete_frames_with_a_warning(tmp_path, case):
    text, n_frames, line, fragment = LENIENT_CASES[case]
    path = write(tmp_path, text)
    with pytest.warns(MocapFormatWarning) as caught:
        motion = read_bvh(path)
    assert motion.n_frames == n_frames
    warning = caught[0].message
    assert (warning.path, warning.line) == (str(path), line) and fragment in warning.message
    assert motion.metadata["warnings"] == [f"line {line}: {warning.message}"]
    # what an interface says of the file (issue 23 #2): how many of the declared frames it holds
    assert motion.metadata.get("truncated") == ({"kept": 1, "declared": 2} if n_frames < 2 else None)
    complete = read_bvh(write(tmp_path, WALKER, "complete.bvh"))
    assert np.array_equal(motion.rotations, complete.rotations[:n_frames])


def test_complete_files_give_no_warning(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        motion = read_bvh(write(tmp_path, WALKER + "\n\n  \n"))
    assert motion.n_frames == 2 and "warnings" not in motion.metadata


@pytest.mark.parametrize("text, line, fragment", [
    (replace_line(WALKER, 32, "1 2 3"), 32, "frame 1 has 3 values"),   # a complete frame follows
    ("\n".join(WALKER.split("\n")[:31]), 31, "before the first of the 2 frames"),
    (replace_line(WALKER, 32, "x") + FIRST_FRAME + "\n", 32, "frame 1 has 1 values"),
])
def test_a_bad_line_before_complete_frames_or_no_frame_at_all_is_refused(tmp_path, text, line,
                                                                          fragment):
    with pytest.raises(MocapFormatError) as caught:
        read_bvh(write(tmp_path, text))
    assert caught.value.line == line and fragment in caught.value.message


def test_a_wrong_frame_count_does_not_allocate_beyond_the_file(tmp_path):
    text = WALKER.replace("Frames:\t2", "Frames:\t999999999999999999")
    with pytest.warns(MocapFormatWarning, match="ends after 2 of the 999999999999999999"):
        assert read_bvh(write(tmp_path, text)).n_frames == 2


def test_binary_file_is_rejected(tmp_path):
    path = tmp_path / "clip.bvh"
    path.write_bytes(b"HIERARCHY\nROOT a\n\x00\x01\x02\xff" + bytes(range(256)))
    with pytest.raises(MocapFormatError, match="binary") as caught:
        read_bvh(path)
    assert caught.value.line == 3


def test_unreadable_paths_raise_mocap_format_error(tmp_path):
    for path, reason in ((tmp_path / "missing.bvh", "No such file"), (tmp_path, "Is a directory")):
        with pytest.raises(MocapFormatError, match=f"cannot read the BVH file: {reason}") as caught:
            read_bvh(path)
        assert caught.value.path == str(path)


def test_latin1_joint_name(tmp_path):
    path = tmp_path / "clip.bvh"
    path.write_bytes(WALKER.replace("LeftLeg", "Bein_l\xfc").encode("latin-1"))
    assert read_bvh(path).skeleton.names[3] == "Bein_l\xfc"


def mutations(data: bytes, rng: random.Random):
    """Truncations, byte flips, line drops and duplications, number mangling."""
    lines = data.split(b"\n")
    kind = rng.randrange(5)
    if kind == 0:
        return data[:rng.randrange(len(data))]
    if kind == 1:
        flipped = bytearray(data)
        for _ in range(rng.randint(1, 4)):
            flipped[rng.randrange(len(flipped))] = rng.randrange(256)
        return bytes(flipped)
    index = rng.randrange(len(lines))
    if kind == 2:
        return b"\n".join(lines[:index] + lines[index + 1:])
    if kind == 3:
        return b"\n".join(lines[:index + 1] + lines[index:])
    words = lines[index].split(b" ")
    spot = rng.randrange(len(words))
    words[spot] = rng.choice([b"", b"1e999", b"-", b"1.2.3", b"nan", b"0x1F", b"12,5", words[spot] * 2])
    lines[index] = b" ".join(words)
    return b"\n".join(lines)


def test_mutated_files_raise_only_mocap_format_errors(tmp_path):
    """Seeded mutations of a written clip: a loader either reads them or raises MocapFormatError."""
    source = tmp_path / "source.bvh"
    save_bvh(human_motion(n_frames=12, animated_offsets=True), source)
    data, rng = source.read_bytes(), random.Random(2)
    target, outcomes = tmp_path / "mutated.bvh", {"read": 0, "read with a warning": 0, "rejected": 0}
    for _ in range(600):
        target.write_bytes(mutations(data, rng))
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", MocapFormatWarning)
                motion = read_bvh(target)
            outcomes["read with a warning" if caught else "read"] += 1
            assert bool(caught) == ("warnings" in motion.metadata)
        except MocapFormatError as error:
            assert error.path == str(target) and error.line is not None, str(error)
            outcomes["rejected"] += 1
    assert min(outcomes.values()) > 10 and outcomes["rejected"] > 200, outcomes


# --------------------------------------------------------------------------- writing

def test_synthetic_round_trip(tmp_path):
    motion = human_motion()
    again = read_bvh(save(motion, tmp_path / "synthetic.bvh"))
    assert again.skeleton.names == motion.skeleton.names
    assert again.metadata["units"] == "m"
    assert again.fps == pytest.approx(120.0, rel=4 * EPS)  # 1 / repr(1 / 120): two roundings
    assert same_positions_error(motion, again) <= written_bound(motion)
    assert again.offsets is None
    assert np.allclose(again.skeleton.end_sites[3], [0, 0.15, 0])
    for joint, tip in motion.end_site_positions().items():
        assert np.abs(again.end_site_positions()[joint] - tip).max() <= written_bound(motion)
    # the leaf r_knee had no end site: it gets one on the joint, as BVH requires a tip per leaf
    assert sorted(again.skeleton.end_sites) == [3, 6, 8]
    assert np.all(again.skeleton.end_sites[8] == 0)


def test_animated_offsets_round_trip_through_position_channels(tmp_path):
    motion = human_motion(animated_offsets=True)
    again = read_bvh(save(motion, tmp_path / "stretchy.bvh"))
    assert all(c[:3] == ("Xposition", "Yposition", "Zposition") for c in again.skeleton.channels)
    assert np.abs(again.offsets[:, 1:] - motion.offsets[:, 1:]).max() \
        <= rounding_bound(motion.offsets, 1e-9)
    assert same_positions_error(motion, again) <= written_bound(motion)


def test_channel_orders_are_kept_and_leaves_get_end_sites(tmp_path):
    walker = read_bvh(write(tmp_path, WALKER))
    path = save(walker, tmp_path / "again.bvh")
    again = read_bvh(path)
    assert again.skeleton.channels == walker.skeleton.channels
    assert same_positions_error(walker, again) <= written_bound(walker)

    leafless = Skeleton(names=["root", "tip"], parents=[-1, 0], offsets=[[0, 1, 0], [0, 0.7, 0]])
    still = Motion(leafless, 30, [[0, 1, 0]], np.tile([1.0, 0, 0, 0], (1, 2, 1)))
    text = (tmp_path / "leaf.bvh")
    save_bvh(still, text)
    assert "End Site" in text.read_text()
    assert read_bvh(text).skeleton.end_sites.keys() == {1}


def test_centimetre_output_and_names_with_spaces(tmp_path):
    motion = human_motion()
    spaced = Skeleton(names=[n.replace("_", " ") for n in motion.skeleton.names],
                      parents=motion.skeleton.parents, offsets=motion.skeleton.offsets)
    motion = motion.copy(skeleton=spaced)
    path = save(motion, tmp_path / "cm.bvh", scale=0.01)
    assert "OFFSET 0.0000000 95.0000000 0.0000000" in path.read_text()
    again = read_bvh(path)
    assert again.metadata["units"] == "cm"
    assert again.skeleton.names[4] == "l_hip"
    assert float(np.abs(again.positions() - motion.positions()).max()) <= written_bound(motion, 0.01)


def test_breadth_first_skeleton_is_written_depth_first(tmp_path):
    skeleton = Skeleton(names=["root", "a", "b", "a1", "b1"], parents=[-1, 0, 0, 1, 2],
                        offsets=[[0, 1, 0], [0.2, 0, 0], [-0.2, 0, 0], [0, 0.5, 0], [0, 0.5, 0]])
    rng = np.random.default_rng(3)
    motion = Motion(skeleton, 30, rng.normal(size=(5, 3)), rot.quat_normalize(rng.normal(size=(5, 5, 4))))
    again = read_bvh(save(motion, tmp_path / "bfs.bvh"), scale=1.0)
    assert again.skeleton.names == ("root", "a", "a1", "b", "b1")
    assert same_positions_error(motion, again) <= written_bound(motion)


@pytest.mark.parametrize("seed", range(4))
def test_random_skeletons_with_any_channels_round_trip(tmp_path, seed):
    """Joints with 0-3 rotation channels in any order, some with positions, any tree shape."""
    rng = np.random.default_rng(seed)
    n_joints, n_frames = 14, 25
    channels = []
    for joint in range(n_joints):
        axes = "".join(rng.permutation(list("XYZ"))[:rng.integers(0, 4)])
        positions = ("Xposition", "Yposition", "Zposition") if joint == 0 or rng.random() < 0.2 else ()
        channels.append(positions + tuple(f"{axis}rotation" for axis in axes))
    skeleton = Skeleton(names=[f"joint {j}" for j in range(n_joints)],
                        parents=[-1] + [int(rng.integers(0, j)) for j in range(1, n_joints)],
                        offsets=rng.normal(scale=0.3, size=(n_joints, 3)), channels=channels)
    motion = Motion(skeleton, 60, rng.normal(size=(n_frames, 3)),
                    rot.quat_normalize(rng.normal(size=(n_frames, n_joints, 4))),
                    offsets=skeleton.offsets + rng.normal(scale=0.05, size=(n_frames, n_joints, 3)))
    again = read_bvh(save(motion, tmp_path / "random.bvh"), scale=1.0)
    names = [name.replace(" ", "_") for name in skeleton.names]
    index = [again.skeleton.names.index(name) for name in names]
    assert float(np.abs(again.positions()[:, index] - motion.positions()).max()) \
        <= written_bound(motion)
    for joint, new in enumerate(index):
        kept = [c for c in channels[joint] if c.endswith("rotation")]
        assert list(again.skeleton.rotation_channels(new)[:len(kept)]) == kept


def test_a_clip_without_frames_is_refused_by_name(tmp_path):
    """'Frames: 0' (issue 23 #1): no clip to key, time-warp or model; refused with its file and line,
    and never written."""
    path = save(human_motion()[:1], tmp_path / "empty.bvh")
    text = path.read_text()
    header, frames = text.split("Frames: 1")
    path.write_text(header + "Frames: 0\n" + frames.split("\n", 2)[1] + "\n")
    frames_line = header.count("\n") + 1
    with pytest.raises(MocapFormatError, match=rf"empty\.bvh:{frames_line}: the file has no frames") as refused:
        load(path)
    assert refused.value.path == str(path) and refused.value.line == frames_line
    with pytest.raises(MotionTensorError, match="has no frames"):
        save(human_motion()[0:0], tmp_path / "none.bvh")
    assert not (tmp_path / "none.bvh").exists()


def test_failed_write_leaves_the_old_file(tmp_path):
    path = save(human_motion(), tmp_path / "kept.bvh")
    before = path.read_bytes()
    broken = human_motion()
    broken.rotations[3, 2, 0] = np.nan
    with pytest.raises(MotionTensorError, match="non-finite"):
        save_bvh(broken, path)
    assert path.read_bytes() == before
    assert os.listdir(tmp_path) == ["kept.bvh"]


def test_static_joints_get_no_rotation_channels_unless_they_rotate(tmp_path):
    motion = human_motion(n_frames=6)
    channels = [("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")] \
        + [("Xrotation",)] * 8
    channels[4] = ()        # l_hip: no channels, identity throughout
    channels[7] = ()        # r_hip: no channels, but the motion rotates it
    skeleton = Skeleton(names=motion.skeleton.names, parents=motion.skeleton.parents,
                        offsets=motion.skeleton.offsets, channels=channels,
                        end_sites=motion.skeleton.end_sites)
    rotations = motion.rotations.copy()
    rotations[:, 4] = rot.IDENTITY
    motion = motion.copy(skeleton=skeleton, rotations=rotations)
    again = read_bvh(save(motion, tmp_path / "static.bvh"))
    assert again.skeleton.channels[again.skeleton.index("l_hip")] == ()
    assert again.skeleton.rotation_channels(again.skeleton.index("r_hip")) == (
        "Zrotation", "Xrotation", "Yrotation")
    assert same_positions_error(motion, again) <= written_bound(motion)


def test_the_path_is_used_as_given_and_write_errors_name_it(tmp_path):
    bare = save(human_motion(n_frames=2), tmp_path / "take")
    assert os.listdir(tmp_path) == ["take"] and read_bvh(bare).n_frames == 2
    target = tmp_path / "missing" / "take.bvh"
    with pytest.raises(FileWriteError, match=f"cannot write {target}: the folder "):
        save_bvh(human_motion(n_frames=2), target)
    target = tmp_path / "take" / "again.bvh"
    with pytest.raises(FileWriteError, match=f"{tmp_path / 'take'} is a file, not a folder"):
        save_bvh(human_motion(n_frames=2), target)
    assert os.listdir(tmp_path) == ["take"]


# --------------------------------------------------------------------------- real clips

def real_bvh_files(mocap_dir):
    files = sorted(mocap_dir.rglob("*.bvh"))
    assert files, f"no .bvh files under {mocap_dir}"
    return files


def test_every_real_bvh_reads_with_manifest_frames_and_human_size(mocap_dir, manifest):
    frames = {row["path"]: int(row["frames"]) for row in manifest if row["format"] == "BVH"}
    for path in real_bvh_files(mocap_dir):
        motion = read_bvh(path)
        assert motion.n_frames == frames[path.relative_to(mocap_dir).as_posix()], path
        height = float(np.max(np.ptp(motion.positions()[0], axis=0)))
        assert 1.3 < height < 2.0, (path, height, motion.metadata)


def test_every_real_bvh_round_trips(mocap_dir, tmp_path):
    errors = {}
    for path in real_bvh_files(mocap_dir):
        motion = read_bvh(path)
        again = read_bvh(save(motion, tmp_path / path.name))
        assert again.skeleton.names == motion.skeleton.names
        assert again.skeleton.channels == motion.skeleton.channels
        assert again.metadata["units"] == "m"
        errors[path.name] = (same_positions_error(motion, again), written_bound(motion))
    assert all(error <= bound for error, bound in errors.values()), errors


def test_real_bvh_matches_scipy_reference(mocap_dir):
    """One real file per channel convention, a frame checked joint by joint against scipy."""
    for path in real_bvh_files(mocap_dir):
        motion = read_bvh(path)
        skel = motion.skeleton
        orders = ["".join(c[0] for c in skel.rotation_channels(j)) for j in range(skel.n_joints)]
        text = path.read_text(encoding="latin-1").replace("\r\n", "\n")
        frame = motion.n_frames // 2
        values = frame_rows(text)[frame]
        scale = motion.metadata["scale"]
        expected = reference_positions(values, orders, skel.parents, skel.offsets / scale)
        assert np.allclose(motion.positions()[frame], expected * scale, rtol=0,
                           atol=kinematics_tolerance(motion)), path


AMC_CLIPS = [
    "hdm05/cut_amc/hopBothLegs1hops/HDM_bd_hopBothLegs1hops_003_120.amc",
    "hdm05/cut_amc/lieDownFloor/HDM_bk_lieDownFloor_005_120.amc",
    "hdm05/cut_amc/throwBasketball/HDM_bk_throwBasketball_006_120.amc",
    "hdm05/cut_amc/squat1Reps/HDM_dg_squat1Reps_025_120.amc",
    "hdm05/cut_amc/jogLeftCircle4StepsRstart/HDM_mm_jogLeftCircle4StepsRstart_011_120.amc",
    "hdm05/cut_amc/rotateArmsBothBackward1Reps/HDM_tr_rotateArmsBothBackward1Reps_014_120.amc",
    "cmu_asfamc/02/02_03.amc",
    "cmu_asfamc/03/03_01.amc",
]


def test_amc_clips_round_trip_through_bvh(mocap_dir, tmp_path):
    """ASF axis frames and DOF-less bones survive: same names, positions and end sites.

    At least one clip of every ASF skeleton in the data (all 150 clips take ~10 s; the
    skeleton's axis frames and DOF layout are what the export has to get right)."""
    errors, skeletons = {}, set()
    for clip in AMC_CLIPS:
        motion = load(mocap_dir / clip)
        skeletons.add(Path(motion.metadata["skeleton_source"]).resolve())
        again = read_bvh(save(motion, tmp_path / f"{motion.name}.bvh"))
        assert again.skeleton.names == motion.skeleton.names, clip
        assert again.metadata["units"] == "m" and again.fps == pytest.approx(motion.fps)
        assert np.abs(again.skeleton.offsets - motion.skeleton.offsets).max() \
            <= rounding_bound(motion.skeleton.offsets, 1e-9)
        for joint, tip in motion.end_site_positions().items():
            assert np.abs(again.end_site_positions()[joint] - tip).max() <= written_bound(motion), \
                (clip, joint)
        errors[clip] = (same_positions_error(motion, again), written_bound(motion))
    assert skeletons == {p.resolve() for p in mocap_dir.rglob("*.asf")}
    assert all(error <= bound for error, bound in errors.values()), errors


def test_exported_hdm05_clip_keeps_the_rotating_joints_of_its_amc(mocap_dir, tmp_path):
    """Issue 17 #15: the export must not give lhipjoint/rhipjoint rotations (127 vs 119 DOFs)."""
    motion = load(mocap_dir / AMC_CLIPS[0])
    again = read_bvh(save(motion, tmp_path / "hop.bvh"))
    source, exported = motion.skeleton, again.skeleton
    assert source.layout_differences(exported) == []
    for hip in ("lhipjoint", "rhipjoint"):
        assert source.channels[source.index(hip)] == exported.channels[exported.index(hip)] == ()
    assert 4 * len(exported.rotating_joints()) + 3 == 4 * len(source.rotating_joints()) + 3 == 119
    assert same_positions_error(motion, again) <= written_bound(motion)
