"""Pictures of scores: heatmaps of frame-pair matrices, drawn with matplotlib's Agg backend.

matplotlib is imported inside the functions (never at ``import fvvgraph``), and figures are built
on a private Agg canvas, so nothing touches pyplot's global state or needs a display.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Literal

import numpy as np

from fvvgraph._io import atomic_path
from fvvgraph.errors import InputError

__all__ = ["new_figure", "plot_score_heatmap", "save_figure"]

#: Matrices larger than this many cells per axis are shown min-pooled (so dark dips survive).
MAX_CELLS = 1200


def _min_pool(matrix: np.ndarray, factor: int) -> np.ndarray:
    """Block minima over ``factor x factor`` blocks (NaN only where a block is all NaN)."""
    rows, cols = matrix.shape
    pr, pc = -rows % factor, -cols % factor
    padded = np.pad(matrix, ((0, pr), (0, pc)), constant_values=np.nan)
    blocks = padded.reshape(padded.shape[0] // factor, factor, padded.shape[1] // factor, factor)
    finite = ~np.isnan(blocks)
    low = np.where(finite, blocks, np.inf).min(axis=(1, 3))
    return np.where(finite.any(axis=(1, 3)), low, np.nan)


def new_figure(width: float, height: float, *, dpi: int = 100,
               layout: Literal["constrained", "compressed", "tight"] | None = None) -> Any:
    """A matplotlib ``Figure`` (inches) on its own Agg canvas: no pyplot state, no display."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=dpi, layout=layout)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Any, path: str | os.PathLike[str]) -> Path:
    """Write ``fig`` atomically, in the format its suffix names (PNG when it has none)."""
    target = Path(path)
    with atomic_path(target) as tmp:
        fig.savefig(tmp, format=target.suffix.lstrip(".") or "png")
    return target


def plot_score_heatmap(
    matrix: np.ndarray,
    path: str | os.PathLike[str],
    *,
    title: str,
    xlabel: str,
    ylabel: str,
    matches: np.ndarray | None = None,
    units: str = "m summed over joints",
    dpi: int = 100,
) -> Path:
    """Write a PNG heatmap of a score matrix, darker where frames are more similar.

    Parameters
    ----------
    matrix : (Fa, Fb) float
        Scores (rows: frames of the first clip, drawn top to bottom; columns: frames of the
        second). NaN cells are drawn light grey. Matrices over :data:`MAX_CELLS` cells a side
        are min-pooled for display.
    path : path
        The PNG to write (atomically).
    title, xlabel, ylabel : str
        Figure title and axis labels (the x axis runs over columns, the y axis over rows).
    matches : (M, 2) int, optional
        Match points ``(i, j)`` (row, column) to mark.
    units : str
        Label of the colour bar.
    dpi : int
        Resolution.
    """
    data = np.asarray(matrix, dtype=np.float64)
    if data.ndim != 2 or 0 in data.shape:
        raise InputError(
            f"heatmap '{title}': expected a non-empty (Fa, Fb) matrix, got {data.shape}"
        )
    marks = np.zeros((0, 2)) if matches is None else np.asarray(matches, dtype=np.float64)
    if marks.size and (marks.ndim != 2 or marks.shape[1] != 2):
        raise InputError(f"heatmap '{title}': 'matches' must be (M, 2), got {marks.shape}")
    factor = max(1, int(np.ceil(max(data.shape) / MAX_CELLS)))
    shown = _min_pool(data, factor) if factor > 1 else data
    rows, cols = data.shape
    fig = new_figure(7.0, 6.0, dpi=dpi)
    ax = fig.add_subplot(1, 1, 1)
    cmap = _colormap()
    finite = shown[np.isfinite(shown)]
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    image = ax.imshow(
        np.ma.masked_invalid(shown), cmap=cmap, vmin=vmin, vmax=vmax if vmax > vmin else vmin + 1,
        origin="upper", interpolation="nearest", aspect="auto",
        extent=(-0.5, cols - 0.5, rows - 0.5, -0.5),
    )
    if marks.size:
        size = 12 if len(marks) <= 300 else 3  # many marks would hide the matrix
        ax.scatter(marks[:, 1], marks[:, 0], s=size, marker="o", facecolors="none",
                   edgecolors="#ff3b30", linewidths=0.8, label=f"match points ({len(marks)})")
        ax.legend(loc="upper right", fontsize="small", framealpha=0.8)
    ax.set_xlim(-0.5, cols - 0.5)
    ax.set_ylim(rows - 0.5, -0.5)
    ax.set_title(title + (f"  (min-pooled {factor}x{factor})" if factor > 1 else ""))
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    bar = fig.colorbar(image, ax=ax)
    bar.set_label(f"score, {units} (darker = more similar)")
    fig.tight_layout()
    return save_figure(fig, path)


def _colormap() -> Any:
    from matplotlib import colormaps

    return colormaps["magma"].with_extremes(bad="#d9d9d9")
