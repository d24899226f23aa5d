"""Joints that spin in blends (issue 21 §3): the pops of blends against their source clips.

For each shared model (hopBothLegs1hops + throwBasketball, grabHighR +
depositFloorR; takes 1-3, ``MotionModel(build_tensor(clips, fill="impute"))``)
prints, at the tensor's 30 Hz:

- the source clips (glitches repaired, resampled to 30 Hz, unwarped): the
  largest and the 99th percentile of the frame-to-frame local rotation change,
  and the worst clip's values, which are the targets' bounds;
- every 50/50 actor blend, every 50/50 style blend, each style alone and the
  default weights: their max pop and p99 pop, against 1.2x the fastest source
  clip and the worst source clip's p99 (a failing synthesis is named);
- E_total of the full model and at truncated ranks;
- the build time of the 30 clips (issue 21: at most 20 % more than before).

The pops are :func:`motion_tensor.motion_quality`'s when it exists, else the
same frame-to-frame angle computed here.

Usage::

    python benchmarks/signs.py [--data ../shared/mocap]
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

import numpy as np

REPO_ROOT = Path(__file__).resolve().parent.parent
MODELS = {"hop+throw": ("hopBothLegs1hops", "throwBasketball"),
          "grab+deposit": ("grabHighR", "depositFloorR")}
TRUNCATIONS = ({"frame": 20}, {"dof": 30}, {"actor": 3}, {"actor": 3, "repetition": 2})


def pops(motion) -> tuple[float, float]:
    """Max and 99th-percentile frame-to-frame local rotation change (degrees per frame)."""
    import motion_tensor as mt
    if hasattr(mt, "motion_quality"):
        quality = mt.motion_quality(motion)
        return float(quality.max_pop), float(quality.p99_pop)
    from motion_tensor.rotations import quat_angle
    joints = motion.skeleton.rotating_joints()
    step = quat_angle(motion.rotations[1:, joints], motion.rotations[:-1, joints], degrees=True)
    return float(step.max()), float(np.percentile(step, 99))


def syntheses(model) -> dict[str, dict]:
    """Name -> weights of every synthesis the issue's targets name."""
    labels = model.tensor.labels
    out = {"default": {}}
    for a, b in itertools.combinations(labels["actor"], 2):
        out[f"actor {a}/{b}"] = {"actor": {a: 0.5, b: 0.5}}
    for a, b in itertools.combinations(labels["style"], 2):
        out[f"style {a}/{b}"] = {"style": {a: 0.5, b: 0.5}}
    for style in labels["style"]:
        out[f"style {style}"] = {"style": {style: 1.0}}
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", type=Path, default=REPO_ROOT.parent / "shared" / "mocap")
    args = parser.parse_args()
    sys.path.insert(0, str(REPO_ROOT))
    from motion_tensor import MotionModel, build_report, build_tensor, load_many, repair_glitches, resample

    failures = 0
    for model_name, classes in MODELS.items():
        clips = [m for c in classes for m in load_many(args.data / "hdm05" / "cut_amc" / c)
                 if m.labels["repetition"] <= 3]
        started = time.perf_counter()
        tensor = build_tensor(clips, fill="impute")
        built = time.perf_counter() - started
        model = MotionModel(tensor)
        source = [pops(resample(repair_glitches(m), fps=tensor.fps)) for m in clips]
        fastest = max(p[0] for p in source)
        worst_p99 = max(p[1] for p in source)
        print(f"== {model_name}: {len(clips)} clips, tensor {tensor.data.shape}, built in {built:.2f} s")
        print(f"source clips at {tensor.fps:g} Hz: max pop {fastest:.1f} deg, worst p99 {worst_p99:.1f} deg"
              f" -> bounds {1.2 * fastest:.1f} / {worst_p99:.1f}")
        worst = (0.0, "")
        for name, weights in syntheses(model).items():
            max_pop, p99 = pops(model.synthesize(weights))
            bad = max_pop > 1.2 * fastest or p99 > worst_p99
            failures += bad
            worst = max(worst, (max_pop, name))
            if bad:
                print(f"  FAIL {name}: max pop {max_pop:.1f}, p99 {p99:.1f}")
        print(f"  worst synthesis: {worst[1]} max pop {worst[0]:.1f} deg")
        print(f"  E_total full {model.e_total():.3f} deg; truncated: " + ", ".join(
            f"{r} {model.truncate(r).e_total():.3f}" for r in TRUNCATIONS))
        for line in build_report(tensor):
            print("  " + line)
    print(f"{failures} syntheses over their bounds")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
