"""The decision rule: every decision of the detector, the same on every machine.

Fast paths report scores within a tolerance ``tol`` of the canonical scores
(:mod:`fvvgraph.detector.matching.canonical`,
:func:`~fvvgraph.detector.matching.canonical.score_tolerance`). Each decision below is taken on
canonical values; a fast value decides only when it is further than ``tol`` (``2 tol`` between two
values) from the decision, and every closer case is settled by recomputing the canonical scores of
the cells involved:

- **threshold**: a candidate is below it when ``S_w <= cut``;
- **local minima**: no finite 8-neighbour has ``S_w(n) < S_w(c)`` (ties are minima); a cell
  whose temporal window the matrix edge cuts short must also be a minimum when its neighbours
  are scored with the same taps (:func:`border_minima`);
- **a pair's best**: the lowest ``S_w``, the first in ``(i, j)`` order on ties;
- **a quantile threshold**: numpy's ``"linear"`` quantile of the canonical values of every
  candidate, from two order statistics (:func:`quantile_from_order_statistics`);
- **written scores**: canonical values rounded to :data:`SCORE_DECIMALS` decimals (10 µm summed
  over joints), settled where a fast value lies within ``tol`` of a rounding boundary
  (:func:`round_scores`).

The direct path (:mod:`fvvgraph.detector.matching.matchpoints`) and the engine
(:mod:`fvvgraph.detector.matching.engine`) both decide through these functions, so they agree by
construction, and so do two machines whose kernels round differently.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from fvvgraph.detector.matching.canonical import CanonicalScorer

__all__ = [
    "NEIGHBOURS",
    "SCORE_DECIMALS",
    "Exact",
    "band_order_statistic",
    "border_minima",
    "minimum_tests",
    "quantile_from_order_statistics",
    "quantile_ranks",
    "round_scores",
    "settle_best",
    "settle_matches",
    "unique_integers",
]

#: The 8-neighbourhood of a cell, in the order of the tie bits.
NEIGHBOURS = [(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
_OFFSETS = np.array(NEIGHBOURS)
#: Decimals of the scores written to match files: metres summed over joints, to 10 µm (half a
#: micrometre per joint with 22). Coarse enough that few fast values lie within their
#: tolerance of a rounding boundary (each of those costs a canonical score), fine enough that
#: no two scores a user could tell apart print alike.
SCORE_DECIMALS = 5
_SCALE = 10.0**SCORE_DECIMALS

#: ``exact(flat_cells)``: canonical filtered scores of flat cells ``i * Fb + j`` of one pair.
Exact = Callable[[np.ndarray], np.ndarray]


def unique_integers(values: np.ndarray) -> np.ndarray:
    """The sorted distinct values of a 1-D integer array: ``np.unique(values)`` without its
    test for a masked array, which imports ``numpy.ma``: a module nothing else on a short
    command's path needs."""
    out = np.sort(values)
    if out.size:
        out = out[np.concatenate(([True], out[1:] != out[:-1]))]
    return out


