"""The paper's tables and plots for real HDM05 tensors, beside the paper's own numbers.

Krüger, Tautges, Müller & Weber, "Multi-Mode Tensor Representation of Motion
Data", JVRB 5(5), 2008, §4.3-4.6.  ``python -m motion_tensor report --data DIR
--out DIR`` builds the tensors

(i)   grabHighR: actor (5) x repetition (3);
(ii)  style {grabHighR, depositFloorR} x actor (5) x repetition (3) -- reaching
      high against reaching low, like the paper's grab styles;
(iii) hopBothLegs1hops and jogLeftCircle4StepsRstart, actor x repetition;
(iv)  per class, every actor with 3 takes x 3 repetitions, at least 12 motions
      where the data has them (the paper's Fig. 5),

and writes ``DIR/report.md`` with

- per tensor, core dimension, core entries, core %, memory % and E_total
  (HOSVD and HOOI) when truncating each mode and pairs of modes, in the data
  layout and the frame x DOF layout (technical and natural modes); every row
  at a setting of the paper's Tables 1-2 carries that row's setting, printed
  memory %, E_total and visual rating (:mod:`motion_tensor.report.paper`, the
  paper's figures kept as reference data) and the memory % the formula gives
  on the paper's tensor;
- a summary, ours ÷ paper per comparable setting, with the paper's raw cosine
  warping and with the default unit-scaled one, and why a ratio is far off;
- the PCA comparison of Fig. 6: multi-mode truncation against PCA components
  (centred and uncentred) at equal memory budgets, with the measured proof
  that DOF-only truncation equals uncentred PCA, the quaternion against the
  Euler representation (§4.4), and, as the paper ran it, the Euler
  representation at equal numbers of components;
- Fig. 5: E_total against the data-mode rank per class;
- Table 4: timings of tensor construction, HOSVD, PCA and reconstruction, and
  PCA and N-mode SVD at the paper's sizes beside its times;
- with ratings CSVs, their analysis, its visibility threshold beside the
  paper's,

plus PNG plots (matplotlib, a report dependency only, not needed in Blender).

Every tensor of the tables uses the quaternion representation at 30 Hz,
aligned by the paper's preprocessing (orientation filter, multiscale DTW on the
physics features the paper chooses for the class, ``features="auto"``, on the
paper's cosine of the raw vectors, ``group_size=None``, not the library's
default unit-scaled 3-vectors; root normalisation: the first frame facing +x)
to its first clip.  Actors with fewer takes than a tensor needs are left out,
and the report says so.
"""

from __future__ import annotations

import inspect
import io
import itertools
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import MotionTensorError
from ..files import atomic_write
from ..formats import load_many
from ..ratings import analyse_ratings, read_ratings_csv, write_ratings_analysis
from ..skeleton import Motion
from ..tensor.build import MotionTensor, build_tensor
from ..tensor.decomposition import hosvd
from ..tensor.metrics import (euler_error, pca_baseline, pca_curve, pca_memory_percent,
                             pca_reconstructions)
from ..tensor.model import MotionModel
from .paper import (BELOW_GOOD_GRADE, PAPER_CITATION, PAPER_TENSORS, WALK_FRAME_DOF_ROWS_SHAPE, PaperRow,
                    paper_counterpart, paper_rows, paper_settings, paper_table4, paper_visibility_thresholds)

__all__ = ["TensorSpec", "REPORT_TENSORS", "FIG5_CLASSES", "class_clips", "truncation_rows",
           "pca_comparison", "representation_rows", "equal_component_rows", "data_mode_curve",
           "timings", "paper_size_timings", "write_report", "paper_notes", "paper_counterpart",
           "comparison_rows", "PAPER_TENSORS", "paper_rows"]

