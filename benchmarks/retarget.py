"""Retargeting between real rigs: limb directions, hip heights and speed.

Targets (issue 14 §1): per frame, the world direction of thigh, shank, upper
arm and forearm on the target differs from the source's by a median <= 5 deg
and a 95th percentile <= 12 deg; the hip height ratio equals the leg-length
ratio within 5 %.  Rigs from ``MOTION_TENSOR_DATA``: HDM05's ASF (actor bd,
grabHighR take 1), the Mixamo-named ``bvh_fixtures/bvh-python/test_freebvh.bvh``,
the Character Creator rig of ``cmu_bvh_iclone`` and PyMO's
``AV_8Walk_Meredith_HVHA_Rep1.bvh``; every rig's own clip goes onto every other
rig, and HDM05's clip there and back.  Timed in the same run: retargeting
64 frames (map given, plan cached, as the live path calls it), the bone map
itself, and forward kinematics of the same 64 frames for scale.

Feet (issue 22 §2): CMU subject 02's walks (02_01, 02_02), jumps (02_04) and
run (02_03) onto the Mixamo-named, HDM05 and PyMO rigs with ``fix_feet=True``,
measured on the source's own floor (``find_floor``) and on that floor carried
onto the target: contact overlap (IoU) with the source's contacts >= 0.8,
contacts as ``toe_contacts`` sees them (lowest toe < 3 cm up and < 0.5 m/s,
scaled by the leg-length ratio); lowest toe >= -1 cm (scaled); toe speed near
the floor <= 1.2x the source's (scaled).

Usage::

    python benchmarks/retarget.py [--repeats 15]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from common import data_dir, median_seconds  # noqa: E402  (this checkout's core on the path)

from motion_tensor.formats import load  # noqa: E402
from motion_tensor.physics.landmarks import find_landmarks  # noqa: E402
from motion_tensor.physics.contacts import find_floor  # noqa: E402
from motion_tensor.quality import motion_quality, toe_contacts  # noqa: E402
from motion_tensor.retarget import bone_map, floor_on_target, leg_length, retarget  # noqa: E402

RIGS = {
    "HDM05": "hdm05/cut_amc/grabHighR/HDM_bd_grabHighR_001_120.amc",
    "Mixamo": "bvh_fixtures/bvh-python/test_freebvh.bvh",
    "CC": "cmu_bvh_iclone/007_01.bvh",
    "PyMO": "bvh_fixtures/pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh",
}
FEET_CLIPS = ("02_01", "02_02", "02_04", "02_03")
FEET_RIGS = ("Mixamo", "HDM05", "PyMO")
LIMBS = {"thigh": ("hip", "knee"), "shank": ("knee", "ankle"),
         "upper arm": ("shoulder", "elbow"), "forearm": ("elbow", "wrist")}


def limb_directions(motion) -> dict[str, np.ndarray]:
    joints = find_landmarks(motion.skeleton).joints()
    positions = motion.positions()
    out = {}
    for limb, (a, b) in LIMBS.items():
        for side in ("left", "right"):
            v = positions[:, joints[f"{side}_{b}"]] - positions[:, joints[f"{side}_{a}"]]
            out.setdefault(limb, []).append(v / np.linalg.norm(v, axis=-1, keepdims=True))
    return {limb: np.concatenate(sides) for limb, sides in out.items()}


def angles(a, b) -> dict[str, np.ndarray]:
    da, db = limb_directions(a), limb_directions(b)
    return {limb: np.degrees(np.arctan2(np.linalg.norm(np.cross(da[limb], db[limb]), axis=-1),
                                        np.sum(da[limb] * db[limb], axis=-1))) for limb in da}


def hip_height(motion) -> float:
    joints = find_landmarks(motion.skeleton).joints()
    up = "xyz".index(motion.skeleton.up_axis)
    return float(np.median(motion.positions()[:, [joints["left_hip"], joints["right_hip"]], up]))


def feet_table(data: Path, clips) -> None:
    print(f"{'fix_feet: clip -> rig':<24}{'IoU plain':>10}{'IoU fixed':>10}"
          f"{'lowest toe cm':>16}{'toe m/s':>16}{'limit':>7}")
    worst = 1.0
    for name in FEET_CLIPS:
        walk = load(data / "cmu_asfamc" / "02" / f"{name}.amc")
        floor = find_floor(walk)
        source, source_contacts = motion_quality(walk, floor), toe_contacts(walk, floor)
        for rig_name in FEET_RIGS:
            rig = clips[rig_name].skeleton
            plain, fixed = retarget(walk, rig), retarget(walk, rig, fix_feet=True)
            ratio = fixed.metadata["leg_length_ratio"]
            on_target = floor_on_target(floor, walk, fixed)
            overlaps = []
            for motion in (plain, fixed):
                contacts = toe_contacts(motion, on_target, scale=ratio)
                overlaps.append((contacts & source_contacts).sum()
                                / max(1, (contacts | source_contacts).sum()))
            if name != "02_03":
                worst = min(worst, overlaps[1])
            before, after = motion_quality(plain, on_target), motion_quality(fixed, on_target)
            print(f"{name + ' -> ' + rig_name:<24}{overlaps[0]:10.2f}{overlaps[1]:10.2f}"
                  f"{100 * before.min_toe_height / ratio:8.1f} -> {100 * after.min_toe_height / ratio:<4.1f}"
                  f"{before.toe_speed_low:8.2f} -> {after.toe_speed_low:<4.2f}"
                  f"{1.2 * source.toe_speed_low * ratio:7.2f}")
    print(f"\nworst contact IoU with fix_feet on the walks and jumps: {worst:.2f} (target >= 0.8)\n")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args(argv)
    data = data_dir()
    if not (data / RIGS["HDM05"]).is_file():
        print(f"no clips under {data}: set MOTION_TENSOR_DATA")
        return 1
    clips = {name: load(data / path) for name, path in RIGS.items()}
    header = "".join(f"{limb + ' med/p95':>18}" for limb in LIMBS)
    print(f"{'clip -> rig':<24}{header}{'hip h ratio':>12}{'leg ratio':>10}")
    worst = 0.0
    cases = [(a, b) for a in clips for b in clips if a != b] + \
        [("HDM05", f"{b} -> HDM05") for b in clips if b != "HDM05"]
    for source, target in cases:
        clip = clips[source]
        if target.endswith("-> HDM05"):
            via = target.split()[0]
            result = retarget(retarget(clip, clips[via].skeleton), clip.skeleton)
        else:
            result = retarget(clip, clips[target].skeleton)
        errors = angles(clip, result)
        worst = max(worst, max(np.percentile(e, 95) for e in errors.values()))
        cells = "".join(f"{np.median(e):9.2f}/{np.percentile(e, 95):<8.2f}"
                        for e in errors.values())
        ratio = leg_length(result.skeleton) / leg_length(clip.skeleton)
        print(f"{source + ' -> ' + target:<24}{cells}{hip_height(result) / hip_height(clip):12.3f}"
              f"{ratio:10.3f}")
    print(f"\nworst 95th percentile: {worst:.2f} deg (target <= 12)\n")
    feet_table(data, clips)

    clip, rig = clips["HDM05"][:64], clips["CC"].skeleton
    mapping = bone_map(clip.skeleton, rig)
    timed = {
        f"retarget 64 frames onto the {rig.n_joints}-joint CC rig (map given)":
            lambda: retarget(clip, rig, mapping),
        "bone_map HDM05 -> CC": lambda: bone_map(clip.skeleton, rig),
        "peer: forward kinematics of the 64 frames": lambda: (clip.positions(),
                                                             clip.world_rotations()),
    }
    print(f"{'timed (median of ' + str(args.repeats) + ')':<62} {'wall ms':>8} {'cpu ms':>8}")
    for name, function in timed.items():
        wall, cpu, _ = median_seconds(function, args.repeats)
        print(f"{name:<62} {1e3 * wall:8.2f} {1e3 * cpu:8.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
