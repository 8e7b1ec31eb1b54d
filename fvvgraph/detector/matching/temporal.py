"""The paper's temporal filter: average static scores along the matrix diagonals.

``S_w(i, j) = mean(S_s(i - t, j - t), …, S_s(i + t, j + t))`` compares the motion around two
frames, not only their poses: a pose matched while the arms swing the other way scores badly once
its neighbours are included.
"""

from __future__ import annotations

import numpy as np

from fvvgraph.errors import InputError

__all__ = ["temporal_filter"]


def temporal_filter(d: np.ndarray, window: int) -> np.ndarray:
    """Mean of each cell and its ``window`` neighbours before and after along the diagonal.

    Parameters
    ----------
    d : (Fa, Fb) float
        Static scores ``S_s`` (any unit; NaN where unknown).
    window : int, frames
        Half-width ``t`` of the window (the paper: 2). ``0`` returns a copy.

    Returns
    -------
    (Fa, Fb) float64
        ``S_w``. **Borders**: near the edges of the matrix the mean is over the diagonal cells
        that exist (fewer than ``2 t + 1``). **NaN**: NaN cells are left out of the mean; a cell
        whose whole window is NaN stays NaN.
    """
    scores = np.asarray(d, dtype=np.float64)
    if scores.ndim != 2:
        raise InputError(f"temporal_filter: 'd' must be a (Fa, Fb) matrix, got {scores.shape}")
    if isinstance(window, bool) or int(window) != window or window < 0:
        raise InputError(f"temporal_filter: 'window' must be an integer >= 0, got {window!r}")
    window = int(window)
    if window == 0:
        return scores.copy()
    finite = ~np.isnan(scores)
    values = np.where(finite, scores, 0.0)
    total = values.copy()
    count = finite.astype(np.float64)
    rows, cols = scores.shape
    for shift in range(1, min(window, min(rows, cols) - 1) + 1):
        # Cell (i, j) gains (i + shift, j + shift) and (i - shift, j - shift) where they exist.
        total[: rows - shift, : cols - shift] += values[shift:, shift:]
        count[: rows - shift, : cols - shift] += finite[shift:, shift:]
        total[shift:, shift:] += values[: rows - shift, : cols - shift]
        count[shift:, shift:] += finite[: rows - shift, : cols - shift]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / count, np.nan)
