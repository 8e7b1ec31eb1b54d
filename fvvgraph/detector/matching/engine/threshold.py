"""Quantile thresholds exactly, without the full matrix.

:meth:`fvvgraph.detector.matching.matchpoints.Threshold.metres` takes ``numpy.quantile`` (method
``"linear"``) of every candidate score. That value depends only on the count ``N`` of
candidates and on two order statistics: with ``h = (N - 1) q`` (numpy's virtual index),
``x[floor(h)]`` and ``x[floor(h) + 1]`` interpolated by numpy's ``_lerp`` rule
(:func:`~fvvgraph.detector.matching.decision.quantile_from_order_statistics` replicates it, bit for
bit, on the candidates' canonical values).

The engine finds those two values in one pass: a uniform sample of candidate cells gives an
interval ``[low, high]`` that holds the quantile with overwhelming probability
(:func:`quantile_interval`); the pass counts the candidates certainly below ``low`` and keeps
the values inside the interval (the *band*, a small fraction of all cells). Afterwards the
wanted ranks are looked up in the band and checked
(:func:`~fvvgraph.detector.matching.decision.band_order_statistic`); if the
interval missed — it cannot go unnoticed — the pass runs again with a wider one.
"""

from __future__ import annotations

import math

import numpy as np

from fvvgraph.detector.matching.decision import (
    band_order_statistic,
    quantile_from_order_statistics,
    quantile_ranks,
)

__all__ = [
    "band_order_statistic",
    "quantile_from_order_statistics",
    "quantile_interval",
    "quantile_ranks",
]


def quantile_interval(sample: np.ndarray, q: float, *, z: float) -> tuple[float, float]:
    """An interval holding the ``q`` quantile of the population ``sample`` was drawn from.

    ``sample`` are finite values of cells drawn uniformly; the interval reaches ``z`` binomial
    standard deviations of rank (plus two) either side. Infinite ends where it runs out.
    """
    m = sample.size
    if m == 0:
        return -np.inf, np.inf
    ordered = np.sort(sample)
    centre = q * m
    spread = z * math.sqrt(max(m * q * (1 - q), 1.0)) + 2
    lo, hi = math.floor(centre - spread), math.ceil(centre + spread)
    low = float(ordered[lo]) if lo >= 0 else -np.inf
    high = float(ordered[hi]) if hi < m else np.inf
    return low, high
