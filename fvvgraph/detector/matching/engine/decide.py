"""Merging tile results and taking the final decisions, the same on every machine.

Tiles report values within a tolerance ``tol`` of the canonical scores. Here each decision is
either certain at that margin or settled with canonical scores from
:class:`~fvvgraph.detector.matching.engine.exact.ExactScorer`, by the rule of
:mod:`fvvgraph.detector.matching.decision` the direct path follows too: the quantile's order
statistics, cells within ``tol`` of the threshold, local minima with a near-tied neighbour or
a window cut short by the matrix edge, each pair's best cell (whose score is always canonical)
and the written scores' rounding.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.detector.matching.canonical import canonical_transforms
from fvvgraph.detector.matching.decision import (
    SCORE_DECIMALS,
    band_order_statistic,
    border_minima,
    quantile_from_order_statistics,
    quantile_ranks,
    round_scores,
    settle_matches,
    unique_integers,
)
from fvvgraph.detector.matching.distance import per_joint_mm
from fvvgraph.detector.matching.engine.exact import ExactScorer, LibraryScorer
from fvvgraph.detector.matching.engine.tiles import PairJob, Settings, TileResult, filtered_cells
from fvvgraph.detector.matching.matchpoints import Threshold, add_pair_columns, assemble_match_set
from fvvgraph.detector.presets import Preset
from fvvgraph.io.matchfile import MATCH_COLUMNS, BestMatch, MatchSet, PairSummary

__all__ = ["Accumulator", "build_matchset", "resolve_quantile"]

# Matches whose transforms are computed at once per thread.
_CHUNK = 20_000


class Accumulator:
    """Everything the tiles of one pass found, merged per pair in plan order."""

    def __init__(self, jobs: list[PairJob], s: Settings) -> None:
        self.jobs, self.s = jobs, s
        self.n_candidates = self.n_below = self.skipped = self.cells = self.exact_cells = 0
        self._band: list[tuple[int, np.ndarray, np.ndarray]] = []
        self.matches: list[list[TileResult]] = [[] for _ in jobs]
        self.best: list[list[TileResult]] = [[] for _ in jobs]
        self._scorers: dict[int, ExactScorer] = {}

    def add(self, pair: int, r: TileResult) -> None:
        self.n_candidates += r.n_candidates
        self.n_below += r.n_below
        self.skipped += int(r.skipped)
        self.exact_cells += r.exact_cells
        if not r.skipped:
            self.cells += r.n_candidates
        if r.band_values.size:
            self._band.append((pair, r.band_values, r.band_cells))
        # Keep only what later steps read (the band lives in _band).
        r.band_values = r.band_values[:0]
        r.band_cells = r.band_cells[:0]
        if r.match_cells.size:
            self.matches[pair].append(r)
        if np.isfinite(r.best_value):
            self.best[pair].append(r)

    @property
    def band_size(self) -> int:
        return sum(v.size for _, v, _ in self._band)

    def band(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Band values, pair indices and flat cells (in plan order, not sorted)."""
        if not self._band:
            return np.empty(0), np.empty(0, np.int64), np.empty(0, np.int64)
        values = np.concatenate([v for _, v, _ in self._band])
        pairs = np.concatenate([np.full(v.size, p, np.int64) for p, v, _ in self._band])
        cells = np.concatenate([c for _, _, c in self._band])
        return values, pairs, cells

    def scorer(self, pair: int) -> ExactScorer:
        if pair not in self._scorers:
            job = self.jobs[pair]
            self._scorers[pair] = ExactScorer(job.fa, job.fb, rescale=self.s.rescale)
        return self._scorers[pair]

    def exact(self, pair: int, cells: np.ndarray) -> np.ndarray:
        """Canonical filtered scores of flat cells of one pair."""
        fb = self.jobs[pair].fb.n_frames
        return self.scorer(pair).filtered(cells // fb, cells % fb, self.s.window)

    def closer(self, pair: int, cells: np.ndarray) -> np.ndarray:
        """Filtered scores of flat cells of one pair within the pair's ``tol`` (double kernel)."""
        job = self.jobs[pair]
        fb = job.fb.n_frames
        return filtered_cells(job, cells // fb, cells % fb, self.s)


def resolve_quantile(acc: Accumulator, q: float) -> float | None:
    """The quantile threshold of the canonical values, or None when the band missed it (run
    wider)."""
    n = acc.n_candidates
    if n == 0:
        return float("nan")
    values, pairs, cells = acc.band()
    # Screened tiles report band values within their screen's margin, others within tol.
    tol = max((max(j.tol, j.screen_tol if np.isfinite(j.screen_tol) else 0.0)
               for j in acc.jobs), default=0.0)

    def per_pair(score: Callable[[int, np.ndarray], np.ndarray]) -> Callable[
            [np.ndarray], np.ndarray]:
        def values_of(idx: np.ndarray) -> np.ndarray:
            out = np.empty(idx.size)
            for pair in unique_integers(pairs[idx]).tolist():
                sel = pairs[idx] == pair
                out[sel] = score(pair, cells[idx][sel])
            return out
        return values_of

    exact, closer = per_pair(acc.exact), per_pair(acc.closer)
    closer_tol = max((j.tol for j in acc.jobs), default=0.0)

    lower, upper, _ = quantile_ranks(n, q)
    found: dict[int, float] = {}
    for rank in {lower, upper}:
        v = band_order_statistic(rank, acc.n_below, values, tol, exact, closer, closer_tol)
        if v is None or not acc.s.low <= v <= acc.s.high:
            return None
        found[rank] = v
    return quantile_from_order_statistics(n, q, found.__getitem__)


def _bests(acc: Accumulator, n_joints: int) -> list[BestMatch | None]:
    """Every pair's best cell, as :func:`~fvvgraph.detector.matching.decision.settle_best`
    chooses it, the candidates of all pairs scored canonically in one
    :class:`~fvvgraph.detector.matching.engine.exact.LibraryScorer` call (a pair's own
    scorer would cost more than its one or two cells, a million times over)."""
    out: list[BestMatch | None] = [None] * len(acc.jobs)
    cells_of, values_of, owners = [], [], []
    for k, results in enumerate(acc.best):
        for r in results:
            cells_of.append(r.best_cells)
            values_of.append(r.best_values)
            owners.append(k)
    if not cells_of:
        return out
    sizes = np.array([c.size for c in cells_of], np.int64)
    pair = np.repeat(np.array(owners, np.int64), sizes)
    cells = np.concatenate(cells_of).astype(np.int64)
    values = np.concatenate(values_of).astype(np.float64)
    finite = np.isfinite(values)
    pair, cells, values = pair[finite], cells[finite], values[finite]
    # Candidates within 2 tol of their pair's lowest fast value, each cell once.
    lowest = np.full(len(acc.jobs), np.inf)
    np.minimum.at(lowest, pair, values)
    tol = np.array([j.tol for j in acc.jobs])
    near = values <= lowest[pair] + 2 * tol[pair]
    pair, cells = pair[near], cells[near]
    order = np.lexsort((cells, pair))
    pair, cells = pair[order], cells[order]
    first = np.ones(pair.size, dtype=bool)
    first[1:] = (pair[1:] != pair[:-1]) | (cells[1:] != cells[:-1])
    pair, cells = pair[first], cells[first]
    used = unique_integers(pair)
    index = np.searchsorted(used, pair)
    scorer = LibraryScorer([(acc.jobs[k].fa, acc.jobs[k].fb) for k in used.tolist()],
                           rescale=acc.s.rescale)
    fb = scorer.cols[index]
    canonical = scorer.filtered(index, cells // fb, cells % fb, acc.s.window)
    ok = np.isfinite(canonical)
    pair, cells, canonical, fb = pair[ok], cells[ok], canonical[ok], fb[ok]
    # The lowest canonical value of each pair, the first cell in (i, j) order on ties.
    order = np.lexsort((cells, canonical, pair))
    head = order[np.unique(pair[order], return_index=True)[1]]
    for k, cell, value, width in zip(pair[head].tolist(), cells[head].tolist(),
                                     canonical[head].tolist(), fb[head].tolist(), strict=True):
        score = float(np.round(value, SCORE_DECIMALS))
        bi, bj = divmod(cell, width)
        out[k] = BestMatch(bi, bj, score, float(per_joint_mm(score, n_joints)))
    return out


def _matches(acc: Accumulator, pair: int, cut: float,
             local_minima: bool) -> tuple[np.ndarray, np.ndarray]:
    """Flat cells (sorted) and written scores of the pair's match points."""
    results = acc.matches[pair]
    if not results or not np.isfinite(cut):
        return np.empty(0, np.int64), np.empty(0)
    job = acc.jobs[pair]
    shape = (job.fa.n_frames, job.fb.n_frames)

    def exact(cells: np.ndarray) -> np.ndarray:
        return acc.exact(pair, cells)

    cells, values, settled = settle_matches(
        shape, np.concatenate([r.match_cells for r in results]),
        np.concatenate([r.match_values for r in results]),
        np.concatenate([r.match_ties for r in results]), cut, job.tol, local_minima, exact)
    if local_minima:
        keep = border_minima(acc.scorer(pair), cells, acc.s.window)
        cells, values, settled = cells[keep], values[keep], settled[keep]
    return cells, round_scores(values, job.tol, settled, lambda idx: exact(cells[idx]))


def _transforms(a: Clip, b: Clip, ii: np.ndarray, jj: np.ndarray, alignment: str,
                workers: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """:func:`~fvvgraph.detector.matching.canonical.canonical_transforms` of each match's two
    frames, in chunks on ``workers`` threads (rows are independent, so the values are the same bits
    as one call; a paper-preset run has millions of matches, and numpy releases the GIL in its array
    operations)."""
    yaw, offset = np.empty(ii.size), np.empty((ii.size, 3))

    def chunk(k: int) -> None:
        sl = slice(k, k + _CHUNK)
        yaw[sl], offset[sl] = canonical_transforms(a.positions, b.positions, ii[sl], jj[sl],
                                                   floor=alignment == "floor")

    starts = range(0, ii.size, _CHUNK)
    if workers > 1 and len(starts) > 1:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            list(pool.map(chunk, starts))
    else:
        for k in starts:
            chunk(k)
    return yaw, offset


def build_matchset(clips: list[Clip], p: Preset, window: int, thr: Threshold, cut: float,
                   acc: Accumulator, workers: int = 1) -> MatchSet:
    """The :class:`MatchSet` as ``match_points_from_matrices`` builds it (the match points'
    transforms on ``workers`` threads)."""
    n_joints = clips[0].n_joints
    columns: dict[str, list[np.ndarray]] = {k: [] for k in MATCH_COLUMNS}
    pairs = []
    bests = _bests(acc, n_joints)
    # Typed empty columns first: pairs without match points add nothing.
    none = np.empty(0, np.int64)
    add_pair_columns(columns, 0, 0, none, none, np.empty(0), np.empty(0), np.empty((0, 3)))
    for k, job in enumerate(acc.jobs):
        a, b = job.a, job.b
        cells, scores = _matches(acc, k, cut, p.local_minima)
        if cells.size:
            ii, jj = cells // job.fb.n_frames, cells % job.fb.n_frames
            yaw, offset = _transforms(clips[a], clips[b], ii, jj, p.alignment, workers)
            add_pair_columns(columns, a, b, ii, jj, scores, yaw, offset)
        pairs.append(PairSummary(a, b, int(cells.size), bests[k]))
    return assemble_match_set(clips, p, window, thr, cut, pairs, columns)
