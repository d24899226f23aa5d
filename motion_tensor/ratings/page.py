"""The ratings analysis as a page: a markdown section and a plot of grades against E_mot."""

from __future__ import annotations

import io
import os
from collections.abc import Iterable
from pathlib import Path

from ..errors import FileWriteError
from ..files import atomic_write
from .csv_files import RatingRow
from .scale import RATING_SCALE
from .statistics import RatingsAnalysis, analyse_ratings

__all__ = ["ratings_markdown", "write_ratings_analysis"]


def _fixed(value: float | None, digits: int, kind: str = "f") -> str:
    return "–" if value is None else f"{value:.{digits}{kind}}"


def ratings_markdown(analysis: RatingsAnalysis, plot_name: str | None = "ratings.png") -> str:
    """The analysis as a markdown section: one table row per rank setting, the overall correlation."""
    lines = ["# Ratings against E_mot", "",
             f"{analysis.n_rows} rows: {len(analysis.points)} graded on the paper's scale "
             f"(1 excellent … 6 poor), {analysis.n_cannot_tell} 'cannot tell', "
             f"{analysis.n_unrated} not rated yet.", "",
             "| ranks | memory % | graded | cannot tell | unrated | E_mot min (°) | E_mot max (°) | "
             "mean grade | Spearman ρ | p |",
             "|:---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for s in analysis.settings:
        lines.append(f"| {s.ranks} | {_fixed(s.memory_percent, 2)} | {s.n_rated} | {s.n_cannot_tell} | "
                     f"{s.n_unrated} | {_fixed(s.e_mot_min, 4, 'g')} | {_fixed(s.e_mot_max, 4, 'g')} | "
                     f"{_fixed(s.mean_grade, 2)} | {_fixed(s.rho, 3)} | {_fixed(s.p_value, 3)} |")
    seen = analysis.seen_from_grade
    lines += ["", f"All graded ratings: Spearman ρ = {_fixed(analysis.rho, 3)} "
                  f"(p = {_fixed(analysis.p_value, 3)}, n = {len(analysis.points)}) between E_mot and grade.",
              "", (f"Raters see a difference (grade {seen} or worse) from E_mot = "
                   f"{analysis.threshold:.4g}° on: the smallest E_mot at which a monotone fit of the share "
                   f"of such grades exceeds one half." if analysis.threshold is not None else
                   f"No E_mot where most graded ratings are grade {seen} or worse: raters saw no "
                   f"consistent difference."), ""]
    if plot_name:
        lines += [f"![Ratings against E_mot]({plot_name})", ""]
    return "\n".join(lines)


def _plot(analysis: RatingsAnalysis, file) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4.5))
    markers = "osD^v<>pX*"
    for k, setting in enumerate(analysis.settings):
        points = [(e, g) for label, e, g in analysis.points if label == setting.ranks]
        if points:
            rho = "" if setting.rho is None else f", ρ = {setting.rho:.2f}"
            ax.scatter(*zip(*points), marker=markers[k % len(markers)], alpha=0.7,
                       label=f"{setting.ranks}{rho}")
    if analysis.threshold is not None:
        ax.axvline(analysis.threshold, color="0.4", linestyle="--",
                   label=f"difference seen from {analysis.threshold:.2f}°")
    ax.set_yticks(range(1, len(RATING_SCALE) + 1),
                  [f"{g} {name}" for g, (_, name, _) in enumerate(RATING_SCALE, start=1)])
    ax.set_ylim(len(RATING_SCALE) + 0.5, 0.5)  # best grade on top
    ax.set_xlabel("E_mot (degrees)")
    ax.set_ylabel("rating")
    rho = "" if analysis.rho is None else f" (Spearman ρ = {analysis.rho:.2f})"
    ax.set_title(f"Ratings against E_mot{rho}")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(file, format="png", dpi=120)
    plt.close(fig)


def write_ratings_analysis(ratings: RatingsAnalysis | Iterable[RatingRow], out: str | os.PathLike,
                           seen_from_grade: int = 3) -> Path:
    """Write ``out/ratings.md`` and ``out/ratings.png`` (matplotlib) for an analysis or rows.

    Returns the path of the markdown file.
    """
    analysis = ratings if isinstance(ratings, RatingsAnalysis) else \
        analyse_ratings(ratings, seen_from_grade)
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise FileWriteError(out, f"cannot make the folder ({err.strerror or err})", err.errno) from None
    picture = io.BytesIO()
    _plot(analysis, picture)
    with atomic_write(out / "ratings.png", "wb") as file:
        file.write(picture.getvalue())
    markdown = out / "ratings.md"
    with atomic_write(markdown, "w") as file:
        file.write(ratings_markdown(analysis))
    return markdown
