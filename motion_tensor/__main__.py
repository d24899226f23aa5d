"""Command line: ``python -m motion_tensor <command> ...``.

Commands
--------
info [--data DIR]
    Load every clip (``.amc``, ``.bvh``) under DIR (default
    ``$MOTION_TENSOR_DATA``, else ``../shared/mocap``) and print a table: file,
    format, frames, fps, duration, joints, standing height, units detected.
demo --data DIR --out DIR
    The core half of ``make demo``: builds the style {grabHighR, depositFloorR}
    x actor x repetition model of HDM05, prints its truncation summary, saves
    DIR/demo_model.npz and writes DIR/report.md with the report command's
    code.  Without the clips it says how to get them and runs on the
    labelled synthetic clip set (report.md is then the summary, marked
    synthetic).  ``scripts/demo.py`` is the Blender half.
report --data DIR --out DIR [--ratings CSV ...]
    The paper's tables (truncation of every mode and pair, PCA comparison,
    data-mode curves, timings) for real HDM05 tensors, each comparable row
    beside the paper's printed figures, with a summary ours ÷ paper:
    DIR/report.md and PNG plots (needs matplotlib).  See
    :mod:`motion_tensor.report`.
ratings CSV [CSV ...] --out DIR [--seen-from-grade N]
    Ratings against E_mot: DIR/ratings.md (a table per rank setting with
    Spearman's rank correlation, the E_mot from which raters see a
    difference) and DIR/ratings.png (needs matplotlib), from ratings CSVs
    (one per rater, or one for all).  See :mod:`motion_tensor.ratings`.

quality --data DIR [--model A+B ...] [--repetitions N] [--ranks frame=12,dof=16]
    What an animator sees (:func:`motion_tensor.motion_quality`), one table
    per model (style A+B x actor x repetition, missing cells imputed): the
    source clips at 30 Hz unwarped, the warped cells, 50/50 actor and style
    blends, each style alone, the default weights and truncated
    reconstructions; each entry the median and the worst over the group.
    Without ``--model``, the classes with the most clips, in pairs.
retarget DIR --target RIG --out OUT [--files F ...] [--bone-map PRESET] [--no-fix-feet]
         [--root-motion KEEP|IN_PLACE]
    Every clip file under DIR (or the files given, relative to DIR) retargeted
    onto the skeleton of RIG (any clip or skeleton file), one BVH per clip in
    OUT (DIR's subfolders kept, written atomically, in RIG's units): feet
    planted unless --no-fix-feet, root motion kept or removed (IN_PLACE); a
    file that cannot be read or retargeted is skipped and named, and the
    summary counts both.  OBJECT root motion needs an object, which a BVH
    file lacks: it is refused (see :mod:`motion_tensor.batch`).

Each command is a function taking the parsed arguments and returning an exit
status; a new command adds a sub-parser in :func:`build_parser`.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from .errors import MotionTensorError
from .formats import load_many
from .skeleton import Motion

_COLUMNS = ("file", "format", "frames", "fps", "duration s", "joints", "height m", "units detected")


def standing_height(motion: Motion) -> float:
    """The figure's height along the up axis (joint origins and end sites), metres.

    Measured in the rest pose, which is the same for every clip of a skeleton,
    when that pose stands: its root at least 40 % of the height above the
    lowest point, legs hanging below it (ASF skeletons, most BVH rigs).  Some
    rigs' OFFSETs form no standing pose (the iClone rigs put the feet above the
    hips); their height is measured in the clip's first frame, which such
    files give as a T-pose.
    """
    skeleton = motion.skeleton
    ends = sorted(skeleton.end_sites)
    up = "xyz".index(skeleton.up_axis)
    rest = skeleton.rest_positions()
    rest_up = np.concatenate([rest[:, up], [rest[j, up] + skeleton.end_sites[j][up] for j in ends]])
    height = float(rest_up.max() - rest_up.min())
    if rest_up[0] - rest_up.min() >= 0.4 * height:
        return height
    first_up = motion[:1].positions(end_sites=ends)[0, :, up]
    return float(first_up.max() - first_up.min())


def clip_table(data: Path) -> tuple[list[tuple[str, ...]], list[str]]:
    """Rows of the clip table for every clip under ``data``, and one message per unreadable file."""
    problems: list[str] = []
    motions = load_many(data, on_error=lambda path, error: problems.append(str(error)))
    return [clip_row(Path(m.source).relative_to(data).as_posix(), m) for m in motions], problems


def clip_row(file: str, motion: Motion) -> tuple[str, ...]:
    """One row of the clip table: the columns of :data:`_COLUMNS` as text."""
    return (file, str(motion.metadata.get("format", Path(file).suffix[1:])).upper(),
            str(motion.n_frames), f"{motion.fps:.4g}", f"{motion.duration:.2f}",
            str(motion.skeleton.n_joints), f"{standing_height(motion):.3f}",
            str(motion.metadata.get("units", "")))


def print_table(rows: list[tuple[str, ...]], out=sys.stdout) -> None:
    widths = [max(len(c), *(len(r[k]) for r in rows)) if rows else len(c)
              for k, c in enumerate(_COLUMNS)]
    numeric = {2, 3, 4, 5, 6}
    for row in [_COLUMNS, tuple("-" * w for w in widths)] + rows:
        cells = [cell.rjust(w) if k in numeric else cell.ljust(w)
                 for k, (cell, w) in enumerate(zip(row, widths))]
        print("  ".join(cells).rstrip(), file=out)


def command_info(args: argparse.Namespace) -> int:
    data = Path(args.data)
    if not data.is_dir():
        print(f"error: {data} is not a folder", file=sys.stderr)
        return 2
    start = time.perf_counter()
    rows, problems = clip_table(data)
    elapsed = time.perf_counter() - start
    print_table(rows)
    frames = sum(int(r[2]) for r in rows)
    print(f"\n{len(rows)} clips, {frames} frames, loaded in {elapsed:.2f} s from {data}")
    for problem in problems:
        print(f"unreadable: {problem}", file=sys.stderr)
    return 1 if problems else 0


#: The demo tensor: style {grabHighR, depositFloorR} x actor x repetition (Krüger et al. 2008, §4.3).
DEMO_STYLES = ("grabHighR", "depositFloorR")
DEMO_REPETITIONS = 3
#: Ranks of the demo's truncation table: (frame, dof) pairs, natural modes at full rank.
DEMO_TRUNCATIONS = ((None, None), (None, 26), (20, 26), (12, 16), (6, 8))
NO_DATA_MESSAGE = """\
No HDM05 clips for the demo under {data}.
  The demo needs HDM05's "cut" AMC clips of grabHighR and depositFloorR with the actors' ASF
  skeletons, laid out as <data>/hdm05/cut_amc/<class>/HDM_<actor>_<class>_<take>_120.amc and
  <data>/hdm05/cut_amc/asf/HDM_<actor>.asf. HDM05: http://resources.mpi-inf.mpg.de/HDM05/
  (CC BY-SA 3.0; cite Mueller et al., Tech. Report CG-2007-2, Universitaet Bonn, 2007).
  CMU clips (ASF/AMC and BVH): http://mocap.cs.cmu.edu/ . Point MOTION_TENSOR_DATA at the folder.
