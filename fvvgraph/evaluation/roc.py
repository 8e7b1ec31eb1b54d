"""ROC curves and AUC of detector scores against a binary ground truth.

The detector's score is a distance: **lower means more similar**, so a cell is predicted similar
when its score is at most a threshold. ``roc_curve`` sweeps that threshold over every distinct
score; :func:`auc` is the Mann–Whitney statistic, the probability that a similar cell scores
lower than a dissimilar one, ties counting one half — exactly the trapezoidal area under the
curve. Where the ground truth has no positive or no negative cell the curve does not exist and
both return ``None`` (the blanks of the paper's Table 1).

Cells whose score is NaN (a frame the detector could not triangulate) count as never similar
(score ``+inf``); cells whose ground truth is missing are left out.

Which cells a clip pair contributes (:func:`pair_cells`): all ``Fa x Fb`` cells for two clips;
for a clip with itself the upper triangle ``i < j`` — each unordered pair of frames once, and
not the diagonal, whose cells are similar by construction in both the ground truth and the
detector and would only inflate the area. Every preset is evaluated on the same cells.
"""

from __future__ import annotations

import numpy as np

from fvvgraph.errors import InputError

__all__ = ["auc", "pair_cells", "roc_curve"]


def _prepare(scores: np.ndarray, positive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    s = np.asarray(scores, dtype=np.float64)
    y = np.asarray(positive)
    if s.shape != y.shape:
        raise InputError(f"roc: 'scores' {s.shape} and 'positive' {y.shape} must have one shape")
    s = s.reshape(-1)
    y = y.reshape(-1)
    if y.dtype.kind == "f":
        keep = ~np.isnan(y)
        s, y = s[keep], y[keep]
    y = y.astype(bool)
    s = np.where(np.isnan(s), np.inf, s)
    return s, y


def roc_curve(
    scores: np.ndarray, positive: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The ROC curve of ``scores`` (lower = more similar) against ``positive``.

    Parameters
    ----------
    scores : (...) float
        Detector scores, any unit.
    positive : (...) bool (or float with NaN for unknown)
        Ground truth: True where the cell is similar.

    Returns
    -------
    fpr, tpr : (K,) float64
        From (0, 0) to (1, 1): rates of cells with ``score <= threshold``.
    thresholds : (K,) float64
        ``-inf`` for the first point, then each distinct score in increasing order.
    None if there is no positive or no negative cell.
    """
    s, y = _prepare(scores, positive)
    n_pos = int(y.sum())
    n_neg = int(y.size - n_pos)
    if n_pos == 0 or n_neg == 0:
        return None
    order = np.argsort(s, kind="mergesort")
    s, y = s[order], y[order]
    last = np.flatnonzero(np.r_[s[1:] != s[:-1], True])  # last index of each distinct score
    tp = np.cumsum(y)[last]
    fp = (last + 1) - tp
    fpr = np.r_[0.0, fp / n_neg]
    tpr = np.r_[0.0, tp / n_pos]
    return fpr, tpr, np.r_[-np.inf, s[last]]


def auc(scores: np.ndarray, positive: np.ndarray) -> float | None:
    """Area under the ROC curve by the Mann–Whitney U statistic, ties counting one half.

    Parameters
    ----------
    scores : (...) float
        Lower = more similar.
    positive : (...) bool (or float with NaN for unknown)

    Returns
    -------
    float in [0, 1], or None where there is no positive or no negative cell.
    """
    from scipy.stats import rankdata

    s, y = _prepare(scores, positive)
    n_pos = int(y.sum())
    n_neg = int(y.size - n_pos)
    if n_pos == 0 or n_neg == 0:
        return None
    ranks = rankdata(s)  # average ranks for ties
    u_neg = ranks[~y].sum() - n_neg * (n_neg + 1) / 2.0  # pairs with neg above pos (+ ties / 2)
    return float(u_neg / (n_pos * n_neg))


def pair_cells(n_a: int, n_b: int, same_clip: bool) -> np.ndarray:
    """``(n_a, n_b) bool``: the cells a clip pair contributes to its ROC (module docstring)."""
    if same_clip:
        if n_a != n_b:
            raise InputError(f"roc: a clip with itself must be square, got {n_a}x{n_b}")
        return np.triu(np.ones((n_a, n_b), dtype=bool), k=1)
    return np.ones((n_a, n_b), dtype=bool)
