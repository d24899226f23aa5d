"""The report's numbers: truncation tables, the PCA comparison, representations, Fig. 5, timings, and ours
against the paper's per comparable setting (rows as dicts; :mod:`.markdown` writes them).

The tensors (:data:`REPORT_TENSORS`) and how they are built are described in
:mod:`motion_tensor.report`.
"""

from __future__ import annotations

import inspect
import itertools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import MotionTensorError
from ..formats import load_many
from ..skeleton import Motion
from ..stopwatch import median_times
from ..tensor.build import MotionTensor, build_tensor
from ..tensor.decomposition import hosvd
from ..tensor.metrics import (euler_error, pca_baseline, pca_curve, pca_memory_percent,
                             pca_reconstructions)
from ..tensor.model import MotionModel
from .paper import PAPER_TENSORS, PaperRow, paper_counterpart, paper_settings, paper_table4

__all__ = ["TensorSpec", "REPORT_TENSORS", "FIG5_CLASSES", "class_clips", "truncation_rows",
           "pca_comparison", "representation_rows", "equal_component_rows", "data_mode_curve",
           "timings", "paper_size_timings", "comparison_rows", "ratio_text"]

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
    return f"Ours {direction} ({ratio_text(ratio)}): " + "; ".join(reasons) + "."


def ratio_text(ratio: float | None) -> str:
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