Running on the procedural clip set of motion_tensor.synthetic instead: SYNTHETIC DATA, not recordings."""


def demo_clip_paths(data: Path) -> list[Path]:
    """The demo's HDM05 clips under ``data``: :data:`DEMO_REPETITIONS` takes of each of
    :data:`DEMO_STYLES` (:func:`complete_takes`); ``[]`` when no actor has them."""
    return complete_takes(data, DEMO_STYLES, DEMO_REPETITIONS)


def complete_takes(data: Path, styles, repetitions: int) -> list[Path]:
    """HDM05 clips under ``data``: per style, the first ``repetitions`` takes of every actor who
    has that many takes of each style; ``[]`` when no actor has."""
    folder = Path(data) / "hdm05" / "cut_amc"
    takes: dict[str, dict[str, list[Path]]] = {}
    for style in styles:
        for path in sorted((folder / style).glob(f"HDM_*_{style}_*.amc")):
            takes.setdefault(path.name.split("_")[1], {}).setdefault(style, []).append(path)
    complete = [actor for actor, found in sorted(takes.items())
                if all(len(found.get(s, [])) >= repetitions for s in styles)]
    return [path for style in styles for actor in complete for path in takes[actor][style][:repetitions]]


def demo_motions(data: Path) -> tuple[list[Motion], bool]:
    """The demo's clips, labelled, and whether they are the synthetic stand-in."""
    paths = demo_clip_paths(data)
    if paths:
        return load_many(paths), False
    from .synthetic import synthetic_motions
    return synthetic_motions(n_actors=5, n_styles=2, n_repetitions=DEMO_REPETITIONS), True