def minimum_tests(v: np.ndarray, neighbours: np.ndarray,
                  tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Local-minimum tests of values ``v (n,)`` against ``neighbours (n, 8)`` (inf where there
    is none) at margin ``tol``: ``(not_min, ties)``.

    ``not_min``: a neighbour is certainly lower (by more than ``2 tol``). ``ties``: bit ``k``
    set where neighbour ``k`` of :data:`NEIGHBOURS` is too close to tell (only for cells not
    ``not_min``).
    """
    not_min = np.zeros(v.shape, dtype=bool)
    ties = np.zeros(v.shape, dtype=np.uint8)
    for bit in range(len(NEIGHBOURS)):
        nb = neighbours[:, bit]
        above = v > nb + 2 * tol
        not_min |= above
        ties |= ((v >= nb - 2 * tol) & ~above).astype(np.uint8) << bit
    ties[not_min] = 0
    return not_min, ties


def _tied_neighbours(shape: tuple[int, int], cells: np.ndarray,
                     ties: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows and columns ``(n, 8)`` of each cell's neighbours (:data:`NEIGHBOURS` order), and
    which of them are tied (bit k of ``ties``) and inside the matrix: the others are certainly
    higher, so only these need canonical scores for a local-minimum test. On footage that
    repeats, near-ties come by the hundred thousand along diagonals (a cell and the two next
    along its diagonal, rarely more)."""
    fa, fb = shape
    ni = (cells // fb)[:, None] + _OFFSETS[:, 0]
    nj = (cells % fb)[:, None] + _OFFSETS[:, 1]
    tied = ((ties[:, None] >> np.arange(len(NEIGHBOURS), dtype=np.uint8)) & 1).astype(bool)
    return ni, nj, tied & (ni >= 0) & (ni < fa) & (nj >= 0) & (nj < fb)


def settle_matches(shape: tuple[int, int], cells: np.ndarray, values: np.ndarray,
                   ties: np.ndarray, cut: float, tol: float, local_minima: bool,
                   exact: Exact) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The match points among a pair's possible ones.

    Parameters
    ----------
    shape : (Fa, Fb)
    cells : (n,) int
        Flat cells ``i * Fb + j`` that may be match points: candidates with fast values at
        most ``cut + tol`` and, with ``local_minima``, no neighbour certainly lower.
    values : (n,) float, metres
        Their fast filtered scores, within ``tol`` of the canonical ones.
    ties : (n,) uint8
        Tie bits of :func:`minimum_tests` (0 without local minima).
    cut : float, metres
    tol : float, metres
    local_minima : bool
    exact : callable
        Canonical filtered scores of flat cells.

    Returns
    -------
    cells : (m,) int64, sorted
    values : (m,) float64
        Fast values, canonical where they were settled.
    settled : (m,) bool
        Which values are canonical.
    """
    cells = np.asarray(cells, dtype=np.int64)
    values = np.array(values, dtype=np.float64)
    ties = np.asarray(ties, dtype=np.uint8)
    if not cells.size or not np.isfinite(cut):
        return np.empty(0, np.int64), np.empty(0), np.empty(0, bool)
    ambiguous = ties != 0
    keep = (values <= cut - tol) & ~ambiguous
    unsure = np.nonzero(~keep & (values <= cut + tol))[0]
    settled = np.zeros(cells.size, dtype=bool)
    if unsure.size:
        # One look-up for the unsure cells and their tied neighbours together: canonical
        # scores come from the same frames along the diagonals, which the two share.
        tied = unsure[ambiguous[unsure]] if local_minima else unsure[:0]
        ni, nj, wanted = _tied_neighbours(shape, cells[tied], ties[tied])
        nb_cells = ni[wanted] * shape[1] + nj[wanted]
        uniq, inverse = np.unique(np.concatenate([cells[unsure], nb_cells]),
                                  return_inverse=True)
        scores = exact(uniq)[inverse]
        canonical = scores[:unsure.size]
        values[unsure] = canonical
        settled[unsure] = True
        ok = canonical <= cut
        if tied.size:
            nb = np.full(ni.shape, np.inf)
            rest = scores[unsure.size:]
            nb[wanted] = np.where(np.isnan(rest), np.inf, rest)
            minimum = ~(values[tied][:, None] > nb).any(axis=1)
            ok[np.searchsorted(unsure, tied)] &= minimum
        keep[unsure] = ok
    order = np.argsort(cells[keep], kind="stable")
    return cells[keep][order], values[keep][order], settled[keep][order]


def border_minima(scorer: CanonicalScorer, cells: np.ndarray, window: int) -> np.ndarray:
    """Which cells whose window the matrix edge cuts short are minima with that window.

    For a cell ``c`` with the taps ``T = {s in [-t, t] : c + (s, s) inside the matrix}``,
    every finite 8-neighbour ``n`` scored canonically over the same taps (those of them inside
    the matrix) must not be lower than ``c`` over them (which is ``S_w(c)``). Cells whose
    window is whole pass.

    Returns ``(n,) bool``.
    """
    cells = np.asarray(cells, dtype=np.int64)
    fa, fb = scorer.shape
    ii, jj = cells // fb, cells % fb
    t = int(window)
    keep = np.ones(cells.size, dtype=bool)
    if t == 0 or not cells.size:
        return keep
    cut_short = (np.minimum(ii, jj) < t) | (ii + t >= fa) | (jj + t >= fb)
    idx = np.flatnonzero(cut_short)
    if not idx.size:
        return keep
    shifts = np.arange(-t, t + 1)[:, None]
    bi, bj = ii[idx], jj[idx]
    inside = ((bi + shifts >= 0) & (bi + shifts < fa) & (bj + shifts >= 0)
              & (bj + shifts < fb))
    # Taps outside the cell's window are pushed out of every matrix (skipped for all); the
    # centre and its 8 neighbours in one canonical look-up (a neighbour outside is NaN).
    taps = np.where(inside, shifts, -(fa + fb + 2 * t + 2))
    offsets = np.array([(0, 0), *NEIGHBOURS])
    qi = (bi[None, :] + offsets[:, :1]).ravel()
    qj = (bj[None, :] + offsets[:, 1:]).ravel()
    there = (qi >= 0) & (qi < fa) & (qj >= 0) & (qj < fb)
    values = np.full(qi.size, np.nan)
    values[there] = scorer.taps(qi[there], qj[there], np.tile(taps, len(offsets))[:, there])
    values = values.reshape(len(offsets), idx.size)
    keep[idx] = ~(values[1:] < values[0]).any(axis=0)
    return keep


def settle_best(cells: np.ndarray, values: np.ndarray, tol: float,
                exact: Exact) -> tuple[int, float] | None:
    """A pair's best cell and its canonical score from candidates' fast values.

    ``cells``/``values`` must hold every candidate within ``2 tol`` of the lowest fast value
    (more do no harm). The lowest canonical value wins, the first in ``(i, j)`` order (flat
    cell order) on ties, like ``numpy.argmin`` over the canonical matrix.
    """
    cells = np.asarray(cells, dtype=np.int64)
    values = np.asarray(values, dtype=np.float64)
    finite = np.isfinite(values)
    if not finite.any():
        return None
    cells, values = cells[finite], values[finite]
    near = values <= values.min() + 2 * tol
    cells = unique_integers(cells[near])
    canonical = exact(cells)
    ok = np.isfinite(canonical)
    if not ok.any():
        return None
    cells, canonical = cells[ok], canonical[ok]
    k = int(np.lexsort((cells, canonical))[0])
    return int(cells[k]), float(canonical[k])


def round_scores(values: np.ndarray, tol: float, settled: np.ndarray | None,
                 exact: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """Canonical scores rounded to :data:`SCORE_DECIMALS` decimals, from fast values.

    ``numpy.round(x, SCORE_DECIMALS)`` of the canonical value ``x`` (``rint(x * 1e5) / 1e5``);
    a fast value decides unless it lies within ``tol`` (plus the rounding of the product) of a
    boundary ``k + 1/2``; then ``exact(indices)`` gives the canonical values of those entries.
    ``settled`` marks values that are canonical already.
    """
    values = np.asarray(values, dtype=np.float64)
    scaled = values * _SCALE
    # |x - x*| <= tol, so the scaled values differ by at most tol * scale and their roundings.
    margin = tol * _SCALE + 4.0 * np.spacing(np.abs(scaled))
    near = np.abs(scaled - np.floor(scaled) - 0.5) <= margin
    if settled is not None:
        near &= ~settled
    idx = np.flatnonzero(near)
    out = values.copy()
    if idx.size:
        out[idx] = exact(idx)
    return np.round(out, SCORE_DECIMALS)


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


def band_order_statistic(rank: int, n_below: int, band: np.ndarray, tol: float,
                         exact: Callable[[np.ndarray], np.ndarray],
                         closer: Callable[[np.ndarray], np.ndarray] | None = None,
                         closer_tol: float = 0.0) -> float | None:
    """The canonical value of the global ``rank``-th smallest candidate, looked up in a band.

    Parameters
    ----------
    rank : int
        0-based rank among all candidates.
    n_below : int
        Candidates certainly below the band.
    band : (n,) float, metres
        The band's values (in any order), each within ``tol`` of its canonical value.
    tol : float, metres
        0 when the values are canonical.
    exact : callable
        ``exact(indices)`` returns the canonical values of those band entries.
    closer, closer_tol : callable and float, optional
        ``closer(indices)``: the entries' values within ``closer_tol < tol``, cheaper than
        ``exact``; used to narrow the near-ties before the canonical look-up (the band of
        screened tiles is wide, and canonical scores of scattered cells are slow).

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
    # Entries below y - 2 tol are certainly below the k-th smallest, entries above y + 2 tol
    # certainly above it; only those between need closer looks.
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
