"""One tile of complete frames: bound, screen in float32, refine in float64.

The kernels and the error budget are in :mod:`fvvgraph.detector.matching.engine.screen`; this module
drives them for one tile and returns what
:func:`~fvvgraph.detector.matching.engine.tiles.process_tile` returns for the double kernel: the
same match and best cells with double-precision scores, and the threshold band with screened ones
(within ``job.screen_tol``).
"""

from __future__ import annotations

import numpy as np

from fvvgraph.detector.matching.engine.bounds import (
    PIVOT,
    PIVOT_SLOPE,
    pivot_features,
    window_means,
)
from fvvgraph.detector.matching.engine.exact import ExactScorer
from fvvgraph.detector.matching.engine.features import FrameFeatures
from fvvgraph.detector.matching.engine.jobs import NEIGHBOURS, PairJob, Settings, Tile, TileResult
from fvvgraph.detector.matching.engine.kernel import compiled_kernels
from fvvgraph.detector.matching.engine.screen import PRUNED, SCREEN_CHUNK

__all__ = ["candidate_count", "screened_tile"]


def screened_tile(job: PairJob, tile: Tile, s: Settings, r0: int, r1: int, c0: int,
                   c1: int) -> TileResult:
    """:func:`process_tile` for complete frames: screen in float32, refine in float64.

    The screen's tests use ``job.screen_tol``; every cell they leave open is rescored in double
    precision and tested again with ``job.tol``, so the result is the double kernel's.
    """
    kernels = compiled_kernels()
    fa, fb = job.fa, job.fb
    ring_rows = (max(0, tile.i0 - 1), min(fa.n_frames, tile.i1 + 1))
    ring_cols = (max(0, tile.j0 - 1), min(fb.n_frames, tile.j1 + 1))
    # A cell above this can be neither in the band, nor a match, nor (see PairJob.skip_above)
    # the pair's best; the margin covers the bound's and the screen's rounding.
    cutoff = max(s.high, job.skip_above) + 2 * job.screen_tol
    prune = bool(np.isfinite(cutoff))
    ring = _ring(tile, fa.n_frames, fb.n_frames, PRUNED if prune else np.inf)
    # The largest float32 at most the cutoff: a float32 bound passes the one test iff the other.
    cut32 = np.float32(cutoff)
    if cut32 > cutoff:
        cut32 = np.nextafter(cut32, np.float32(-np.inf))
    need = np.full((r1 - r0, -(-(c1 - c0) // SCREEN_CHUNK)), not prune)
    # Ring blocks (rows x SCREEN_CHUNK columns) holding a cell the bounds did not rule out.
    n_blocks = -(-ring.shape[1] // SCREEN_CHUNK)
    blocks = np.full((ring.shape[0], n_blocks), True)
    ring_origin = (tile.i0 - 1, tile.j0 - 1)
    if prune:
        # The pivot bound first, a block of a row at a time and then its cells (a few
        # operations a cell), then the window bound in the blocks it leaves open; the cells
        # of the blocks that keep one are bounded in the ring (PRUNED above the cutoff, as
        # every cell of the others stays), which later steps keep, and need marks the static
        # cells the kept cells' windows take.
        pa, pb = pivot_features(fa, s.window), pivot_features(fb, s.window)
        pivot_rows = (ring_rows[1] - 1) // PIVOT + 2 - ring_rows[0] // PIVOT
        best = np.empty((pivot_rows, ring.shape[1]), np.float32)
        block_min = np.empty((pivot_rows, n_blocks), np.float32)
        kernels.pivot_bound(pa.grid, pa.usable, pb.grid, pb.usable, pb.radii, ring_rows[0],
                               *ring_cols, PIVOT, PIVOT_SLOPE, ring_origin[1], best, block_min)
        ma, mb = window_means(fa, s.window), window_means(fb, s.window)
        kept = kernels.window_bound(ring, cut32, pa.radii, best, block_min, ring_rows[0],
                                       PIVOT, ma.by_frame, ma.weight, fa.radius32, fa.height32,
                                       mb.means, mb.weight, fb.radius32, fb.height32, r0, c0,
                                       *ring_origin, s.window, job.same,
                                       job.take_offset is not None, job.take_offset or 0,
                                       s.self_exclusion, need, blocks)
        if not kept:  # every cell above the cutoff: the tile cannot matter (see PairJob)
            return TileResult(n_candidates=candidate_count(job, tile, s.self_exclusion),
                              skipped=True)
    static = np.empty((r1 - r0, c1 - c0), np.float32)
    degenerate = np.zeros(static.shape, dtype=bool)
    n_degenerate = kernels.block32(fa.coords, fa.coords32, fa.radius_norm, r0, r1,
                                      fb.chunks, c0 // SCREEN_CHUNK, c1 - c0, need, static,
                                      degenerate)
    exact = _LazyExact(fa, fb, s.rescale)
    if n_degenerate:
        bad = np.nonzero(degenerate)
        static[bad] = exact.scorer.static(bad[0] + r0, bad[1] + c0)
    kernels.window32(static, r0, c0, *ring_rows, *ring_cols, s.window, ring, *ring_origin,
                        blocks)
    size = 2 * tile.area
    rec_i, rec_j = np.empty(size, np.int64), np.empty(size, np.int64)
    kind, ties = np.empty(size, np.uint8), np.empty(size, np.uint8)
    n_cand, n_below, n_rec = kernels.screen(
        ring, tile.i0, tile.i1, tile.j0, tile.j1, job.same, job.take_offset is not None,
        job.take_offset or 0, s.self_exclusion, s.local_minima, s.low, s.high, job.screen_tol,
        blocks, rec_i, rec_j, kind, ties)
    res = TileResult(n_candidates=n_cand, n_below=n_below, exact_cells=n_degenerate)
    if not n_rec:  # every cell ruled out or above the band, and none the pair's best
        return res
    rec_i, rec_j, kind, ties = rec_i[:n_rec], rec_j[:n_rec], kind[:n_rec], ties[:n_rec]
    fbn = fb.n_frames
    # Band: screened values (the quantile's resolution allows for job.screen_tol).
    band = (kind & 1).astype(bool)
    res.band_values = ring[rec_i[band] - tile.i0 + 1, rec_j[band] - tile.j0 + 1].astype(
        np.float64)
    res.band_cells = rec_i[band] * fbn + rec_j[band]
    refine = (kind & 6).astype(bool)
    rec_i, rec_j, kind, ties = rec_i[refine], rec_j[refine], kind[refine], ties[refine]
    refiner = _Refiner(job, s, exact, r0, r1, c0, c1)
    v = refiner.filtered(rec_i, rec_j)
    flat = rec_i * fbn + rec_j
    tol = job.tol
    # Matches: below the band's top, and no certainly lower neighbour among the screen's ties.
    maybe = ((kind & 2).astype(bool)) & (v <= s.high + tol)
    # The neighbours still too close to tell in double precision (bit k: NEIGHBOURS[k]).
    ties64 = np.zeros(v.shape, dtype=np.uint8)
    if s.local_minima and ties[maybe].any():
        for bit, (di, dj) in enumerate(NEIGHBOURS):
            tied = maybe & ((ties >> bit) & 1).astype(bool)
            if not tied.any():
                continue
            nb = refiner.filtered(rec_i[tied] + di, rec_j[tied] + dj)
            centre = v[tied]
            idx = np.flatnonzero(tied)
            above = centre > nb + 2 * tol
            ties64[idx[(centre >= nb - 2 * tol) & ~above]] |= np.uint8(1 << bit)
            maybe[idx[above]] = False
        ties64[~maybe] = 0
    res.match_cells, res.match_values = flat[maybe], v[maybe]
    res.match_ties = ties64[maybe]
    best = kind == 4
    if best.any():  # none when the bound ruled out every cell: all above the pair's best
        res.best_value = float(v[best].min())
        near = best & (v <= res.best_value + 2 * tol)
        res.best_cells, res.best_values = flat[near], v[near]
    res.exact_cells += refiner.n_exact
    return res


def _ring(tile: Tile, n_a: int, n_b: int, inside: float) -> np.ndarray:
    """The tile's ring of screened values (the tile and a one-cell border): ``inside`` at
    matrix cells, inf at the border's cells outside the matrix."""
    ring = np.full((tile.i1 - tile.i0 + 2, tile.j1 - tile.j0 + 2), inside, np.float32)
    if tile.i0 == 0:
        ring[0] = np.inf
    if tile.i1 == n_a:
        ring[-1] = np.inf
    if tile.j0 == 0:
        ring[:, 0] = np.inf
    if tile.j1 == n_b:
        ring[:, -1] = np.inf
    return ring


def candidate_count(job: PairJob, tile: Tile, self_exclusion: int) -> int:
    """How many cells of the tile are candidates (all of them finite: complete frames), one
    row at a time (:meth:`PairJob.candidate`, without a cell-sized array)."""
    i = np.arange(tile.i0, tile.i1)
    if job.same:  # j - i > self_exclusion
        return int(np.clip(tile.j1 - np.maximum(tile.j0, i + self_exclusion + 1), 0, None).sum())
    width = tile.j1 - tile.j0
    if job.take_offset is None:
        return width * i.size
    # Excluded: i - offset - self_exclusion <= j <= i - offset + self_exclusion.
    lo = np.maximum(tile.j0, i - job.take_offset - self_exclusion)
    hi = np.minimum(tile.j1, i - job.take_offset + self_exclusion + 1)
    return int(width * i.size - np.clip(hi - lo, 0, None).sum())


class _LazyExact:
    """An :class:`ExactScorer` made on first use (most screened tiles never need one)."""

    def __init__(self, fa: FrameFeatures, fb: FrameFeatures, rescale: bool) -> None:
        self.fa, self.fb, self.rescale = fa, fb, rescale
        self._scorer: ExactScorer | None = None

    @property
    def scorer(self) -> ExactScorer:
        if self._scorer is None:
            self._scorer = ExactScorer(self.fa, self.fb, rescale=self.rescale)
        return self._scorer


class _Refiner:
    """Double-precision filtered scores of a screened tile's cells, each static cell once."""

    def __init__(self, job: PairJob, s: Settings, exact: _LazyExact, r0: int, r1: int,
                 c0: int, c1: int) -> None:
        self.job, self.window, self.exact = job, s.window, exact
        self.r0, self.c0 = r0, c0
        self.static = np.empty((r1 - r0, c1 - c0))
        self.done = np.zeros(self.static.shape, dtype=bool)
        self.degenerate = np.zeros(self.static.shape, dtype=bool)
        self.n_exact = 0

    def filtered(self, ii: np.ndarray, jj: np.ndarray) -> np.ndarray:
        """Filtered scores of matrix cells ``(ii, jj)`` (inf outside the matrix)."""
        fa, fb = self.job.fa, self.job.fb
        kernels = compiled_kernels()
        ii, jj = np.ascontiguousarray(ii, np.int64), np.ascontiguousarray(jj, np.int64)
        if kernels.taps64(fa.coords, fa.radius, fb.coords, fb.radius, self.r0, self.c0,
                             fa.n_frames, fb.n_frames, self.window, ii, jj, self.static,
                             self.done, self.degenerate):
            ri, rj = np.nonzero(self.degenerate)
            self.static[ri, rj] = self.exact.scorer.static(ri + self.r0, rj + self.c0)
            self.degenerate[ri, rj] = False
            self.n_exact += int(ri.size)
        out = np.empty(ii.size)
        kernels.means64(self.static, self.r0, self.c0, fa.n_frames, fb.n_frames,
                           self.window, ii, jj, out)
        return out