def command_demo(args: argparse.Namespace) -> int:
    from .tensor import build_tensor
    from .tensor.model import MotionModel

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if Path(args.data).is_dir():
        rows, problems = clip_table(Path(args.data))
        print(f"Clips under {args.data}:\n")
        print_table(rows)
        for problem in problems:
            print(f"unreadable: {problem}", file=sys.stderr)
        print()
    motions, synthetic = demo_motions(Path(args.data))
    if synthetic:
        print(NO_DATA_MESSAGE.format(data=args.data))
    started = time.perf_counter()
    tensor = build_tensor(motions)
    built = time.perf_counter() - started
    model = MotionModel(tensor)
    model.save(out / "demo_model.npz")
    source = "SYNTHETIC clips (motion_tensor.synthetic)" if synthetic else f"{len(motions)} HDM05 clips from {args.data}"
    shape = " x ".join(f"{m} {n}" for m, n in zip(tensor.modes, tensor.data.shape))
    lines = [f"# MotionTensor demo{' (synthetic data)' if synthetic else ''}", "",
             f"Source: {source}.", f"Tensor: {shape} ({tensor.representation}); "
             f"preprocessing, alignment and decomposition took {time.perf_counter() - started:.2f} s "
             f"(tensor {built:.2f} s).", "", "| frame rank | dof rank | memory % | E_total (deg) |",
             "|---:|---:|---:|---:|"]
    for frame_rank, dof_rank in DEMO_TRUNCATIONS:
        ranks = {m: r for m, r in (("frame", frame_rank), ("dof", dof_rank)) if r is not None}
        truncated = model.truncate({m: min(r, model.ranks[m]) for m, r in ranks.items()})
        lines.append(f"| {truncated.ranks['frame']} | {truncated.ranks['dof']} | "
                     f"{truncated.memory_percent():.2f} | {truncated.e_total():.3f} |")
    summary = "\n".join(lines) + "\n"
    print(summary)
    if synthetic:
        # The report's tables are about the HDM05 recordings: synthetic clips get this summary.
        (out / "report.md").write_text(summary, encoding="utf-8")
    else:
        from .report import write_report
        write_report(args.data, out, progress=lambda text: print(text, file=sys.stderr))
    print(f"wrote {out / 'report.md'} and {out / 'demo_model.npz'}")
    return 0


def command_report(args: argparse.Namespace) -> int:
    from .report import write_report
    try:
        path = write_report(args.data, args.out, progress=lambda text: print(text, file=sys.stderr),
                            ratings=args.ratings)
    except MotionTensorError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    return 0


def command_ratings(args: argparse.Namespace) -> int:
    from .ratings import analyse_ratings, read_ratings_csv, write_ratings_analysis
    try:
        rows = [row for path in args.csv for row in read_ratings_csv(path)]
        analysis = analyse_ratings(rows, seen_from_grade=args.seen_from_grade)
        path = write_ratings_analysis(analysis, args.out)
    except MotionTensorError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    rho = "n/a" if analysis.rho is None else f"{analysis.rho:.3f} (p = {analysis.p_value:.3g})"
    seen = "never" if analysis.threshold is None else f"from E_mot = {analysis.threshold:.4g} deg"
    settings = len(analysis.settings)
    print(f"{len(rows)} ratings ({len(analysis.points)} graded, {analysis.n_cannot_tell} cannot tell, "
          f"{analysis.n_unrated} unrated), {settings} rank setting{'s' * (settings != 1)}; "
          f"Spearman rho {rho}; difference seen (grade {analysis.seen_from_grade}+) {seen}")
    print(f"wrote {path} and {path.with_suffix('.png')}")
    return 0


#: Rows of a quality table, in order (see :func:`quality_groups`).
QUALITY_GROUPS = ("source clips, 30 Hz", "warped cells", "actor 50/50 blends", "style 50/50 blends",
                  "each style alone", "default weights", "truncated reconstructions")
