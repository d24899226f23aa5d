"""The report's PNG plots (matplotlib, a report dependency only, imported when a plot is drawn)."""

from __future__ import annotations

import io
from pathlib import Path

from ..files import atomic_write

__all__ = ["plot_pca", "plot_fig5", "plot_modes"]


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


def plot_pca(comparison: dict, title: str, path: Path) -> None:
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


def plot_fig5(curves: dict, path: Path) -> None:
    fig, ax = _new_axes()
    for name, curve in curves.items():
        ax.plot([r for r, _, _ in curve], [e for _, _, e in curve], "-o", ms=3, label=name)
    _save_plot(fig, ax, path, "Data-mode truncation, 3 repetitions of every actor per class (Fig. 5)",
               xlabel="data-mode rank", legend_size=7)


def plot_modes(rows: list[dict], title: str, path: Path) -> None:
    fig, ax = _new_axes()
    singles: dict[str, list[tuple[float, float]]] = {}
    for r in rows[1:]:
        if "," not in r["truncated"]:
            singles.setdefault(r["truncated"].split()[0], []).append((r["memory_percent"], r["e_hosvd"]))
    for mode, points in singles.items():
        ax.plot(*zip(*sorted(points)), "-o", ms=3, label=f"truncating {mode}")
    _save_plot(fig, ax, path, title)
