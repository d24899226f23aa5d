"""Loading speed and forward-kinematics speed on the real clips.

Targets (issue 2): loading every clip of ``MOTION_TENSOR_DATA`` takes at most
5 s in total, and ``Motion.positions()`` for 3000 frames × 31 joints at most
5 ms (medians); where reading a 3000-frame, 31-joint BVH file spends its time
(issue 12 §6, against numpy's text parser and the Euler conversion alone).  Issue 12 §4: reading a 100 000-frame BVH file (a real HDM05
clip tiled and written by ``save_bvh``) peaks at no more than 3× its key
data (frames × channels × 8 bytes), measured with :mod:`tracemalloc` (which
sees numpy's buffers), the returned motion included.  Peers measured in the
same run:

- AMC parsing: the precise line-by-line scan of our own reader (the classic
  per-line approach of most AMC readers), against the vectorised parse.
- Forward kinematics: a per-joint recursion with
  :class:`scipy.spatial.transform.Rotation` objects, vectorised over frames.

Usage::

    python benchmarks/io.py [--repeats 5] [--memory-frames 100000] [--memory-only | --bvh-only]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

REPO_ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO_ROOT))

import motion_tensor as mt  # noqa: E402  (the repository root is put on the path first)
from motion_tensor.formats import clip_paths  # noqa: E402
from motion_tensor.formats.asf_amc.amc import (  # noqa: E402
    _frames_scan, _frames_uniform, _Layout, _read_header)
from motion_tensor.formats.asf_amc.text import read_lines  # noqa: E402
from motion_tensor.stopwatch import median_times  # noqa: E402
from motion_tensor.rotations import euler_to_quat, make_continuous, to_scipy  # noqa: E402

LOAD_TARGET_S = 5.0
POSITIONS_TARGET_MS = 5.0
MEMORY_TARGET_RATIO = 3.0


def amc_frame_parsers(paths: list[Path], skeletons: dict) -> tuple:
    """Callables parsing the frames of every AMC file with the vectorised parse and with the scan."""
    prepared = []
    for path in paths:
        lines = read_lines(path, "AMC")
        while not lines[-1]:
            lines.pop()
        _, first = _read_header(lines, path)
        prepared.append((path, lines, first, _Layout.of(skeletons[path])))

    def uniform():
        for _, lines, first, layout in prepared:
            assert _frames_uniform(lines, first, layout) is not None

    def scan():
        for path, lines, first, layout in prepared:
            _frames_scan(lines, first, layout, path)

    return uniform, scan


def scipy_positions(motion: mt.Motion) -> np.ndarray:
    """World joint origins by per-joint recursion with scipy Rotation objects (the peer)."""
    skeleton = motion.skeleton
    n_frames = motion.n_frames
    world = [None] * skeleton.n_joints
    positions = np.empty((n_frames, skeleton.n_joints, 3))
    for joint in range(skeleton.n_joints):
        local = to_scipy(motion.rotations[:, joint])
        parent = skeleton.parents[joint]
        if parent < 0:
            world[joint] = local
            positions[:, joint] = motion.root_translation
        else:
            world[joint] = world[parent] * local
            positions[:, joint] = positions[:, parent] + world[parent].apply(skeleton.offsets[joint])
    return positions


def long_motion(clips: list[mt.Motion], n_frames: int) -> mt.Motion:
    """``n_frames`` real frames: consecutive clips of one HDM05 skeleton, concatenated."""
    skeleton = clips[0].skeleton
    same = [m for m in clips if m.skeleton is skeleton]
    rotations = np.concatenate([m.rotations for m in same])
    translation = np.concatenate([m.root_translation for m in same])
    if len(rotations) < n_frames:
        raise SystemExit(f"only {len(rotations)} frames of one skeleton; need {n_frames}")
    return mt.Motion(skeleton, fps=120, root_translation=translation[:n_frames],
                     rotations=rotations[:n_frames], name=f"{len(same)} clips concatenated")


def tiled_motion(clip: mt.Motion, n_frames: int) -> mt.Motion:
    """``clip`` repeated until it has ``n_frames`` frames."""
    repeats = -(-n_frames // clip.n_frames)
    return mt.Motion(clip.skeleton, fps=clip.fps,
                     root_translation=np.tile(clip.root_translation, (repeats, 1))[:n_frames],
                     rotations=np.tile(clip.rotations, (repeats, 1, 1))[:n_frames],
                     name=f"{clip.name} tiled")


def bvh_read_breakdown(clips: list[mt.Motion], repeats: int) -> None:
    """Where ``read_bvh`` of a 3000-frame, 31-joint file spends its time (issue 12 §6).

    Peers in the same run: numpy's C text parser (``loadtxt``) on the file's
    frame lines alone, which is the floor of any numpy-based reader (numpy's
    other parsers of the same text, ``fromstring`` and ``float`` of the
    split words, beside it), the Euler-to-quaternion conversion of the parsed
    values alone, and scipy's conversion of the same angles.
    """
    from motion_tensor.formats.bvh.read import _channels_to_motion, _Hierarchy
    from motion_tensor.formats.bvh.write import _export_channels
    motion = long_motion([m for m in clips if m.labels.get("dataset") == "HDM05"], 3000)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "long.bvh"
        mt.save_bvh(motion, path)
        text = path.read_text()
        read, cpu_read = median_times(lambda: mt.read_bvh(path), repeats)
        rotations = mt.read_bvh(path).rotations
    lines = text[text.index("Frame Time"):].split("\n")[1:]
    values = np.loadtxt(lines, comments=None, ndmin=2)
    parse, cpu_parse = median_times(lambda: np.loadtxt(lines, comments=None, ndmin=2), repeats)
    skeleton = motion.skeleton  # in depth-first order, so its channels are the file's
    hierarchy = _Hierarchy(names=list(skeleton.names), parents=skeleton.parents.tolist(),
                           offsets=skeleton.offsets.tolist(), channels=_export_channels(motion))
    convert, cpu_convert = median_times(
        lambda: _channels_to_motion(hierarchy, values, skeleton.offsets, 1.0), repeats)
    frame_block = "\n".join(lines).encode("ascii")
    _, cpu_fromstring = median_times(lambda: np.fromstring(frame_block, sep=" "), repeats)
    _, cpu_split = median_times(lambda: np.array(frame_block.split(), dtype=float), repeats)
    angles = values[:, 3:].reshape(len(values), -1, 3)
    _, cpu_euler = median_times(lambda: euler_to_quat(angles, "ZXY", degrees=True), repeats)
    _, cpu_scipy_euler = median_times(
        lambda: Rotation.from_euler("ZXY", angles.reshape(-1, 3), degrees=True).as_quat(), repeats)
    # Shares of CPU time: on a shared machine the wall clock also counts waiting for a core.
    print(f"read_bvh {values.shape[0]} x {skeleton.n_joints} ({values.shape[1]} channels) "
          f"{1e3 * read:8.1f} ms ({1e3 * cpu_read:.1f} ms CPU): numbers alone (numpy loadtxt) "
          f"{1e3 * cpu_parse:.1f} ms CPU = {100 * cpu_parse / cpu_read:.0f} %, Euler -> "
          f"quaternions alone {1e3 * cpu_convert:.1f} ms CPU = {100 * cpu_convert / cpu_read:.0f} %,"
          f" the rest {100 * (1 - (cpu_parse + cpu_convert) / cpu_read):.0f} %")
    print(f"  the frame lines' numbers alone: numpy loadtxt {1e3 * cpu_parse:.1f} ms CPU (what read_bvh "
          f"uses: it also checks every line's count), np.fromstring(sep=' ') {1e3 * cpu_fromstring:.1f}"
          f" ms CPU, np.array(split(), float) {1e3 * cpu_split:.1f} ms CPU")
    print(f"  euler_to_quat of its {angles.shape[0] * angles.shape[1]} joint rotations (ZXY) "
          f"{1e3 * cpu_euler:.1f} ms CPU; scipy Rotation.from_euler {1e3 * cpu_scipy_euler:.1f} ms CPU:"
          f" x{cpu_scipy_euler / cpu_euler:.1f}")
    _, cpu_continuous = median_times(lambda: make_continuous(rotations), repeats)
    print(f"  make_continuous of the read rotations (the Blender bridge's, before keying) "
          f"{1e3 * cpu_continuous:.1f} ms CPU")


def bvh_read_memory(data: Path, n_frames: int) -> None:
    """Peak memory of ``read_bvh`` on a long file our exporter wrote, against its key data."""
    clip = mt.load(data / "hdm05/cut_amc/squat1Reps/HDM_bd_squat1Reps_001_120.amc")
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "long.bvh"
        long = tiled_motion(clip, n_frames)
        mt.save_bvh(long, path)
        del long
        size = path.stat().st_size
        tracemalloc.start()
        start = time.perf_counter()
        motion = mt.read_bvh(path)
        elapsed = time.perf_counter() - start
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    channels = sum(len(c) for c in motion.skeleton.channels)
    key = motion.n_frames * channels * 8
    ratio = peak / key
    print(f"read_bvh {motion.n_frames} frames x {channels} channels ({size / 1e6:.0f} MB file, key "
          f"data {key / 1e6:.1f} MB): peak {peak / 1e6:.1f} MB = {ratio:.2f}x key data, target "
          f"<= {MEMORY_TARGET_RATIO:g}x: {'met' if ratio <= MEMORY_TARGET_RATIO else 'MISSED'} "
          f"(read in {elapsed:.2f} s under tracemalloc)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--data", default=os.environ.get("MOTION_TENSOR_DATA",
                                                         REPO_ROOT.parent / "shared" / "mocap"))
    parser.add_argument("--memory-frames", type=int, default=100_000)
    parser.add_argument("--memory-only", action="store_true",
                        help="only the peak memory of reading a long BVH file")
    parser.add_argument("--bvh-only", action="store_true",
                        help="only where reading a 3000-frame BVH file spends its time")
    args = parser.parse_args(argv)
    data = Path(args.data)
    if args.memory_only:
        bvh_read_memory(data, args.memory_frames)
        return 0
    if args.bvh_only:
        bvh_read_breakdown(mt.load_many(data), args.repeats)
        return 0
    paths = clip_paths(data)
    amc = [p for p in paths if p.suffix.lower() == ".amc"]
    bvh = [p for p in paths if p.suffix.lower() == ".bvh"]

    clips = mt.load_many(data)  # warm the file cache and the imports
    frames = sum(m.n_frames for m in clips)
    load_all, cpu_load_all = median_times(lambda: mt.load_many(data), args.repeats)
    load_amc, cpu_load_amc = median_times(lambda: mt.load_many(amc), args.repeats)
    load_bvh, cpu_load_bvh = median_times(lambda: mt.load_many(bvh), args.repeats)
    skeletons = {Path(m.source): m.skeleton for m in clips if m.source.endswith(".amc")}
    uniform, scan = amc_frame_parsers(amc, skeletons)
    parse_uniform, cpu_parse_uniform = median_times(uniform, args.repeats)
    parse_scan, cpu_parse_scan = median_times(scan, max(1, args.repeats // 2))

    hdm = [m for m in clips if m.labels.get("dataset") == "HDM05"]
    motion = long_motion(hdm, 3000)
    np.testing.assert_allclose(motion.positions(), scipy_positions(motion), atol=1e-9)
    positions, cpu_positions = median_times(motion.positions, 20 * args.repeats)
    peer, cpu_peer = median_times(lambda: scipy_positions(motion), args.repeats)

    print(f"data: {data} ({len(amc)} AMC + {len(bvh)} BVH clips, {frames} frames); "
          f"medians of {args.repeats} runs, wall clock (CPU time)")
    print(f"load_many(all clips)      {load_all:8.3f} s  ({cpu_load_all:.3f} s CPU)   target <= "
          f"{LOAD_TARGET_S:g} s: {'met' if load_all <= LOAD_TARGET_S else 'MISSED'}")
    print(f"  AMC clips only          {load_amc:8.3f} s  ({cpu_load_amc:.3f} s CPU)")
    print(f"  BVH clips only          {load_bvh:8.3f} s  ({cpu_load_bvh:.3f} s CPU)")
    print(f"AMC frames, vectorised    {parse_uniform:8.3f} s  ({cpu_parse_uniform:.3f} s CPU)   "
          f"line-by-line scan {parse_scan:.3f} s ({cpu_parse_scan:.3f} s CPU): "
          f"x{parse_scan / parse_uniform:.1f}")
    print(f"positions() 3000 x {motion.skeleton.n_joints}      {1e3 * positions:8.3f} ms "
          f"({1e3 * cpu_positions:.3f} ms CPU)   target <= {POSITIONS_TARGET_MS:g} ms: "
          f"{'met' if 1e3 * positions <= POSITIONS_TARGET_MS else 'MISSED'}; "
          f"scipy recursion {1e3 * peer:.1f} ms ({1e3 * cpu_peer:.1f} ms CPU): "
          f"x{peer / positions:.1f}")
    bvh_read_breakdown(clips, args.repeats)
    bvh_read_memory(data, args.memory_frames)
    return 0


if __name__ == "__main__":
    sys.exit(main())
