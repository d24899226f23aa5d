"""Analysis of new clips (issue 16): classification, transfer and timing blends; fold-in and confidence timings.

Accuracy first, on the tests' setup: a model of two HDM05 classes x 5 actors
x repetitions 1-2, repetition 3 of every cell left out.  The left-out clips
are classified by every ``by`` x ``method`` choice (targets: style always
right, actor for >= 80 %); each is transferred to its own and the other
style (E_mot to its prepared self, to the other style's cells of its actor
and to its own style's); timing blends of the styles last the weighted mean
of the cells' durations within 10 %.

Target: ``motion_tensor.analysis.add`` of one clip at least 10x faster than a rebuild of
the demo model (``build_tensor`` of all its clips + ``MotionModel``), with
E_total within 5 % of the rebuild's.

The demo's clips (``python -m motion_tensor demo``'s: HDM05 when the data is
there, else the synthetic stand-in) are split into all but the last, built
with that cell imputed, and the last, folded in; the rebuild builds all of
them.  Fold-in and rebuild run in turn, after one warm-up round; the medians
of wall-clock time are printed with their ratio, at full rank and at a
truncation of the technical modes (where fixed technical factors can drift).

The leave-one-out errors behind ``motion_tensor.confidence`` (one model per
left-out repetition, every left-out cell projected into it) are timed on the
whole demo model against one decomposition of its tensor (``MotionModel``),
in turn the same way: Blender computes them once per model, by Build and
Load Model, on opening a .blend and on a rank change, not per slider move.

Usage::

    python benchmarks/analysis.py [--repeats 5] [--data DIR]
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

from common import data_dir  # this checkout's core on the path

#: E_total below this is a full-rank model's rounding (the tests bound it near 1e-7 deg for the demo).
EXACT_DEGREES = 1e-6


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--data", default=str(data_dir()))
    args = parser.parse_args()
    if (Path(args.data) / "hdm05" / "cut_amc").is_dir():
        accuracy(Path(args.data) / "hdm05" / "cut_amc")
    else:
        print(f"no HDM05 clips under {args.data}: accuracy skipped")
    timings(Path(args.data), args.repeats)
    return 0


def accuracy(clip_dir: Path) -> None:
    import numpy as np
    from motion_tensor import load_many
    from motion_tensor.analysis import classify, prepare_clip, transfer
    from motion_tensor.tensor import MotionModel, build_tensor, e_mot

    clips = [m for c in ("grabHighR", "depositFloorR") for m in load_many(clip_dir / c)
             if m.labels["repetition"] <= 3]
    model = MotionModel(build_tensor([m for m in clips if m.labels["repetition"] <= 2]))
    tensor = model.tensor
    left_out = [m for m in clips if m.labels["repetition"] == 3]
    print(f"HDM05 grabHighR/depositFloorR x 5 actors, repetitions 1-2 modelled, {len(left_out)} left out")
    for by in ("weights", "error"):
        for method in ("joint", "alternating"):
            results = [classify(model, m, by=by, method=method) for m in left_out]
            right = {mode: sum(r[mode] == m.labels[mode] for r, m in zip(results, left_out))
                     for mode in ("style", "actor")}
            mean_confidence = {mode: np.mean([r.confidence[mode] for r in results]) for mode in right}
            print(f"  classify by={by:7s} method={method:11s}: style {right['style']}/{len(left_out)}, "
                  f"actor {right['actor']}/{len(left_out)} (mean confidence style "
                  f"{mean_confidence['style']:.2f}, actor {mean_confidence['actor']:.2f})")
    own, moved_other, moved_own = [], [], []
    for clip in left_out:
        actor, style = clip.labels["actor"], clip.labels["style"]
        other = next(s for s in tensor.labels["style"] if s != style)
        prepared = tensor.to_motion(prepare_clip(tensor, clip)[0], clip.skeleton)
        own.append(e_mot(prepared, transfer(model, clip, {"style": {style: 1.0}}, as_clip=False)))
        moved = transfer(model, clip, {"style": {other: 1.0}}, as_clip=False)
        cells = [tensor.motion({"actor": actor, "style": s, "repetition": r}) for s in (other, style)
                 for r in (1, 2)]
        moved_other.append(np.mean([e_mot(moved, c) for c in cells[:2]]))
        moved_own.append(np.mean([e_mot(moved, c) for c in cells[2:]]))
    print(f"  transfer to its own style: E_mot to the prepared clip {np.mean(own):.2f} deg (mean); to the other "
          f"style: E_mot to that style's cells of its actor {np.mean(moved_other):.2f} deg, to its own style's "
          f"{np.mean(moved_own):.2f} deg ({sum(a < b for a, b in zip(moved_other, moved_own))}/{len(left_out)} "
          "closer to the other style)")
    durations = tensor.warp_times[-1]
    for share in (0.0, 0.5, 1.0):
        weights = {"style": {tensor.labels["style"][0]: share, tensor.labels["style"][1]: 1.0 - share}}
        rows = model.weight_rows(weights)
        cell_weights = np.einsum("i,j,k->ijk", *rows)
        expected = float((cell_weights * durations).sum() / cell_weights.sum())
        blend = model.synthesize(weights, timing=True)
        lasts = (blend.n_frames - 1) / blend.fps
        print(f"  timing blend {weights['style']}: {lasts:.3f} s, weighted mean of the cells {expected:.3f} s "
              f"({100 * (lasts / expected - 1):+.1f} %, target within 10 %)")


def timings(data: Path, repeats: int) -> None:
    from motion_tensor.__main__ import demo_motions
    from motion_tensor.stopwatch import interleaved_times
    from motion_tensor.analysis import add, leave_one_out_errors
    from motion_tensor.tensor import MotionModel, build_tensor

    motions, synthetic = demo_motions(data)
    new, rest = motions[-1], motions[:-1]
    modes = ("actor", "style", "repetition")
    cell = {m: new.labels[m] for m in modes}
    print(f"\n{'synthetic' if synthetic else 'HDM05'} demo clips: {len(motions)}; folding in {new.name} "
          f"as {cell}")
    for ranks in ({}, {"frame": 20, "dof": 26}):
        model = MotionModel(build_tensor(rest, fill="impute", takes="all"))
        model = model.truncate(ranks) if ranks else model

        def rebuild():
            full = MotionModel(build_tensor(motions))
            return full.truncate(ranks) if ranks else full

        fold_times, rebuild_times = interleaved_times([lambda: add(model, new, cell), rebuild],
                                                      repeats)
        folded, report = add(model, new, cell, compare=True)
        rebuilt = rebuild().e_total()
        fold, full = statistics.median(fold_times), statistics.median(rebuild_times)
        label = ", ".join(f"{m} {r}" for m, r in ranks.items()) or "full rank"
        print(f"\n{label}: fold-in {1e3 * fold:.1f} ms, rebuild {1e3 * full:.1f} ms: "
              f"rebuild / fold-in = {full / fold:.1f}x (target >= 10x)")
        if rebuilt < EXACT_DEGREES:   # both reproduce the clips: their difference is rounding
            print(f"  E_total: fold-in {report['e_total']:.3g} deg, rebuild {rebuilt:.3g} deg: both exact "
                  f"up to rounding (< {EXACT_DEGREES:g} deg)")
            continue
        print(f"  E_total: fold-in {report['e_total']:.4g} deg, rebuild from the clips {rebuilt:.4g} deg "
              f"({100 * abs(report['e_total'] - rebuilt) / rebuilt:.2f} %, target <= 5 %); "
              f"re-decomposed at the fold-in's ranks {report['e_total_rebuild']:.4g} deg "
              f"({report['drift_percent']:.2f} %)")

    whole = MotionModel(build_tensor(motions))
    loo_times, decomposition_times = interleaved_times(
        [lambda: leave_one_out_errors(whole), lambda: MotionModel(whole.tensor)], repeats)
    loo, decomposition = statistics.median(loo_times), statistics.median(decomposition_times)
    print(f"\nleave-one-out errors of the {' x '.join(map(str, whole.tensor.data.shape))} model: "
          f"{1e3 * loo:.0f} ms, {loo / decomposition:.1f}x its decomposition ({1e3 * decomposition:.0f} ms)")


if __name__ == "__main__":
    sys.exit(main())
