"""Quantile thresholds exactly, without the full matrix.

:meth:`fvvgraph.detector.matchpoints.Threshold.metres` takes ``numpy.quantile`` (method
``"linear"``) of every candidate score. That value depends only on the count ``N`` of
candidates and on two order statistics: with ``h = (N - 1) q`` (numpy's virtual index),
``x[floor(h)]`` and ``x[floor(h) + 1]`` interpolated by numpy's ``_lerp`` rule
(:func:`quantile_from_order_statistics` replicates it, bit for bit).

The engine finds those two values in one pass: a uniform sample of candidate cells gives an
interval ``[low, high]`` that holds the quantile with overwhelming probability
(:func:`quantile_interval`); the pass counts the candidates certainly below ``low`` and keeps
the values inside the interval (the *band*, a small fraction of all cells). Afterwards the
wanted ranks are looked up in the band and checked (:func:`band_order_statistic`); if the
interval missed — it cannot go unnoticed — the pass runs again with a wider one.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = [
    "band_order_statistic",
    "quantile_from_order_statistics",
    "quantile_interval",
    "quantile_ranks",
]


def quantile_ranks(n: int, q: float) -> tuple[int, int, float]:
    """numpy's ``"linear"`` quantile of ``n`` values: the two 0-based ranks and the weight.

    Returns ``(lower, upper, gamma)``; ``lower == upper`` when no interpolation is needed.
    """
    if n <= 0:
        raise ValueError("no values")
    virtual = (n - 1) * float(q)
    if virtual >= n - 1:
        return n - 1, n - 1, 0.0
    if virtual < 0:
        return 0, 0, 0.0
    lower = math.floor(virtual)
    return lower, lower + 1, virtual - lower


def quantile_from_order_statistics(n: int, q: float, value: Callable[[int], float]) -> float:
    """``numpy.quantile(x, q)`` for ``n`` values given ``value(k)``, the k-th smallest."""
    if n == 0:
        return float("nan")
    lower, upper, gamma = quantile_ranks(n, q)
    a = float(value(lower))
    if upper == lower:
        return a
    b = float(value(upper))
    diff = b - a
    # numpy's _lerp: a + diff * t, but b - diff * (1 - t) from t >= 0.5 on.
    return b - diff * (1 - gamma) if gamma >= 0.5 else a + diff * gamma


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


def band_order_statistic(rank: int, n_below: int, band: np.ndarray, tol: float,
                         exact: Callable[[np.ndarray], np.ndarray],
                         closer: Callable[[np.ndarray], np.ndarray] | None = None,
                         closer_tol: float = 0.0) -> float | None:
    """The exact value of the global ``rank``-th smallest candidate, looked up in the band.

    Parameters
    ----------
    rank : int
        0-based rank among all candidates.
    n_below : int
        Candidates certainly below the band.
    band : (n,) float, metres
        The band's values (in any order), each within ``tol`` of its exact value.
    tol : float, metres
        0 when the values are exact.
    exact : callable
        ``exact(indices)`` returns the exact values of those band entries.
    closer, closer_tol : callable and float, optional
        ``closer(indices)``: the entries' values within ``closer_tol < tol`` of exact, cheaper
        than ``exact``; used to narrow the near-ties before the exact look-up (the band of
        screened tiles is wide, and exact scores of scattered cells are slow).

    Returns
    -------
    float or None
        None if the rank falls outside the band. The caller still checks that the value lies
        inside the band's interval (else candidates outside the band could be smaller).
    """
    k = rank - n_below
    if not 0 <= k < band.size:
        return None
    # A selection, not a sort: the band of a quantile holds up to millions of cells.
    y = float(np.partition(band, k)[k])
    if tol == 0.0:
        return y
    # Entries below y - 2 tol are exactly below the k-th smallest, entries above y + 2 tol
    # exactly above it; only those between need closer looks.
    k -= int(np.count_nonzero(band < y - 2 * tol))
    idx = np.flatnonzero((band >= y - 2 * tol) & (band <= y + 2 * tol))
    if closer is not None and closer_tol < tol and idx.size > 1:
        near = closer(idx)
        order = np.argsort(near, kind="stable")
        idx, near = idx[order], near[order]
        y = near[k]
        lo = int(np.searchsorted(near, y - 2 * closer_tol, side="left"))
        hi = int(np.searchsorted(near, y + 2 * closer_tol, side="right"))
        idx, k = idx[lo:hi], k - lo
    values = np.sort(exact(idx))
    return float(values[k])
