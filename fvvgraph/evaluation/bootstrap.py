"""Confidence intervals of the AUCs: a bootstrap over detection seeds and over frames.

An AUC measured on one simulated capture depends on the draw of its 2D errors and on which frames
the clips happen to hold. Each bootstrap replicate therefore picks one of the evaluation's seeds
(its detections, triangulation and scores) and resamples every clip's frames with the
moving-block bootstrap (Künsch 1989): blocks of :data:`BLOCK_FRAMES` consecutive frames drawn
with replacement, so the resampled frames keep the temporal correlation the temporal filter and
the ground truth both have — shorter blocks for a short clip, which is always cut into at least
:data:`MIN_BLOCKS` (:func:`block_for`). A pair's replicate AUC is computed on the resampled rows and
columns (for a clip with itself, one resampling for both axes, cells ``p < q`` of distinct
frames); a mean's replicate is the mean of its pairs' replicates under one seed. Intervals are
the 2.5th and 97.5th percentiles (``None`` when fewer than half the replicates are defined).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from fvvgraph.evaluation.groundtruth import binary_classification
from fvvgraph.evaluation.roc import auc

__all__ = ["BLOCK_FRAMES", "MIN_BLOCKS", "REPLICATES", "auc_intervals", "block_for",
           "block_resample"]

#: Frames per resampled block (a third of a second at 30 fps: about a step).
BLOCK_FRAMES = 10
#: Blocks a clip is resampled from at least: a short clip drawn from two or three long blocks
#: repeats most of its frames, and its replicates crowd above the estimate.
MIN_BLOCKS = 5
#: Bootstrap replicates.
REPLICATES = 200

Pair = tuple[int, int]


def block_for(n: int) -> int:
    """Frames per block for a clip of ``n`` frames: :data:`BLOCK_FRAMES`, but at least
    :data:`MIN_BLOCKS` blocks to a clip (and never under 3 frames)."""
    return max(3, min(BLOCK_FRAMES, n // MIN_BLOCKS))


def block_resample(n: int, rng: np.random.Generator, block: int = BLOCK_FRAMES) -> np.ndarray:
    """``(n,)`` frame indices: moving blocks of ``block`` frames, drawn with replacement."""
    block = max(1, min(block, n))
    starts = rng.integers(0, n - block + 1, size=-(-n // block))
    return (starts[:, None] + np.arange(block)).reshape(-1)[:n]


def _replicate_auc(scores: np.ndarray, gt: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                   same_clip: bool) -> float:
    s = scores[np.ix_(rows, cols)]
    y = binary_classification(gt[np.ix_(rows, cols)])
    if same_clip:
        keep = np.triu(np.ones(s.shape, dtype=bool), k=1) & (rows[:, None] != cols[None, :])
        s, y = s[keep], y[keep]
    value = auc(s, y)
    return np.nan if value is None else value


def auc_intervals(
    scores_by_seed: Sequence[Mapping[Pair, np.ndarray]],
    ground_truth: Mapping[Pair, np.ndarray],
    rng: np.random.Generator,
    replicates: int = REPLICATES,
) -> tuple[dict[Pair, tuple[float, float] | None], dict[str, tuple[float, float] | None]]:
    """95 % intervals of every pair's AUC and of the two means (module docstring).

    Parameters
    ----------
    scores_by_seed : sequence of mapping pair -> (Fa, Fb) float
        The filtered scores of every pair, one mapping per detection seed.
    ground_truth : mapping pair -> (Fa, Fb) float
        The normalised ground truth.
    rng : numpy.random.Generator
    replicates : int

    Returns
    -------
    per_pair : dict pair -> (low, high) or None
    means : {"self_auc_mean": ..., "all_pairs_auc_mean": ...}
    """
    pairs = list(ground_truth)
    sizes: dict[int, int] = {}
    for a, b in pairs:
        sizes[a], sizes[b] = ground_truth[(a, b)].shape
    values = np.full((replicates, len(pairs)), np.nan)
    for r in range(replicates):
        seed = int(rng.integers(len(scores_by_seed)))
        frames = {c: block_resample(n, rng, block_for(n)) for c, n in sorted(sizes.items())}
        for k, (a, b) in enumerate(pairs):
            values[r, k] = _replicate_auc(scores_by_seed[seed][(a, b)], ground_truth[(a, b)],
                                          frames[a], frames[b], a == b)

    def interval(x: np.ndarray) -> tuple[float, float] | None:
        x = x[np.isfinite(x)]
        if x.size < replicates / 2:
            return None
        low, high = np.percentile(x, [2.5, 97.5])
        return round(float(low), 6), round(float(high), 6)

    per_pair = {p: interval(values[:, k]) for k, p in enumerate(pairs)}
    self_cols = [k for k, (a, b) in enumerate(pairs) if a == b]
    with np.errstate(all="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a replicate with no defined pair
            self_means = np.nanmean(values[:, self_cols], axis=1) if self_cols else np.array([])
            all_means = np.nanmean(values, axis=1)
    return per_pair, {"self_auc_mean": interval(self_means),
                      "all_pairs_auc_mean": interval(all_means)}
