"""What an animator sees (issue 21): quality of clips, warped cells, blends and reconstructions.

On the shared HDM05 clips, two models (style x actor x repetition, the first 3
takes of every actor, missing cells imputed): grabHighR + depositFloorR and
hopBothLegs1hops + throwBasketball.  Per model:

- the quality table of ``python -m motion_tensor quality`` (median and worst of
  :func:`motion_tensor.motion_quality` over the source clips at 30 Hz, the
  warped cells, 50/50 actor and style blends, each style alone, the default
  weights and truncated reconstructions);
- smooth warping (§4), measured by what the user sees:

  * jerk: the median ``mean_jerk`` of the warped cells against the median of
    the same clips resampled to 30 Hz without warping (target: ratio <= 2);
  * alignment: per style, the mean root-relative joint distance of the cells to that
    style's cell of the reference actor and repetition, averaged over the
    styles (target: no more than 5 % above path-frame warping's, below);
  * timing: ``synthesize(..., timing=True)`` of each style alone, the 50/50
    style blend and every 50/50 actor blend against the weighted mean of
    their cells' durations (target: within 10 %);
  * build time: ``build_tensor`` + ``MotionModel``, median of ``--repeats``
    (target: at most 20 % above path-frame warping's).

Path-frame warping (each reference frame took its DTW path's source frames,
averaged or held), replaced by the smooth time map, against it on main at
880c348 (unit-scaled features, common takes): grab + deposit jerk ratio
8.86 -> 1.23, alignment 13.36 -> 13.29 cm, timing worst -1.3 % both;
hop + throwBasketball jerk ratio 19.6 -> 9.08 (2.43 -> 1.13 against the clips
uniformly retimed to the reference's length), alignment 16.51 -> 16.93 cm
(+2.5 %), timing worst -1.1 % both.  The hop reference is 82 frames, so the
throwBasketball takes (281-721 frames) play 3-9x faster in their cells, and
jerk grows with the cube of the speed: uniformly retimed they have 8x the
jerk of the clips, which no resampling along the path removes.  Warping the
30 grab + deposit clips takes 145 ms instead of 198.

Usage::

    python benchmarks/quality.py [--data DIR] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from itertools import combinations
from pathlib import Path

import numpy as np

REPO_ROOT = Path(__file__).resolve().parent.parent
MODELS = (("grabHighR", "depositFloorR"), ("hopBothLegs1hops", "throwBasketball"))
REPETITIONS = 3
TRUNCATION = {"frame": 12, "dof": 16}


def _pose(motion) -> np.ndarray:
    """Joint positions relative to the root, ``(F, J, 3)``: what the warping aligns (the root's
    path differs between actors however well they are aligned)."""
    positions = motion.positions()
    return positions - positions[:, :1]


def alignment_distance(tensor) -> float:
    """Mean over styles of the cells' mean joint distance (m, root-relative) to the style's
    reference-actor cell."""
    reference = {m: v for m, v in tensor.reference["labels"].items() if m in tensor.natural_modes}
    distances = []
    for style in tensor.labels["style"]:
        anchor = tensor.cell_index({**reference, "style": style})
        if not tensor.observed[anchor]:
            continue
        anchor_positions = _pose(tensor.motion(anchor))
        per_cell = [np.linalg.norm(_pose(tensor.motion(cell)) - anchor_positions, axis=-1).mean()
                    for cell in tensor.cells()
                    if tensor.observed[cell] and cell != anchor
                    and tensor.cell_labels(cell)["style"] == style]
        distances.append(np.mean(per_cell))
    return float(np.mean(distances))


def timing_deviations(tensor, model) -> list[tuple[str, float]]:
    """``(blend, relative deviation)`` of timing syntheses from their cells' weighted mean duration."""
    durations = tensor.warp_times[-1] - tensor.warp_times[0]
    styles, actors = tensor.labels["style"], tensor.labels["actor"]
    blends = [{"style": {s: 1.0}} for s in styles] + [{"style": {a: 0.5, b: 0.5}}
                                                      for a, b in combinations(styles, 2)]
    blends += [{"actor": {a: 0.5, b: 0.5}} for a, b in combinations(actors, 2)]
    found = []
    for weights in blends:
        rows = model._weight_rows(weights)
        cell_weights = rows[0]
        for row in rows[1:]:
            cell_weights = np.multiply.outer(cell_weights, row)
        expected = float((cell_weights * durations).sum() / cell_weights.sum())
        blend = model.synthesize(weights, timing=True)
        lasts = (blend.n_frames - 1) / blend.fps
        found.append((str(weights), lasts / expected - 1.0))
    return found


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--data", default=os.environ.get("MOTION_TENSOR_DATA",
                                                         str(REPO_ROOT.parent / "shared" / "mocap")))
    args = parser.parse_args()
    sys.path.insert(0, str(REPO_ROOT))
    from motion_tensor import MotionModel, build_tensor, load_many, motion_quality
    from motion_tensor.__main__ import model_clips, quality_motions, quality_table
    from motion_tensor.preprocess import resample

    folder = Path(args.data) / "hdm05" / "cut_amc"
    if not folder.is_dir():
        print(f"no HDM05 clips under {args.data}")
        return 1
    motions = load_many(folder)
    for classes in MODELS:
        clips = model_clips(motions, list(classes), REPETITIONS)
        times = []
        for _ in range(max(args.repeats, 1)):
            started = time.perf_counter()
            tensor = build_tensor(clips, fill="impute")
            model = MotionModel(tensor)
            times.append(time.perf_counter() - started)
        groups = quality_motions(clips, tensor, model, TRUNCATION)
        qualities = {name: [motion_quality(m) for m in group] for name, group in groups.items()}
        print(f"\n== {' + '.join(classes)}: {len(clips)} clips, build + decomposition "
              f"{statistics.median(times):.2f} s (median of {len(times)})\n")
        for line in quality_table(qualities):
            print(line)
        observed = {tensor.names[cell] for cell in tensor.cells() if tensor.observed[cell]}
        source = np.median([q.mean_jerk for m, q in zip(clips, qualities["source clips, 30 Hz"])
                            if m.name in observed])
        warped = np.median([q.mean_jerk for q in qualities["warped cells"]])
        reference = tensor.reference["source_frames"]
        retimed = np.median([motion_quality(resample(resample(m, n_frames=reference).copy(
            fps=tensor.reference["source_fps"]), fps=tensor.fps)).mean_jerk
            for m in clips if m.name in observed])
        print(f"\njerk: warped cells median {warped:.1f} m/s^3, source clips at 30 Hz {source:.1f}: "
              f"ratio {warped / source:.2f} (target <= 2); the clips uniformly retimed to the "
              f"reference's length {retimed:.1f}: ratio {warped / retimed:.2f}")
        print(f"alignment: same-style mean joint distance to the reference actor's cell "
              f"{100 * alignment_distance(tensor):.2f} cm")
        deviations = timing_deviations(tensor, model)
        name, worst = max(deviations, key=lambda d: abs(d[1]))
        print(f"timing: {len(deviations)} timing=True syntheses, worst {100 * worst:+.1f} % of the "
              f"weighted mean duration ({name}; target within 10 %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
