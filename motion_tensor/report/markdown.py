"""The report as Markdown: ``report.md`` with its tables, notes on the paper, figures and ratings
(:func:`write_report`); :mod:`.rows` computes the numbers, :mod:`.figures` draws the plots."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ..errors import MotionTensorError
from ..files import atomic_write
from ..ratings import analyse_ratings, read_ratings_csv, write_ratings_analysis
from ..tensor.build import build_tensor
from ..tensor.model import MotionModel
from .figures import plot_fig5, plot_modes, plot_pca
from .paper import (BELOW_GOOD_GRADE, PAPER_CITATION, PAPER_TENSORS, WALK_FRAME_DOF_ROWS_SHAPE, PaperRow,
                    paper_rows, paper_visibility_thresholds)
from .rows import (DEFAULT_GROUP_SIZE, FIG5_CLASSES, HOOI_SWEEPS, PAPER_GROUP_SIZE, RATIO_BAND, REPORT_TENSORS,
                   class_clips, comparison_rows, data_mode_curve, equal_component_rows, paper_size_timings,
                   pca_comparison, ratio_text, representation_rows, timings, truncation_rows)

__all__ = ["write_report", "paper_notes", "ratings_section"]


def paper_notes() -> list[str]:
    """The report's section on the paper's tensors, what ours stand in for, how rows are paired with
    the paper's and the paper's own slips, with the figures the memory formula gives."""
    from ..tensor.metrics import memory_percent
    walk, grab, cartwheel = (PAPER_TENSORS[t] for t in (1, 2, 3))
    shape = " x ".join
    repetition = next(r for r in paper_rows() if r.table == 1 and r.truncated == "repetition")
    first_grab = next(r for r in paper_rows() if r.table == 2)
    return [
        "## Our tensors and the paper's", "",
        f"The paper's figures ({PAPER_CITATION}) are its Tables 1-4 as printed, kept with this "
        "package as reference data (`motion_tensor/report/paper_tables.tsv`, `paper_table4.tsv`). "
        "Its tensors hold 5 actors x styles x 3 repetitions at 30 Hz, 119 quaternion DOFs:",
        f"- Table 1, walk (4 styles): {shape(map(str, walk.frame_dof))} (frame x DOF x actor x style x "
        f"repetition), {shape(map(str, walk.data))} in the data layout (60 motions);",
        f"- Table 2, grab (3 heights): {shape(map(str, grab.frame_dof))}, {shape(map(str, grab.data))} "
        "in the data layout (45 motions);",
        f"- Table 3, cartwheel (1 style, 4 actors): {shape(map(str, cartwheel.data))} in the data "
        "layout; no tensor here stands for it.", "",
        "The HDM05 clips here have no walking, cartwheel or grab-low/middle clips, so:",
        "- (i) grabHighR, actor x repetition, and (ii) {grabHighR, depositFloorR} x actor x "
        "repetition (2 styles, reaching high and low, instead of 3 heights) stand for Table 2's "
        "grab tensor;",
        "- (iii) hopBothLegs1hops and jogLeftCircle4StepsRstart stand for Table 1's walk tensor "
        "(locomotion, aligned on the feet as the paper aligns walking).", "",
        "A row of ours carries the paper's when it truncates the same mode(s): to the same rank "
        "where our mode has the paper's full rank (the DOF mode, 119, and the natural modes of the "
        "same size), to the same fraction of the full rank, rounded, where it has another (the data "
        "mode: our motions against the paper's 60 or 45; the frame mode: our frames against 95; "
        "natural modes with fewer values); the full-rank data-layout row stands for the paper's "
        "data mode at its number of motions. The table of the class the tensor stands for comes "
        "first; the other fills in what it lacks (Table 2 has the only DOF-only rows, Table 1 the "
        "only natural-mode and frame+dof rows). The paper's natural-mode rows are in its data "
        "layout, so they sit beside our data-layout rows; truncating a natural mode gives the same "
        "reconstruction in both layouts (the same projection of the same numbers). \"paper: memory "
        "%\", \"E_total\" and \"rating\" are printed as the paper prints them; \"formula on "
        "the paper's tensor\" is 100 (Π rᵢ + Σ nᵢ rᵢ) / Π nᵢ on the paper's tensor and core and checks "
        "the printed memory %.", "",
        "The paper's slips (its figures are kept as printed):",
        f"- Table 1's frame x DOF rows fit {shape(map(str, WALK_FRAME_DOF_ROWS_SHAPE))}, not the text's "
        "60 frames: core 26 x 91 x 5 x 4 x 3 is "
        f"{memory_percent(WALK_FRAME_DOF_ROWS_SHAPE, (26, 91, 5, 4, 3)):.4f} % of it (printed 22.8968 %), "
        f"{memory_percent(walk.frame_dof, (26, 91, 5, 4, 3)):.4f} % of {shape(map(str, walk.frame_dof))}; "
        "their frame fractions here are of 95.",
        f"- Table 1's repetition rows print the cores {repetition.core_dims.replace('x', ' x ')} and "
        f"x 1 with memory {repetition.memory_percent} % and 100.2904 %, which fit those cores of "
        f"{shape(map(str, walk.data))} (the formula: {repetition.formula_memory_percent():.4f} %); "
        f"their entries and core % ({int(repetition.core_entries):,} / {repetition.core_percent} %, "
        "142,800 / 33.333 %) are those of 7140 x 5 x 4 x 2 and x 1, the tensor with a repetition "
        f"fewer, not of the core ({int(np.prod(repetition.core)):,} entries).",
        f"- Table 2's first row prints its memory as \"{first_grab.memory_percent} %\"; the formula "
        f"gives {first_grab.formula_memory_percent():,.1f} % for the full-rank core of "
        f"{shape(map(str, grab.data))} (its 8449 x 8449 data factor; Table 1's first row, 12000 %, "
        "fits the same way): the \".\" reads as a thousands separator.", ""]


def _comparison_section(comparisons: list[dict]) -> list[str]:
    lines = ["## Ours ÷ the paper's, per comparable setting", "",
             "Every row of the tables above with a counterpart in the paper's Tables 1-2. The tables' "
             "tensors are warped with the paper's cost, the cosine of the raw feature vectors "
             "(`group_size=None`); the library's default since issue 24 unit-scales each 3-vector "
             f"(`group_size={DEFAULT_GROUP_SIZE}`), which benchmarks/features.py finds at the exact DTW "
             "optimum more often with a smaller pose distance. Both settings' E_total are set beside the "
             "paper's here, once; ratios outside "
             f"{RATIO_BAND[0]}-{RATIO_BAND[1]} (raw cosine, the paper's setting) say why.", ""]
    rows = [[c["tensor"], c["setting"], c["paper"].setting(), c["paper"].e_total, f"{c['e_raw']:.4f}",
             ratio_text(c["ratio_raw"]), f"{c['e_default']:.4f}", ratio_text(c["ratio_default"]), c["why"]]
            for c in comparisons]
    lines += _table(["tensor", "ours", "paper", "paper: E_total (°)", "ours, raw cosine: E_total (°)",
                     "÷ paper", f"ours, unit-scaled (group_size={DEFAULT_GROUP_SIZE}): E_total (°)", "÷ paper",
                     "why"], rows, "lllrrrrrl")
    ratios = [c["ratio_raw"] for c in comparisons if c["ratio_raw"] is not None and np.isfinite(c["ratio_raw"])]
    defaults = [c["ratio_default"] for c in comparisons
                if c["ratio_default"] is not None and np.isfinite(c["ratio_default"])]
    if ratios:
        inside = sum(RATIO_BAND[0] <= r <= RATIO_BAND[1] for r in ratios)
        lines += [f"{len(comparisons)} comparable rows, {len(ratios)} with a ratio: median ours ÷ paper "
                  f"{statistics.median(ratios):.2f} with the raw cosine ({inside} inside "
                  f"{RATIO_BAND[0]}-{RATIO_BAND[1]}), {statistics.median(defaults):.2f} unit-scaled.", ""]
    thresholds = paper_visibility_thresholds()
    lines += ["The paper's ratings against its E_total put the boundary below which it rates a "
              f"reconstruction \"good\" or better (grade {BELOW_GOOD_GRADE}, satisfying, or worse above it; "
              "the monotone fit of motion_tensor.ratings.visibility_threshold) at "
              + ", ".join(f"{name}: {_degrees(t)}" for name, t in thresholds.items())
              + " (ratings of ours: the Visual ratings section, when ratings are given).", ""]
    return lines


def _degrees(value: float | None) -> str:
    return "not reached" if value is None else f"{value:.4g}°"


def _milliseconds(wall: float, cpu: float) -> str:
    return f"{1e3 * wall:.3f}" if np.isnan(cpu) else f"{1e3 * wall:.3f} / {1e3 * cpu:.3f}"


def _table(header: list[str], rows: list[list], align: str | None = None) -> list[str]:
    align = align or "l" + "r" * (len(header) - 1)
    lines = ["| " + " | ".join(header) + " |",
             "|" + "|".join(":---" if a == "l" else "---:" for a in align) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return lines + [""]


def _warping_features(preparation) -> str:
    """The features a tensor was warped on (its :class:`~motion_tensor.tensor.Preparation`) and how their
    vectors were weighed."""
    weighing = ("raw vectors (the paper's cosine)" if preparation.group_size is None
                else f"unit-scaled {preparation.group_size}-vectors")
    return f"{preparation.features}, {weighing}"


def _paper_cells(paper: PaperRow | None) -> list[str]:
    if paper is None:
        return ["-"] * 5
    return [paper.setting(), paper.memory_percent, f"{paper.formula_memory_percent():.4f}", paper.e_total,
            paper.visual_rating]


PAPER_HEADER = ["paper: setting", "paper: memory %", "formula on the paper's tensor: memory %",
                "paper: E_total (°)", "paper: rating"]


def _truncation_table(rows: list[dict]) -> list[str]:
    return _table(["truncated", "core dimension", "entries", "core %", "memory %",
                   "E_total HOSVD (°)", "E_total HOOI (°)", "‖residual‖ HOSVD", "‖residual‖ HOOI"]
                  + PAPER_HEADER,
                  [[r["truncated"], r["core"], r["entries"], f"{r['core_percent']:.4f}",
                    f"{r['memory_percent']:.4f}", f"{r['e_hosvd']:.4f}", f"{r['e_hooi']:.4f}",
                    f"{r['residual_hosvd']:.4f}", f"{r['residual_hooi']:.4f}"]
                   + _paper_cells(r["paper"]) for r in rows], "l" + "r" * 8 + "lrrrl")


def write_report(data: str | Path, out: str | Path, progress: Callable[[str], None] = print,
                 tensors=REPORT_TENSORS, fig5_classes=FIG5_CLASSES, pca_tensor: str = "grab_deposit",
                 ratings: Sequence[str | Path] = ()) -> Path:
    """Build the report's tensors from the HDM05 clips under ``data`` and write ``out/report.md`` + PNGs.

    Parameters
    ----------
    data, out : path
        The folder holding ``hdm05/cut_amc``; the output folder (created).
    progress : callable
        Receives one line of text per step.
    tensors : sequence of TensorSpec
        The tensors of Tables 1-4 (default: the issue's (i)-(iii)).
    fig5_classes : sequence of str
        Classes of the Fig. 5 curves.
    pca_tensor : str
        Key of the tensor the PCA comparison runs on.
    ratings : sequence of path
        Ratings CSVs (``export_ratings``' columns): their analysis against
        E_mot is written beside the report (``ratings.md``) and linked from it.

    Returns
    -------
    Path
        The Markdown file.
    """
    data, out = Path(data), Path(out)
    if not (data / "hdm05" / "cut_amc").is_dir():
        raise MotionTensorError(f"{data}: no HDM05 clips (expected {data}/hdm05/cut_amc/<class>/*.amc "
                                "and asf/HDM_<actor>.asf); the report needs the real recordings")
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    lines = ["# Multi-mode tensor models of HDM05 motions", "",
             f"Reproduces the tables and figures of {PAPER_CITATION} on the HDM05 clips under "
             f"`{data}`, beside the paper's own figures. Quaternion representation (4 per rotating joint "
             "+ 3 root translation = 119 DOFs), "
             "30 Hz, orientation filter, multiscale DTW to each tensor's first clip on the physics "
             "features the paper chooses for the class (`features=\"auto\"`: feet for locomotion, the "
             "hand used for grabbing, each with the COM acceleration; all limbs otherwise; the table of "
             "tensors names them) with the paper's cost, the cosine of the raw feature vectors "
             "(`group_size=None`; the library's default unit-scales each 3-vector, "
             f"`group_size={DEFAULT_GROUP_SIZE}`, which the summary sets beside it), "
             "root normalisation (the first frame facing +x, from the hips). "
             "E_total is the mean over motions of E_mot, the mean over "
             "frames and the m joints that rotate (29 of HDM05's 31) of 2·arccos|⟨q_org, q_rec⟩| in "
             "degrees; memory % = 100 (Π rᵢ + Σ nᵢ rᵢ) / Π nᵢ. "
             f"HOOI runs up to {HOOI_SWEEPS} sweeps from the HOSVD; ‖residual‖ is the Frobenius norm "
             "of the tensor minus its model (what HOOI minimises).", ""]
    summary = ["## Tensors", ""]
    tensor_rows, sections, timing_rows, comparisons = [], [], {}, []
    for spec in tensors:
        progress(f"building {spec.title}")
        notes: list[str] = []
        clips = class_clips(data, spec.classes, spec.n_actors, spec.n_repetitions, notes)
        modes = ("actor", "style", "repetition")
        t0 = time.perf_counter()
        tensor = build_tensor(clips, modes=modes, group_size=PAPER_GROUP_SIZE)
        build_seconds = time.perf_counter() - t0
        data_tensor = build_tensor(clips, modes=modes, layout="data", group_size=PAPER_GROUP_SIZE)
        model, data_model = MotionModel(tensor), MotionModel(data_tensor)
        default_models = {layout: MotionModel(build_tensor(clips, modes=modes, layout=layout,
                                                           group_size=DEFAULT_GROUP_SIZE))
                          for layout in ("data", "frame_dof")}
        tensor_rows.append([spec.title, " x ".join(f"{m} {n}" for m, n in zip(tensor.modes, tensor.data.shape)),
                            " x ".join(f"{m} {n}" for m, n in zip(data_tensor.modes, data_tensor.data.shape)),
                            tensor.reference["name"], _warping_features(tensor.preparation),
                            PAPER_TENSORS[{"walk": 1, "grab": 2}[spec.paper_class]].describe()
                            if spec.paper_class else "-", "; ".join(notes) or "-"])
        progress(f"  truncation tables for {spec.key}")
        natural = [m for m in tensor.natural_modes if len(tensor.labels[m]) > 1]
        table1 = truncation_rows(data_model, ["data"] + natural, spec.paper_class)
        table2 = truncation_rows(model, ["frame", "dof"], spec.paper_class)
        table3 = truncation_rows(model, natural, spec.paper_class)
        comparisons += comparison_rows(spec, {"data": table1, "frame_dof": table2},
                                       {"data": data_model, "frame_dof": model}, default_models)
        section = [f"## {spec.title}", "",
                   f"Full-rank reconstruction: E_total {model.e_total():.2e}° (frame x DOF), "
                   f"{data_model.e_total():.2e}° (data layout); data mode truncated to the "
                   f"{data_tensor.n_motions} motions: {data_model.truncate({'data': data_tensor.n_motions}).e_total():.2e}°.", "",
                   f"### Data layout {data_tensor.data.shape}: data and natural modes", "",
                   "The paper's counterparts: the data-mode rows of its Tables 1-2 and the natural-mode "
                   "rows of Table 1 (in its data layout).", ""]
        section += _truncation_table(table1)
        section += [f"### Frame x DOF layout {tensor.data.shape}: technical modes", "",
                    "The paper's counterparts: Table 1's frame+dof rows (of 95 frames) and Table 2's dof "
                    "rows.", ""]
        section += _truncation_table(table2)
        section += ["### Frame x DOF layout: natural modes", "",
                    "The paper truncates natural modes in its data layout only: their counterparts sit "
                    "beside the data-layout rows above, whose reconstructions these equal.", ""]
        section += _truncation_table(table3)
        plot_modes(table2 + table3[1:], spec.title, out / f"truncation_{spec.key}.png")
        section += [f"![truncation curves](truncation_{spec.key}.png)", ""]
        if spec.key == pca_tensor:
            progress("  PCA comparison")
            comparison = pca_comparison(model)
            plot_pca(comparison, f"Multi-mode truncation vs PCA\n{spec.title}", out / "fig6_pca.png")
            section += ["### PCA comparison (Fig. 6)", "",
                        f"PCA runs on the DOF x (frames·motions) matrix ({tensor.n_dofs} x "
                        f"{tensor.n_frames * tensor.n_motions}). Truncating only the DOF mode of the HOSVD "
                        "projects the same matrix on the same leading left singular vectors, so it *is* "
                        "uncentred PCA: over every k the largest difference between the two reconstructions "
                        f"is {comparison['dof_pca_difference']:.1e} (rounding).", ""]
            rows = []
            for r in comparison["table"]:
                mm = r["multimode"]
                rows.append([r["budget"],
                             f"frame {mm['frame']}, dof {mm['dof']}: {mm['e_total']:.3f}" if mm else "-",
                             f"k={r['uncentred'][0]}: {r['uncentred'][1]:.3f}" if r["uncentred"] else "-",
                             f"k={r['centred'][0]}: {r['centred'][1]:.3f}" if r["centred"] else "-"])
            section += _table(["memory budget %", "multi-mode truncation, E_total (°)",
                               "PCA uncentred, E_total (°)", "PCA centred, E_total (°)"], rows, "rlll")
            section += ["![PCA comparison](fig6_pca.png)", ""]
            progress("  quaternion vs Euler representation")
            section += ["### Representations: quaternions against Euler angles (§4.4)", "",
                        "DOF mode truncated to fractions of its rank; E_total is the rotation-angle error, "
                        "the Euler error the mean absolute difference of the file's DOF angles "
                        "(ASF: about the joints' axis frames, in dof order), both in degrees.", ""]
            section += _table(["representation", "dof rank", "memory %", "E_total (°)", "Euler error (°)"],
                              [[r["representation"], r["dof"], f"{r['memory_percent']:.2f}",
                                f"{r['e_total']:.4f}", f"{r['euler_error']:.4f}"]
                               for r in representation_rows(clips)], "llrrr")
            progress("  Euler representation at equal numbers of components")
            section += ["### Fig. 6 as the paper ran it: Euler angles, equal numbers of components", "",
                        "E_total (°) and memory % of k principal components of the Euler tensor's poses "
                        "and of the multi-mode model with the DOF mode at rank k (equal to uncentred PCA) "
                        "and the frame mode halved as well.", ""]
            equal = equal_component_rows(clips)
            section += _table(["k", "PCA centred: memory %, E_total", "PCA uncentred: memory %, E_total",
                               "dof k, frame halved: frame rank, memory %, E_total"],
                              [[r["k"], f"{r['pca_centred'][0]:.2f}, {r['pca_centred'][1]:.4f}",
                                f"{r['pca_uncentred'][0]:.2f}, {r['pca_uncentred'][1]:.4f}",
                                f"{r['dof_frame'][0]}, {r['dof_frame'][1]:.2f}, {r['dof_frame'][2]:.4f}"]
                               for r in equal], "rlll")
        sections += section
        progress(f"  timings for {spec.key}")
        timing_rows[spec.title] = timings(tensor, data_tensor, build_seconds)

    progress("Fig. 5: data-mode truncation per class")
    curves, fig5_notes = {}, []
    for name in fig5_classes:
        notes: list[str] = []
        try:
            clips = class_clips(data, (name,), n_repetitions=3, notes=notes)
            curves[name] = data_mode_curve(build_tensor(clips, layout="data", group_size=PAPER_GROUP_SIZE))
            if len(clips) < 12:
                fig5_notes.append(f"{name}: only {len(clips)} motions (fewer than the paper's 12)")
        except MotionTensorError as err:  # one unusable class must not sink the whole report
            fig5_notes.append(f"{name} left out: {err}")
    plot_fig5(curves, out / "fig5_data_mode.png")
    ranks = max(len(c) for c in curves.values())
    fig5 = ["## Fig. 5 — data-mode truncation, every actor with 3 takes x 3 repetitions per class", "",
            "E_total (°) against the data-mode rank (natural modes at full rank). The data mode of "
            "n motions has rank at most n, so truncating it to n is lossless (rounding only): "
            "the paper's \"lossless up to 12\" for its 12 motions; the last column of each row "
            "checks it here.", ""]
    fig5 += _table(["class"] + [str(r) for r in range(1, ranks + 1)],
                   [[name] + [f"{e:.3f}" for _, _, e in c] for name, c in curves.items()])
    fig5 += [f"- {n}" for n in fig5_notes] + ["", "![Fig. 5](fig5_data_mode.png)", ""]

    steps = list(next(iter(timing_rows.values())))
    table4 = ["## Table 4 — timings", "",
              "Milliseconds, median wall clock / median CPU time of repeated runs on this machine "
              "(reconstruct and synthesize: one motion returned as a Motion, from a model truncated to "
              "a quarter of the DOFs; PCA: 26 components, reconstruction and E_total).", ""]
    table4 += _table(["step"] + list(timing_rows),
                     [[step] + [_milliseconds(*timing_rows[t][step]) for t in timing_rows] for step in steps])

    progress("Table 4 at the paper's sizes")
    table4 += ["### Table 4 beside the paper's: PCA and N-mode SVD at its sizes", "",
               "The paper's seconds (MATLAB, 1.66 GHz Core2 T5500) and ours, measured in this run "
               "(median wall / CPU ms) on the synthetic clip set at Table 4's size: PCA with as many "
               "components as the motion matrix's rows (SVD of the DOF x (frames·motions) matrix, "
               "components and coefficients), N-mode SVD (HOSVD) to the core.", ""]
    paper_times = paper_size_timings()
    table4 += _table(["motion matrix", "paper: PCA (s)", "ours: PCA (ms)", "paper ÷ ours", "core tensor",
                      "paper: N-mode SVD (s)", "ours: N-mode SVD (ms)", "paper ÷ ours"],
                     [[t["paper"]["motion_matrix"], t["paper"]["pca_seconds"], _milliseconds(*t["pca"]),
                       f"{float(t['paper']['pca_seconds']) / t['pca'][0]:.0f}", t["paper"]["core_tensor"],
                       t["paper"]["nmode_svd_seconds"], _milliseconds(*t["nmode_svd"]),
                       f"{float(t['paper']['nmode_svd_seconds']) / t['nmode_svd'][0]:.0f}"]
                      for t in paper_times], "lrrrlrrr")

    summary += _table(["tensor", "frame x DOF layout", "data layout", "reference clip", "features",
                       "stands for the paper's", "notes"], tensor_rows, "lllllll")
    lines += summary + paper_notes() + _comparison_section(comparisons) + sections + fig5 + table4
    if ratings:
        progress("visual ratings against E_mot")
        lines += ratings_section([row for csv in ratings for row in read_ratings_csv(csv)], out)
    lines += [f"Report generated in {time.perf_counter() - started:.1f} s.", ""]
    path = out / "report.md"
    with atomic_write(path, "w") as file:
        file.write("\n".join(lines))
    return path


def ratings_section(rows, out: Path) -> list[str]:
    """The report's "Visual ratings" section: the ratings' analysis written to ``out``, linked, and the
    E_mot from which ours are below "good" beside the paper's."""
    rows = list(rows)
    analysis = analyse_ratings(rows)
    below_good = analyse_ratings(rows, seen_from_grade=BELOW_GOOD_GRADE).threshold
    paper = paper_visibility_thresholds()
    page = write_ratings_analysis(analysis, out)
    rho = "-" if analysis.rho is None else f"{analysis.rho:.3f} (p = {analysis.p_value:.3g})"
    threshold = "not reached" if analysis.threshold is None else f"{analysis.threshold:.3f}°"
    return ["## Visual ratings", "",
            f"{analysis.n_rows} ratings ({len(analysis.points)} graded, {analysis.n_cannot_tell} "
            f"\"cannot tell\"); Spearman's rho of grade against E_mot {rho}; raters see a difference "
            f"(grade {analysis.seen_from_grade} or worse) above E_mot {threshold}. "
            f"Per rank setting: [{page.name}]({page.name}).", "",
            f"Rated below \"good\" (grade {BELOW_GOOD_GRADE} or worse) from E_mot {_degrees(below_good)} here; "
            "the paper's ratings against its E_total: from "
            + ", ".join(f"{_degrees(t)} ({name})" for name, t in paper.items()) + ".", ""]