TECHNICAL_FRACTIONS = (0.75, 0.5, 0.25, 0.1)
#: The paper's warping cost (the cosine of the raw feature vectors), which the tables use, and the
#: library's default (unit-scaled 3-vectors), which the summary sets beside it.
PAPER_GROUP_SIZE = None
DEFAULT_GROUP_SIZE = 3
#: Ours ÷ paper outside this band gets a sentence saying why.
RATIO_BAND = (0.8, 1.25)
HOOI_SWEEPS = 10
FIG5_CLASSES = ("depositFloorR", "elbowToKnee1RepsLelbowStart", "grabHighR", "hopBothLegs1hops",
                "jogLeftCircle4StepsRstart", "lieDownFloor", "rotateArmsBothBackward1Reps",
                "squat1Reps", "throwBasketball")


@dataclass
class TensorSpec:
    """One tensor of the report: which classes, how many actors and takes."""

    key: str
    title: str
    classes: tuple[str, ...]
    n_actors: int | None = None
    n_repetitions: int = 3
    notes: list[str] = field(default_factory=list)
    #: The class of the paper's tensor it stands for ("walk": Table 1, "grab": Table 2).
    paper_class: str | None = None


REPORT_TENSORS = (
    TensorSpec("grab", "(i) grabHighR: actor x repetition", ("grabHighR",), paper_class="grab"),
    TensorSpec("grab_deposit", "(ii) style {grabHighR, depositFloorR} x actor x repetition",
               ("grabHighR", "depositFloorR"), paper_class="grab"),
    TensorSpec("hop", "(iii) hopBothLegs1hops: actor x repetition", ("hopBothLegs1hops",),
               paper_class="walk"),
    TensorSpec("jog", "(iii) jogLeftCircle4StepsRstart: actor x repetition",
               ("jogLeftCircle4StepsRstart",), paper_class="walk"),
)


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


def class_clips(data: Path, classes, n_actors: int | None = None, n_repetitions: int = 3,
                notes: list[str] | None = None) -> list[Motion]:
    """Takes ``1..n_repetitions`` of the actors who have that many takes of every class.

    Actors are taken in alphabetical order, at most ``n_actors``; the ones
    left out are described in ``notes``.
    """
    folder = Path(data) / "hdm05" / "cut_amc"
    by_class = {}
    for name in classes:
        if not (folder / name).is_dir():
            raise MotionTensorError(f"{folder / name}: no HDM05 clips of class {name!r} "
                                    "(expected <data>/hdm05/cut_amc/<class>/*.amc)")
        by_class[name] = load_many(folder / name)
    takes = {name: {} for name in classes}
    for name, motions in by_class.items():
        for m in motions:
            takes[name].setdefault(m.labels["actor"], []).append(m)
    actors = sorted(set.intersection(*(set(t) for t in takes.values())))
    complete = [a for a in actors if all(len(takes[c][a]) >= n_repetitions for c in classes)]
    short = sorted(set().union(*(set(t) for t in takes.values())) - set(complete))
    chosen = complete[:n_actors] if n_actors else complete
    if notes is not None and short:
        notes.append(f"left out (fewer than {n_repetitions} takes of {', '.join(classes)}): "
                     f"{', '.join(short)}")
    if not chosen:
        raise MotionTensorError(f"no actor has {n_repetitions} takes of {', '.join(classes)} under {folder}")
    return [m for c in classes for a in chosen for m in takes[c][a]
            if m.labels["repetition"] <= n_repetitions]


def _levels(mode: str, size: int) -> list[int]:
    """Truncation ranks of a mode for the tables: fractions of technical modes, n-1..1 of natural
    ones (the paper's settings are added by :func:`truncation_rows`)."""
    if mode in ("frame", "dof", "data"):
        return sorted({max(1, round(f * size)) for f in TECHNICAL_FRACTIONS} - {size}, reverse=True)
    return list(range(size - 1, 0, -1))


