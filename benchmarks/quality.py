"""What an animator sees (issue 21): quality of clips, warped cells, blends and reconstructions.

On the shared HDM05 clips, three models (style x actor x repetition, the first 3
takes of every actor, missing cells imputed): grabHighR + depositFloorR,
hopBothLegs1hops + throwBasketball and hopBothLegs1hops + jogLeftCircle4StepsRstart,
each built twice in the run: all clips warped onto one reference
(``references="one"``, before) and the default (``"auto"``: styles whose median
durations differ by more than 2x onto references of their own).  Per model:

- the quality table of ``python -m motion_tensor quality`` (median and worst of
  :func:`motion_tensor.motion_quality` over the source clips at 30 Hz, the
  warped cells, 50/50 actor and style blends, each style alone, the default
  weights and truncated reconstructions);
- smooth warping (§4), measured by what the user sees:

  * jerk: the median ``mean_jerk`` of the warped cells against the median of
    the same clips resampled to 30 Hz without warping (target: ratio <= 2), the
    cells both as stored (at the tensor's rate: a style stretched onto a longer
    reference's frames plays slower there) and played at their own clip's timing
    (``warp_times``, as ``timing=True`` plays them);
  * alignment: per style, the mean root-relative joint distance of the cells to that
    style's cell of its reference's actor and repetition, averaged over the
    styles (target: no more than 5 % above path-frame warping's, below, and above
    one reference's);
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

References of their own (main at 452eeec, one reference -> auto): grab + deposit
stays on one reference (identical tensors: jerk ratio 1.23, alignment 13.30 cm,
timing -1.3 %); hop + throwBasketball 21 -> 103 frames, jerk ratio 9.08 -> 0.22
(at their own timing 1.04 -> 1.02), alignment 16.94 -> 14.77 cm, timing worst
-1.1 % both, build + decomposition 0.24 -> 0.31 s; hop + jog 21 -> 61 frames,
jerk ratio 9.23 -> 0.64 (own timing 1.24 -> 0.87), alignment 13.15 -> 11.38 cm,
timing -2.5 % both, 0.15 -> 0.18 s.  The longer tensors cost the time: the
throwBasketball reference has 412 frames at 120 Hz against the hop's 82.

Usage::

    python benchmarks/quality.py [--data DIR] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from itertools import combinations
from pathlib import Path

import numpy as np
from common import data_dir  # this checkout's core on the path

MODELS = (("grabHighR", "depositFloorR"), ("hopBothLegs1hops", "throwBasketball"),
          ("hopBothLegs1hops", "jogLeftCircle4StepsRstart"))
#: Before (all clips warped onto one reference) and after (the default: styles of different
#: durations onto references of their own), built in the same run.
REFERENCES = ("one", "auto")
REPETITIONS = 3
TRUNCATION = {"frame": 12, "dof": 16}


def _pose(motion) -> np.ndarray:
    """Joint positions relative to the root, ``(F, J, 3)``: what the warping aligns (the root's
    path differs between actors however well they are aligned)."""
    positions = motion.positions()
    return positions - positions[:, :1]


def style_references(tensor) -> dict:
    """Per style, the labels of the reference its clips were warped onto (the tensor's, or their
    group's when styles got references of their own)."""
    main = {m: v for m, v in tensor.reference["labels"].items() if m in tensor.natural_modes}
    found = dict.fromkeys(tensor.labels["style"], main)
    for group in tensor.reference.get("references", {}).get("groups", []):
        found.update(dict.fromkeys(group["styles"], {m: v for m, v in group["labels"].items()
                                                     if m in tensor.natural_modes}))
    return found


def alignment_distance(tensor) -> float:
    """Mean over styles of the cells' mean joint distance (m, root-relative) to the style's cell of
    its reference's actor and repetition."""
    distances = []
    for style, reference in style_references(tensor).items():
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
        rows = model.weight_rows(weights)
        cell_weights = rows[0]
        for row in rows[1:]:
            cell_weights = np.multiply.outer(cell_weights, row)
        expected = float((cell_weights * durations).sum() / cell_weights.sum())
        blend = model.synthesize(weights, timing=True)
        lasts = (blend.n_frames - 1) / blend.fps
        found.append((str(weights), lasts / expected - 1.0))
    return found


def cell_jerks(tensor, clips) -> tuple[float, float, float]:
    """Median ``mean_jerk`` of the warped cells at the tensor's rate, of the same cells played at
    their own clip's timing (retimed by ``warp_times``, as ``timing=True`` plays them), and of
    their clips resampled to 30 Hz without warping."""
    from motion_tensor import motion_quality
    from motion_tensor.preprocess import resample
    from motion_tensor.tensor.timing import retime
    cells = [cell for cell in tensor.cells() if tensor.observed[cell]]
    observed = {tensor.names[cell] for cell in cells}
    source = np.median([motion_quality(resample(m, fps=30.0)).mean_jerk for m in clips
                        if m.name in observed])
    warped = np.median([motion_quality(tensor.motion(cell)).mean_jerk for cell in cells])
    own = np.median([motion_quality(retime(tensor.motion(cell), tensor.warp_times[(slice(None),) + cell]))
                     .mean_jerk for cell in cells])
    return float(warped), float(own), float(source)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--data", default=str(data_dir()))
    args = parser.parse_args()
    from motion_tensor import MotionModel, build_tensor, load_many, motion_quality
    from motion_tensor.__main__ import model_clips, quality_motions, quality_table

    folder = Path(args.data) / "hdm05" / "cut_amc"
    if not folder.is_dir():
        print(f"no HDM05 clips under {args.data}")
        return 1
    motions = load_many(folder)
    for classes in MODELS:
        clips = model_clips(motions, list(classes), REPETITIONS)
        found = {}
        for references in REFERENCES:   # before (one reference) and after (the default), in one run
            times = []
            for _ in range(max(args.repeats, 1)):
                started = time.perf_counter()
                tensor = build_tensor(clips, fill="impute", references=references)
                model = MotionModel(tensor)
                times.append(time.perf_counter() - started)
            found[references] = (tensor, model, statistics.median(times))
        tensor, model, built = found["auto"]
        groups = tensor.reference.get("references", {}).get("groups", [])
        print(f"\n== {' + '.join(classes)}: {len(clips)} clips, {tensor.n_frames} frames; references: "
              + ("; ".join(f"{'+'.join(g['styles'])} onto {g['name']} ({g['median_seconds']:.2f} s median)"
                           for g in groups) if groups else f"one, {tensor.reference['name']}") + "\n")
        groups = quality_motions(clips, tensor, model, TRUNCATION)
        for line in quality_table({name: [motion_quality(m) for m in group] for name, group in groups.items()}):
            print(line)
        print(f"\n{'references':<10} {'frames':>6} {'build s':>8} {'jerk: cells':>12} {'own timing':>11} "
              f"{'clips':>7} {'ratio':>6} {'ratio own':>10} {'align cm':>9}  timing worst")
        for references, (tensor, model, built) in found.items():
            warped, own, source = cell_jerks(tensor, clips)
            name, worst = max(timing_deviations(tensor, model), key=lambda d: abs(d[1]))
            print(f"{references:<10} {tensor.n_frames:>6} {built:>8.2f} {warped:>12.1f} {own:>11.1f} "
                  f"{source:>7.1f} {warped / source:>6.2f} {own / source:>10.2f} "
                  f"{100 * alignment_distance(tensor):>9.2f}  {100 * worst:+.1f} % ({name})")
    print("\ntargets: jerk ratio <= 2 (cells against their clips at 30 Hz, unwarped); alignment (same-style "
          "mean joint distance to the style's reference cell) <= 1.05x one reference's; timing=True "
          "within 10 % of the weighted mean duration; build time <= 1.2x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