#: Fields of :class:`~motion_tensor.quality.MotionQuality` where lower is worse.
_WORST_IS_LOWEST = ("min_toe_height", "min_hinge_flexion")


def model_classes(motions: list[Motion], models: list[str] | None, count: int = 2) -> list[list[str]]:
    """The classes of each quality model: ``"A+B"`` specs as given, else the ``2 * count``
    classes with the most clips, paired in that order."""
    if models:
        return [spec.split("+") for spec in models]
    clips: dict[str, int] = {}
    for motion in motions:
        if "style" in motion.labels:
            clips[motion.labels["style"]] = clips.get(motion.labels["style"], 0) + 1
    ranked = sorted(clips, key=lambda c: (-clips[c], c))[:2 * count]
    return [ranked[k:k + 2] for k in range(0, len(ranked), 2)]


def model_clips(motions: list[Motion], classes: list[str], repetitions: int) -> list[Motion]:
    """The clips of ``classes``, the first ``repetitions`` takes of each actor."""
    chosen = [m for m in motions if m.labels.get("style") in classes
              and int(m.labels.get("repetition", 1)) <= repetitions]
    missing = [c for c in classes if not any(m.labels["style"] == c for m in chosen)]
    if missing:
        known = sorted({str(m.labels.get("style")) for m in motions})
        raise MotionTensorError(f"quality: no clips of class {', '.join(missing)} (classes found: "
                                f"{', '.join(known) or 'none'})")
    return chosen


def quality_motions(clips: list[Motion], tensor, model, truncation: dict[str, int]
                    ) -> dict[str, list[Motion]]:
    """Per row of :data:`QUALITY_GROUPS`, the motions measured for a model of ``clips``."""
    from itertools import combinations

    from .preprocess import at_rate
    labels = tensor.labels
    cells = [cell for cell in tensor.cells() if tensor.observed[cell]]
    truncated = model.truncate({mode: min(rank, model.ranks[mode])
                                for mode, rank in truncation.items() if mode in model.ranks})
    actors, styles = labels.get("actor", []), labels.get("style", [])
    return {
        QUALITY_GROUPS[0]: [at_rate(m, 30.0) for m in clips],
        QUALITY_GROUPS[1]: [tensor.motion(cell) for cell in cells],
        QUALITY_GROUPS[2]: [model.synthesize({"actor": {a: 0.5, b: 0.5}})
                            for a, b in combinations(actors, 2)],
        QUALITY_GROUPS[3]: [model.synthesize({"style": {a: 0.5, b: 0.5}})
                            for a, b in combinations(styles, 2)],
        QUALITY_GROUPS[4]: [model.synthesize({"style": {a: 1.0}}) for a in styles],
        QUALITY_GROUPS[5]: [model.synthesize()],
        QUALITY_GROUPS[6]: [truncated.reconstruct(cell) for cell in cells],
    }


def quality_summary(qualities: list) -> dict[str, tuple[float | None, float | None]]:
    """Per :class:`~motion_tensor.quality.MotionQuality` field, the median and the worst
    over ``qualities`` (None where no motion has the field)."""
    from dataclasses import fields

    from .quality import MotionQuality
    summary = {}
    for field in fields(MotionQuality):
        values = [getattr(q, field.name) for q in qualities if getattr(q, field.name) is not None]
        worst = min if field.name in _WORST_IS_LOWEST else max
        summary[field.name] = ((float(np.median(values)), float(worst(values))) if values
                               else (None, None))
    return summary


def quality_table(groups: dict[str, list]) -> list[str]:
    """Lines of a table: per group of qualities, ``median (worst)`` of every field."""
    from .quality import QUALITY_COLUMNS, MotionQuality
    header = ("motions", "n") + QUALITY_COLUMNS
    rows = []
    for name, qualities in groups.items():
        summary = quality_summary(qualities)
        cells = []
        for field, (median, worst) in summary.items():
            text = MotionQuality(**{f: median for f in summary}).formatted()[field]
            if worst is not None and len(qualities) > 1:
                text += f" ({MotionQuality(**{f: worst for f in summary}).formatted()[field]})"
            cells.append(text)
        rows.append((name, str(len(qualities)), *cells))
    widths = [max(len(r[k]) for r in [header] + rows) for k in range(len(header))]
    return ["  ".join(c.ljust(w) if k == 0 else c.rjust(w) for k, (c, w) in enumerate(zip(r, widths)))
            for r in [header, tuple("-" * w for w in widths)] + rows]