def _pair_levels(mode: str, size: int) -> list[int]:
    """The two ranks per mode used in the tables' pairs (a mild and a strong truncation)."""
    if mode in ("frame", "dof", "data"):
        return [max(1, round(0.5 * size)), max(1, round(0.25 * size))]
    return sorted({size - 1, max(1, size // 2)}, reverse=True) if size > 1 else []


def truncation_rows(model: MotionModel, modes, paper_class: str | None = None) -> list[dict]:
    """Rows of a truncation table: each mode of ``modes`` alone at several ranks, then pairs.

    The ranks are the report's own (fractions of technical modes, every rank
    of natural ones, two per mode in pairs) and ours at the settings of the
    paper's Tables 1-2 (:func:`~motion_tensor.report.paper.paper_settings`).
    Each row holds the truncated ranks, core dimension and entries, core %,
    memory %, E_total of the truncated HOSVD and of HOOI at the same ranks,
    and the paper's counterpart (a :class:`~motion_tensor.report.paper.PaperRow`
    of :func:`~motion_tensor.report.paper.paper_counterpart` for
    ``paper_class``, or None).
    """
    full = model.full_ranks
    layout = model.tensor.layout
    paper = paper_settings(layout, full, modes, paper_class)
    settings = [{}]
    for mode in modes:
        ranks = set(_levels(mode, full[mode])) | {s[mode] for s in paper if list(s) == [mode]}
        settings += [{mode: r} for r in sorted(ranks, reverse=True)]
    for a, b in itertools.combinations(modes, 2):
        settings += [{a: ra, b: rb} for ra in _pair_levels(a, full[a]) for rb in _pair_levels(b, full[b])]
    settings += [s for s in paper if len(s) > 1 and s not in settings]
    total = int(np.prod(model.tensor.data.shape))
    rows = []
    for ranks in settings:
        truncated = model.truncate(ranks)
        hooi = MotionModel(model.tensor, ranks, method="hooi") if ranks else truncated
        core_entries = int(np.prod(truncated.core.shape))
        rows.append({
            "ranks": dict(ranks),
            "truncated": ", ".join(f"{m} {r}" for m, r in ranks.items()) or "none (full rank)",
            "core": " x ".join(str(r) for r in truncated.core.shape), "entries": core_entries,
            "core_percent": 100.0 * core_entries / total, "memory_percent": truncated.memory_percent(),
            "e_hosvd": truncated.e_total(), "e_hooi": hooi.e_total(),
            "residual_hosvd": float(np.linalg.norm(truncated.reconstruction() - model.tensor.data)),
            "residual_hooi": float(np.linalg.norm(hooi.reconstruction() - model.tensor.data)),
            "paper": paper_counterpart(layout, ranks, full, paper_class),
        })
    return rows


def pca_comparison(model: MotionModel) -> dict:
    """Multi-mode truncation against PCA at equal memory budgets (the paper's Fig. 6).

    Returns the grid of multi-mode truncations (frame x DOF ranks, natural
    modes full), the PCA curves (uncentred and centred, every k), the best
    of each at a set of memory budgets, and the largest difference between
    DOF-only truncation and uncentred PCA over all k.
    """
    tensor = model.tensor
    full = model.full_ranks
    fractions = (1.0, 0.75, 0.5, 0.35, 0.25, 0.15, 0.1, 0.05)
    grid = []
    for ff, fd in itertools.product(fractions, fractions):
        ranks = {"frame": max(1, round(ff * full["frame"])), "dof": max(1, round(fd * full["dof"]))}
        truncated = model.truncate(ranks)
        grid.append({"frame": ranks["frame"], "dof": ranks["dof"],
                     "memory_percent": truncated.memory_percent(), "e_total": truncated.e_total()})
    ks = range(1, tensor.n_dofs + 1)
    pca = {name: list(zip([pca_memory_percent(tensor, k, centered) for k in ks],
                          pca_curve(tensor, ks, centered)))
           for name, centered in (("uncentred", False), ("centred", True))}
    difference = 0.0
    for k, data in pca_reconstructions(tensor, ks):
        difference = max(difference, float(np.max(np.abs(model.truncate({"dof": k}).reconstruction() - data))))
    budgets = (2, 5, 10, 15, 20, 30, 40, 60, 80, 100)
    table = []
    for budget in budgets:
        fits = [g for g in grid if g["memory_percent"] <= budget]
        best = min(fits, key=lambda g: g["e_total"]) if fits else None
        row = {"budget": budget, "multimode": best}
        for name, curve in pca.items():
            within = [(k + 1, e) for k, (mem, e) in enumerate(curve) if mem <= budget]
            row[name] = within[-1] if within else None
        table.append(row)
    return {"grid": grid, "pca": pca, "table": table, "dof_pca_difference": difference}


def representation_rows(clips: list[Motion], fractions=(1.0, 0.75, 0.5, 0.25)) -> list[dict]:
    """Quaternion against Euler representation when truncating the DOF mode (§4.4).

    For each fraction of the DOF rank, E_total (rotation angle) and the mean
    absolute Euler-angle error over the file's DOFs, per representation.
    """
    rows = []
    for representation in ("quaternion", "euler"):
        tensor = build_tensor(clips, representation=representation, group_size=PAPER_GROUP_SIZE)
        model = MotionModel(tensor)
        for fraction in fractions:
            rank = max(1, round(fraction * tensor.n_dofs))
            truncated = model.truncate({"dof": rank})
            euler = np.mean([euler_error(tensor.motion(c), truncated.reconstruct(c)) for c in tensor.cells()])
            rows.append({"representation": representation, "dof": f"{rank} of {tensor.n_dofs}",
                         "memory_percent": truncated.memory_percent(), "e_total": truncated.e_total(),
                         "euler_error": float(euler)})
    return rows


def equal_component_rows(clips: list[Motion], ks=(40, 30, 20, 10, 5)) -> list[dict]:
    """The Fig. 6 comparison as the paper ran it: Euler angles, equal numbers of components.

    For each ``k``: E_total and memory % of PCA with ``k`` components
    (centred, uncentred) and of the multi-mode model with the DOF mode at
    rank ``k`` (which is uncentred PCA) and the frame mode also halved.
    """
    tensor = build_tensor(clips, representation="euler", group_size=PAPER_GROUP_SIZE)
    model = MotionModel(tensor)
    half_frames = max(1, round(0.5 * model.full_ranks["frame"]))
    ks = [k for k in ks if k <= tensor.n_dofs]
    centred, uncentred = pca_curve(tensor, ks, True), pca_curve(tensor, ks, False)
    rows = []
    for k, e_centred, e_uncentred in zip(ks, centred, uncentred):
        both = model.truncate({"dof": k, "frame": half_frames})
        rows.append({"k": k, "pca_centred": (pca_memory_percent(tensor, k, True), e_centred),
                     "pca_uncentred": (pca_memory_percent(tensor, k, False), e_uncentred),
                     "dof_frame": (half_frames, both.memory_percent(), both.e_total())})
    return rows


def data_mode_curve(tensor: MotionTensor) -> list[tuple[int, float, float]]:
    """(data rank, memory %, E_total) for every data-mode rank of a ``layout="data"`` tensor."""
    model = MotionModel(tensor)
    return [(r, model.truncate({"data": r}).memory_percent(), model.truncate({"data": r}).e_total())
            for r in range(1, model.full_ranks["data"] + 1)]


def run_times(function: Callable, repeats: int = 7) -> tuple[list[float], list[float]]:
    """Wall-clock and process CPU seconds of each of ``repeats`` calls, after a warm-up call."""
    function()
    wall, cpu = [], []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        function()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return wall, cpu


def interleaved_times(functions: Sequence[Callable], repeats: int) -> list[list[float]]:
    """Wall seconds of each function per round, the functions called in turn, after one warm-up round.

    Alternating the calls puts the functions under the same load, so their ratio holds on a busy machine.
    """
    for function in functions:
        function()
    times = [[] for _ in functions]
    for _ in range(repeats):
        for function, record in zip(functions, times):
            start = time.perf_counter()
            function()
            record.append(time.perf_counter() - start)
    return times


def median_times(function: Callable, repeats: int = 7) -> tuple[float, float]:
    """Median wall-clock and process CPU seconds of ``function()`` after a warm-up call.

    On a shared machine the wall clock includes waiting for a core; the CPU
    time is what the call costs when it has one (summed over BLAS threads).
    """
    wall, cpu = run_times(function, repeats)
    return statistics.median(wall), statistics.median(cpu)


def timings(tensor: MotionTensor, data_tensor: MotionTensor, build_seconds: float) -> dict:
    """(wall, CPU) seconds of the Table 4 steps on one tensor (medians of a few runs)."""
    model = MotionModel(tensor).truncate({"dof": max(1, tensor.n_dofs // 4)})
    cell = tensor.cells()[0]
    weights = {m: np.full(len(v), 1.0 / len(v)) for m, v in tensor.labels.items()}
    return {
        "build (preprocess + align + stack), one run": (build_seconds, float("nan")),
        "HOSVD, frame x DOF layout": median_times(lambda: hosvd(tensor.data)),
        "HOSVD, data layout": median_times(lambda: hosvd(data_tensor.data)),
        "PCA (26 components) + reconstruction": median_times(lambda: pca_baseline(tensor, 26)),
        "reconstruct one motion": median_times(lambda: model.reconstruct(cell), 50),
        "synthesize one motion": median_times(lambda: model.synthesize(weights), 50),
        "E_total of a model": median_times(model.e_total),
    }


def _pca_model(matrix: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """``k`` principal components of the DOF x (frames·motions) matrix and its coefficients (uncentred)."""
    components = np.linalg.svd(matrix, full_matrices=False)[0][:, :k]
    return components, components.T @ matrix


def paper_size_timings(repeats: int = 7) -> list[dict]:
    """Table 4 beside ours: PCA and N-mode SVD at the paper's sizes, measured now.

    The tensor is the synthetic clip set at the paper's Table 4 size, 95
    frames x 119 quaternion DOFs x 4 actors x 3 styles x 2 repetitions (the
    times depend on the sizes only).  Per row of Table 4: the paper's
    seconds and our median wall / CPU seconds of the PCA with as many
    components as its motion matrix has rows (:func:`_pca_model`) and of the
    N-mode SVD to its core (:func:`~motion_tensor.tensor.decomposition.hosvd`).
    """
    from ..synthetic import synthetic_motions
    from ..tensor.metrics import _dof_matrix
    tensor = build_tensor(synthetic_motions(n_actors=4, n_styles=3, n_repetitions=2, n_frames=95),
                          align=None)
    matrix = _dof_matrix(tensor)
    rows = []
    for paper in paper_table4():
        k, columns = (int(n) for n in paper["motion_matrix"].split("x"))
        core = tuple(int(n) for n in paper["core_tensor"].split("x"))
        if columns != matrix.shape[1] or core[0] != tensor.data.shape[0] or core[2:] != tensor.data.shape[2:]:
            raise MotionTensorError(f"Table 4 row {paper}: not of the {tensor.data.shape} tensor")
        rows.append({"paper": paper, "shape": tensor.data.shape,
                     "pca": median_times(lambda: _pca_model(matrix, k), repeats),
                     "nmode_svd": median_times(lambda: hosvd(tensor.data, core), repeats)})
    return rows


def _mode_energy_beyond(model: MotionModel, mode: str, rank: int) -> float:
    """The share of the tensor's energy (squared norm) in the mode's HOSVD components past ``rank``."""
    axis = model.tensor.modes.index(mode)
    core = model.truncate({}).core
    energy = np.sum(core ** 2, axis=tuple(a for a in range(core.ndim) if a != axis))
    return float(energy[rank:].sum() / energy.sum())


def _why(spec: TensorSpec, paper: PaperRow, ranks: dict, full: dict, model: MotionModel, ratio: float) -> str:
    """One sentence on why ours ÷ the paper's E_total is ``ratio`` (outside :data:`RATIO_BAND`)."""
    reasons = []
    styles = {"walk": "4 walking styles", "grab": "3 grab heights"}[paper.motion_class]
    if spec.paper_class != paper.motion_class:
        reasons.append(f"other classes ({' and '.join(spec.classes)} against the paper's "
                       f"{paper.motion_class}, {styles}; the data has no walk or cartwheel clips)")
    else:
        reasons.append(f"other classes ({' and '.join(spec.classes)} against the paper's {styles})")
    motions, paper_motions = model.tensor.n_motions, int(np.prod(PAPER_TENSORS[paper.table].data[1:]))
    for mode, rank in ranks.items():
        ours, theirs = full[mode], paper.full[mode]
        if mode == "data" and ours < theirs:
            reasons.append(f"fewer motions ({ours} against {theirs}: rank {rank} keeps {rank} basis motions "
                           f"where the paper's {paper.ranks[mode]} keeps {paper.ranks[mode]})")
        elif mode == "frame" and ours != theirs:
            reasons.append(f"other frame counts ({ours} frames against {theirs}: frame rank {rank} "
                           f"for the paper's {paper.ranks[mode]})")
        elif mode == "repetition":
            reasons.append(f"repetitions that differ more (separate HDM05 takes: "
                           f"{100 * _mode_energy_beyond(model, mode, rank):.2f} % of our tensor's energy "
                           f"lies in its repetition components past {rank})")
        elif mode in ("actor", "style") and ours < theirs:
            reasons.append(f"fewer {mode}s ({ours} against {theirs})")
    if "data" not in ranks and motions < paper_motions:
        reasons.append(f"fewer motions ({motions} against {paper_motions}: fewer poses for the same "
                       "components to carry)")
    corrected = "repair_glitches" in inspect.signature(build_tensor).parameters
    if corrected and ratio < 1:
        reasons.append("the quaternion sign and capture-glitch corrections of issue 21 (\"What the animator "
                       "sees, part 1\"), which the paper's tensors lack: sign flips and glitches raise "
                       "E_total at truncated ranks")
    elif not corrected and ratio > 1:
        reasons.append("no quaternion sign and capture-glitch corrections yet (issue 21, \"What the animator "
                       "sees, part 1\"): sign flips and glitches raise our E_total at truncated ranks")
    direction = "higher" if ratio > 1 else "lower"
    return f"Ours {direction} ({_ratio_text(ratio)}): " + "; ".join(reasons) + "."


def _ratio_text(ratio: float | None) -> str:
    return "-" if ratio is None else ("∞" if np.isinf(ratio) else f"{ratio:.2f}")


#: Below this E_total (°) the paper's four decimals leave no ratio: 0.0001 may be anything from 0.00005
#: to 0.00015.
RATIO_FLOOR_DEG = 0.01


def comparison_rows(spec: TensorSpec, rows: dict[str, list[dict]], models: dict[str, MotionModel],
                    default_models: dict[str, MotionModel]) -> list[dict]:
    """Ours ÷ the paper's E_total for every row of ours with a counterpart in the paper.

    ``rows`` are :func:`truncation_rows` per layout (``"data"``,
    ``"frame_dof"``) of ``models``, the tensors warped with the paper's raw
    cosine; ``default_models`` the same tensors warped with the default
    unit-scaled 3-vectors.  Each result holds the paper's row, our setting,
    both E_total values of ours and their ratios to the paper's (None when
    both are below :data:`RATIO_FLOOR_DEG`; inf when only the paper's is 0),
    and a sentence when the raw ratio is outside :data:`RATIO_BAND`.
    """
    result = []
    for layout, table in rows.items():
        for row in table:
            paper = row["paper"]
            if paper is None:
                continue
            theirs = float(paper.e_total)
            ours = row["e_hosvd"]
            default = default_models[layout].truncate(row["ranks"]).e_total()

            def ratio(value):
                if max(value, theirs) < RATIO_FLOOR_DEG:
                    return None
                return value / theirs if theirs > 0 else float("inf")
            raw = ratio(ours)
            off = raw is not None and not RATIO_BAND[0] <= raw <= RATIO_BAND[1]
            full = models[layout].full_ranks
            result.append({"tensor": spec.title, "layout": layout, "setting": row["truncated"], "paper": paper,
                           "e_raw": ours, "e_default": default, "ratio_raw": raw, "ratio_default": ratio(default),
                           "why": _why(spec, paper, row["ranks"], full, models[layout], raw) if off else
                           (f"both below {RATIO_FLOOR_DEG}°: nearly lossless, no ratio at the paper's "
                            "four decimals" if raw is None else "")})
    return result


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
             _ratio_text(c["ratio_raw"]), f"{c['e_default']:.4f}", _ratio_text(c["ratio_default"]), c["why"]]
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


def _new_axes():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt.subplots(figsize=(7, 4.5))


def _save_plot(fig, ax, path: Path, title: str, xlabel: str = "memory (% of the tensor)",
               legend_size: float | None = None) -> None:
    """Label an E_total plot, write it as a PNG and release the figure."""
    import matplotlib.pyplot as plt
    ax.set_xlabel(xlabel)
    ax.set_ylabel("E_total (degrees)")
    ax.set_title(title)
    ax.legend(fontsize=legend_size)
    fig.tight_layout()
    picture = io.BytesIO()
    fig.savefig(picture, format="png", dpi=120)
    plt.close(fig)
    with atomic_write(path, "wb") as file:
        file.write(picture.getvalue())


def _plot_pca(comparison: dict, title: str, path: Path) -> None:
    fig, ax = _new_axes()
    grid = comparison["grid"]
    ax.scatter([g["memory_percent"] for g in grid], [g["e_total"] for g in grid], s=10, c="0.6",
               label="multi-mode truncations (frame x DOF)")
    frontier = [(r["budget"], r["multimode"]["e_total"]) for r in comparison["table"] if r["multimode"]]
    ax.plot(*zip(*frontier), "k-o", ms=3, label="multi-mode, best within budget")
    for name, style in (("uncentred", "b-"), ("centred", "r--")):
        ax.plot(*zip(*comparison["pca"][name]), style, label=f"PCA, {name}")
    ax.set_xlim(0, 105)
    ax.set_ylim(bottom=0)
    _save_plot(fig, ax, path, title)


def _plot_fig5(curves: dict, path: Path) -> None:
    fig, ax = _new_axes()
    for name, curve in curves.items():
        ax.plot([r for r, _, _ in curve], [e for _, _, e in curve], "-o", ms=3, label=name)
    _save_plot(fig, ax, path, "Data-mode truncation, 3 repetitions of every actor per class (Fig. 5)",
               xlabel="data-mode rank", legend_size=7)


def _plot_modes(rows: list[dict], title: str, path: Path) -> None:
    fig, ax = _new_axes()
    singles: dict[str, list[tuple[float, float]]] = {}
    for r in rows[1:]:
        if "," not in r["truncated"]:
            singles.setdefault(r["truncated"].split()[0], []).append((r["memory_percent"], r["e_hosvd"]))
    for mode, points in singles.items():
        ax.plot(*zip(*sorted(points)), "-o", ms=3, label=f"truncating {mode}")
    _save_plot(fig, ax, path, title)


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
        _plot_modes(table2 + table3[1:], spec.title, out / f"truncation_{spec.key}.png")
        section += [f"![truncation curves](truncation_{spec.key}.png)", ""]
        if spec.key == pca_tensor:
            progress("  PCA comparison")
            comparison = pca_comparison(model)
            _plot_pca(comparison, f"Multi-mode truncation vs PCA\n{spec.title}", out / "fig6_pca.png")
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
    _plot_fig5(curves, out / "fig5_data_mode.png")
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