def _parse_ranks(text: str) -> dict[str, int]:
    from .tensor.ranks import parse_rank_setting
    try:
        return parse_rank_setting(text, where="--ranks")
    except MotionTensorError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def command_quality(args: argparse.Namespace) -> int:
    from .quality import motion_quality
    from .tensor import build_tensor
    from .tensor.model import MotionModel

    data = Path(args.data)
    if not data.is_dir():
        print(f"error: {data} is not a folder", file=sys.stderr)
        return 2
    motions = load_many(data, on_error=lambda path, error: print(f"unreadable: {error}",
                                                                 file=sys.stderr))
    try:
        for classes in model_classes(motions, args.model):
            clips = model_clips(motions, classes, args.repetitions)
            started = time.perf_counter()
            tensor = build_tensor(clips, fill="impute")
            model = MotionModel(tensor)
            built = time.perf_counter() - started
            groups = quality_motions(clips, tensor, model, args.ranks)
            print(f"\n{' + '.join(classes)}: {len(clips)} clips, grid "
                  f"{' x '.join(f'{m} {n}' for m, n in zip(tensor.natural_modes, tensor.grid_shape))}, "
                  f"built in {built:.1f} s; truncation "
                  f"{', '.join(f'{m} {r}' for m, r in args.ranks.items())}; median (worst)\n")
            for line in quality_table({name: [motion_quality(m) for m in group]
                                       for name, group in groups.items()}):
                print(line)
    except MotionTensorError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print("\npop deg/frame at 30 Hz; jerk m/s^3; toe heights m above y = 0 (the file's floor); "
          "toe speed m/s while < 3 cm; skate: share of frames a foot in contact (< 5 cm) moves "
          "> 0.5 m/s; hinge degrees (flexion < 0: hyperextended)")
    return 0


def command_retarget(args: argparse.Namespace) -> int:
    from .batch import retarget_files, save_retargeted_bvh
    from .formats import clip_paths, load

    data, out = Path(args.directory), Path(args.out)
    if args.root_motion == "OBJECT":
        print("error: --root-motion OBJECT moves the travel onto an object, and a BVH file has none; "
              "use KEEP (the root carries the travel) or IN_PLACE", file=sys.stderr)
        return 2
    if not data.is_dir():
        print(f"error: {data} is not a folder", file=sys.stderr)
        return 2
    try:
        target = load(args.target).skeleton
        paths = [data / f for f in args.files] if args.files else clip_paths(data)
        items = retarget_files(paths, target, args.bone_map, fix_feet=not args.no_fix_feet,
                               root_motion=args.root_motion)
        out.mkdir(parents=True, exist_ok=True)
        written, skipped = 0, []
        taken: dict[Path, Path] = {}
        for done, item in enumerate(items, 1):
            relative = item.path.relative_to(data) if item.path.is_relative_to(data) else Path(item.path.name)
            destination = out / relative.with_suffix(".bvh")
            reason = item.reason
            if reason is None and destination.resolve() in taken:
                reason = f"{relative}: its output {destination} is already {taken[destination.resolve()]}'s"
            if reason is None and destination.resolve() == item.path.resolve():
                reason = f"{relative}: its output {destination} is the file itself"
            if reason is None:
                try:
                    destination.parent.mkdir(parents=True, exist_ok=True)
                    save_retargeted_bvh(item, destination)
                except (MotionTensorError, OSError) as error:
                    reason = f"{relative}: {error}"
            if reason is not None:
                skipped.append(reason)
                print(f"[{done}/{len(paths)}] skipped {reason}", file=sys.stderr)
                continue
            taken[destination.resolve()] = relative
            written += 1
            notes = "".join(f" ({note})" for note in item.notes)
            print(f"[{done}/{len(paths)}] {relative} -> {destination}{notes}")
    except MotionTensorError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"retargeted {written}, skipped {len(skipped)}" + "".join(f"\n  skipped {r}" for r in skipped))
    return 1 if skipped else 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m motion_tensor",
                                     description="Multilinear motion models from mocap clips.")
    commands = parser.add_subparsers(dest="command", required=True)
    info = commands.add_parser("info", help="table of the clips in a folder")
    info.add_argument("--data", default=os.environ.get("MOTION_TENSOR_DATA", "../shared/mocap"),
                      help="folder of .amc/.asf/.bvh files (default: $MOTION_TENSOR_DATA, "
                           "else ../shared/mocap)")
    info.set_defaults(run=command_info)
    demo = commands.add_parser("demo", help="end-to-end demonstration on a folder of clips")
    demo.add_argument("--data", required=True, help="folder of .amc/.asf/.bvh files")
    demo.add_argument("--out", required=True, help="folder for the demonstration's outputs")
    demo.set_defaults(run=command_demo)
    report = commands.add_parser("report", help="the paper's tables and plots for HDM05 tensors")
    report.add_argument("--data", required=True, help="folder holding hdm05/cut_amc/<class>/*.amc")
    report.add_argument("--out", required=True, help="folder for report.md and the PNG plots")
    report.add_argument("--ratings", nargs="+", default=(), metavar="CSV",
                        help="ratings CSV file(s): their analysis against E_mot, linked from the report")
    report.set_defaults(run=command_report)
    ratings = commands.add_parser("ratings", help="visual ratings against E_mot, per rank setting")
    ratings.add_argument("csv", nargs="+", help="ratings CSV file(s) (export_ratings' columns)")
    ratings.add_argument("--out", required=True, help="folder for ratings.md and ratings.png")
    ratings.add_argument("--seen-from-grade", type=int, default=3, choices=range(1, 7), metavar="N",
                         help="the best grade that counts as 'difference seen' (default 3, 'good: "
                              "small differences')")
    ratings.set_defaults(run=command_ratings)
    quality = commands.add_parser("quality", help="what an animator sees in models' clips, cells "
                                                  "and blends")
    quality.add_argument("--data", default=os.environ.get("MOTION_TENSOR_DATA", "../shared/mocap"),
                         help="folder of .amc/.asf/.bvh files (default: $MOTION_TENSOR_DATA, "
                              "else ../shared/mocap)")
    quality.add_argument("--model", action="append", metavar="A+B",
                         help="the classes of one model, e.g. hopBothLegs1hops+throwBasketball "
                              "(repeatable; default: the four classes with most clips, in pairs)")
    quality.add_argument("--repetitions", type=int, default=3, metavar="N",
                         help="takes per actor and class (default 3)")
    quality.add_argument("--ranks", type=_parse_ranks, default={"frame": 12, "dof": 16},
                         metavar="MODE=R,...", help="truncation of the reconstructions "
                                                    "(default frame=12,dof=16)")
    quality.set_defaults(run=command_quality)
    batch = commands.add_parser("retarget", help="a folder of clips onto one rig, one BVH per clip")
    batch.add_argument("directory", metavar="DIR", help="folder of clip files (.amc/.bvh, recursively)")
    batch.add_argument("--target", required=True, metavar="RIG",
                       help="a clip or skeleton file (.bvh, .asf, .amc) whose skeleton to animate")
    batch.add_argument("--out", required=True, metavar="OUT", help="folder for the BVH files")
    batch.add_argument("--files", nargs="+", metavar="F", help="only these files, relative to DIR")
    batch.add_argument("--bone-map", metavar="PRESET", help="bone-map preset (JSON, save_bone_map's) "
                                                            "for every file; default: found per file")
    batch.add_argument("--no-fix-feet", action="store_true",
                       help="leave the feet as retargeted (default: planted where the source's touch "
                            "the floor)")
    batch.add_argument("--root-motion", choices=("KEEP", "IN_PLACE", "OBJECT"), default="KEEP",
                       help="KEEP the travel in the root (default) or remove it, IN_PLACE; OBJECT is "
                            "refused, a BVH file has no object")
    batch.set_defaults(run=command_retarget)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except BrokenPipeError:  # output piped into `head` and closed early: not an error
        sys.stdout = open(os.devnull, "w")
        return 0


if __name__ == "__main__":
    sys.exit(main())
