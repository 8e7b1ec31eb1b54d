"""Tile planning and the work on one tile: scores, candidates, threshold band, match candidates.

A pair's filtered matrix ``S_w`` is cut into square tiles (``TILE`` frames a side; a clip
against itself only where a cell may be a candidate, ``j - i > self_exclusion``). A tile's
static block reaches ``window`` frames beyond it (the temporal window) and one more with local
minima (the 8 neighbours of its edge cells), so tiles are independent: nothing is shared but the
read-only features, and their results merge in plan order whatever ran them (threads here,
Dask workers in :mod:`fvvgraph.detector.matching.engine.distributed`).

A tile keeps only what the final decision needs: its candidate count, how many candidates lie
certainly below the threshold band's low end, the band's values, the cells that may be match
points, and its best candidates. Every value carries the tolerance ``tol`` of
:func:`~fvvgraph.detector.matching.engine.kernel.block_tolerance` against the canonical scores, and
every test is made with that margin: a cell is dropped only if it certainly fails, and its
``match_ties`` mark the neighbours only canonical scores can tell it from
(:mod:`fvvgraph.detector.matching.engine.decide` settles those).

Tiles whose frames all have every joint go to :func:`~.screened.screened_tile` (a lower bound,
a single-precision screen, a double refinement: the same result, two to three times faster);
tiles with missing joints, and the ``numpy`` kernel, are scored here in double precision.
"""

from __future__ import annotations

import numpy as np

from fvvgraph.detector.matching.decision import minimum_tests
from fvvgraph.detector.matching.distance import score_tile
from fvvgraph.detector.matching.engine.bounds import block_lower_bound
from fvvgraph.detector.matching.engine.exact import ExactScorer
from fvvgraph.detector.matching.engine.jobs import NEIGHBOURS, PairJob, Settings, Tile, TileResult
from fvvgraph.detector.matching.engine.kernel import compiled_kernels
from fvvgraph.detector.matching.engine.screen import SCREEN_CHUNK
from fvvgraph.detector.matching.engine.screened import screened_tile
from fvvgraph.detector.matching.temporal import temporal_filter

__all__ = ["TILE", "PairJob", "Settings", "Tile", "TileResult", "filtered_cells", "plan_tiles",
           "process_tile"]

#: Tile side in frames. A 512 x 512 tile's screened block (1 MB in float32) and ring fit one
#: core's 2 MB L2 cache, and its Python glue (which holds the GIL) is paid a quarter as often
#: as with 256: the two real takes ran in 1.23 s against 1.56 s with 256 and 1.17 s with 768
#: (best of three each, alternating, in one process).
TILE = 512


def plan_tiles(pair: int, job: PairJob, self_exclusion: int,
               side: int | None = None) -> list[Tile]:
    """The tiles of one pair, row-major; a clip against itself keeps tiles holding candidates.

    ``side`` defaults to the module's :data:`TILE` at call time (tests shrink it to cross
    tile boundaries on small clips)."""
    side = TILE if side is None else side
    fa, fb = job.fa.n_frames, job.fb.n_frames
    tiles = []
    for i0 in range(0, fa, side):
        i1 = min(fa, i0 + side)
        for j0 in range(0, fb, side):
            j1 = min(fb, j0 + side)
            if job.same and j1 - 1 - i0 <= self_exclusion:
                continue
            tiles.append(Tile(pair, i0, i1, j0, j1))
    return tiles


def _candidates(tile: Tile, job: PairJob, self_exclusion: int) -> np.ndarray:
    """``(ti, tj) bool``: the tile's cells that are candidates if finite."""
    ii = np.arange(tile.i0, tile.i1)[:, None]
    jj = np.arange(tile.j0, tile.j1)[None, :]
    return np.broadcast_to(job.candidate(ii, jj, self_exclusion),
                           (tile.i1 - tile.i0, tile.j1 - tile.j0)).copy()


def _static_block(job: PairJob, r0: int, r1: int, c0: int, c1: int,
                  s: Settings) -> tuple[np.ndarray, int]:
    """Static scores of a block, and how many degenerate cells were given canonical scores."""
    fa, fb = job.fa, job.fb
    if s.kernel == "numpy":
        complete = fa.all_complete(r0, r1) and fb.all_complete(c0, c1)
        return score_tile(fa.coords[:, :, r0:r1], fa.valid[:, r0:r1], fb.coords[:, :, c0:c1],
                          fb.valid[:, c0:c1], floor=s.floor, rescale=s.rescale,
                          complete=complete), 0
    kernels = compiled_kernels()
    out = np.empty((r1 - r0, c1 - c0))
    degenerate = np.zeros(out.shape, dtype=bool)
    if fa.complete[r0:r1].all() and fb.complete[c0:c1].all():
        kernels.block_complete(fa.coords, fa.radius, r0, r1, fb.coords, fb.radius, c0, c1,
                                  out, degenerate)
    else:
        kernels.block_masked(fa.coords, fa.valid, fa.radius, r0, r1, fb.coords, fb.valid,
                                fb.radius, c0, c1, s.floor, s.rescale, out, degenerate)
    bad = np.nonzero(degenerate)
    if bad[0].size:
        exact = ExactScorer(fa, fb, rescale=s.rescale)
        out[bad] = exact.static(bad[0] + r0, bad[1] + c0)
    return out, int(bad[0].size)


def process_tile(job: PairJob, tile: Tile, s: Settings) -> TileResult:
    """Score one tile and keep what the decision needs (see the module docstring)."""
    fa, fb = job.fa, job.fb
    halo = s.window + (1 if s.local_minima else 0)
    r0, r1 = max(0, tile.i0 - halo), min(fa.n_frames, tile.i1 + halo)
    c0, c1 = max(0, tile.j0 - halo), min(fb.n_frames, tile.j1 + halo)
    complete = fa.all_complete(r0, r1) and fb.all_complete(c0, c1)
    tol = job.tol
    limit = max(s.high, job.skip_above)
    if (complete and np.isfinite(limit)
            and block_lower_bound(fa, r0, r1, fb, c0, c1) > limit + tol):
        # Complete frames: every cell is finite, none can be in the band, a match, or the
        # pair's best (see PairJob).
        return TileResult(n_candidates=int(_candidates(tile, job, s.self_exclusion).sum()),
                          skipped=True)
    # The screen's column chunks start at multiples of SCREEN_CHUNK frames.
    c0_chunk = c0 - c0 % SCREEN_CHUNK
    if (s.kernel != "numpy" and complete and np.isfinite(job.screen_tol)
            and fb.all_complete(c0_chunk, c0)):
        return screened_tile(job, tile, s, r0, r1, c0_chunk, c1)
    cand = _candidates(tile, job, s.self_exclusion)
    static, n_exact = _static_block(job, r0, r1, c0, c1, s)
    if s.kernel != "numpy":
        return _scan_compiled(job, tile, s, static, r0, c0, n_exact)
    filtered = temporal_filter(static, s.window)
    # The tile and a ring of one cell (inf outside the matrix or where NaN).
    ring = np.full((tile.i1 - tile.i0 + 2, tile.j1 - tile.j0 + 2), np.inf)
    gi0, gj0 = max(0, tile.i0 - 1), max(0, tile.j0 - 1)
    gi1, gj1 = min(fa.n_frames, tile.i1 + 1), min(fb.n_frames, tile.j1 + 1)
    part = filtered[gi0 - r0: gi1 - r0, gj0 - c0: gj1 - c0]
    ring[gi0 - tile.i0 + 1: gi1 - tile.i0 + 1, gj0 - tile.j0 + 1: gj1 - tile.j0 + 1] = np.where(
        np.isnan(part), np.inf, part)
    values = ring[1:-1, 1:-1]
    cand &= np.isfinite(values)
    res = TileResult(n_candidates=int(cand.sum()), exact_cells=n_exact)
    if not res.n_candidates:
        return res
    rows, cols = np.nonzero(cand)
    flat = (rows + tile.i0).astype(np.int64) * fb.n_frames + (cols + tile.j0)
    v = values[rows, cols]
    res.n_below = int(np.count_nonzero(v < s.low - tol))
    in_band = (v >= s.low - tol) & (v <= s.high + tol)
    res.band_values, res.band_cells = v[in_band], flat[in_band]
    keep = v <= s.high + tol
    ties = np.zeros(v.shape, dtype=np.uint8)  # bit k: neighbour k too close to tell
    if s.local_minima:
        neighbours = np.stack([ring[rows + 1 + di, cols + 1 + dj] for di, dj in NEIGHBOURS],
                              axis=1)
        not_min, ties = minimum_tests(v, neighbours, tol)
        keep &= ~not_min
    res.match_cells, res.match_values = flat[keep], v[keep]
    res.match_ties = ties[keep]
    res.best_value = float(v.min())
    near = v <= res.best_value + 2 * tol
    res.best_cells, res.best_values = flat[near], v[near]
    return res


def _scan_compiled(job: PairJob, tile: Tile, s: Settings, static: np.ndarray, r0: int, c0: int,
                   n_exact: int) -> TileResult:
    """:func:`process_tile`'s second half in the compiled kernel (same tests, one pass)."""
    kernels = compiled_kernels()
    fa, fb = job.fa.n_frames, job.fb.n_frames
    ring = np.full((tile.i1 - tile.i0 + 2, tile.j1 - tile.j0 + 2), np.inf)
    kernels.ring_filter(static, r0, c0, max(0, tile.i0 - 1), min(fa, tile.i1 + 1),
                           max(0, tile.j0 - 1), min(fb, tile.j1 + 1), s.window, ring,
                           tile.i0 - 1, tile.j0 - 1)
    n = tile.area
    band_v, match_v, best_v = np.empty(n), np.empty(n), np.empty(n)
    band_c, match_c, best_c = (np.empty(n, np.int64) for _ in range(3))
    match_ties = np.empty(n, dtype=np.uint8)
    n_cand, n_below, n_band, n_match, n_best = kernels.scan(
        ring, tile.i0, tile.i1, tile.j0, tile.j1, fb, job.same, job.take_offset is not None,
        job.take_offset or 0, s.self_exclusion,
        s.local_minima, s.low, s.high, job.tol, band_v, band_c, match_c, match_v, match_ties,
        best_c, best_v)
    res = TileResult(n_candidates=n_cand, n_below=n_below, exact_cells=n_exact)
    if n_cand:
        res.band_values, res.band_cells = band_v[:n_band].copy(), band_c[:n_band].copy()
        res.match_cells, res.match_values = match_c[:n_match].copy(), match_v[:n_match].copy()
        res.match_ties = match_ties[:n_match].copy()
        res.best_cells, res.best_values = best_c[:n_best].copy(), best_v[:n_best].copy()
        res.best_value = float(best_v[:n_best].min())
    return res


def filtered_cells(job: PairJob, ii: np.ndarray, jj: np.ndarray, s: Settings) -> np.ndarray:
    """Filtered scores of scattered cells, each within ``job.tol`` of the canonical ones (taps
    whose yaw is ill-conditioned are scored canonically): probes, samples and near-ties."""
    fa, fb = job.fa, job.fb
    t = s.window
    reach = min(t, min(fa.n_frames, fb.n_frames) - 1) if t > 0 else 0
    shifts = np.arange(-reach, reach + 1)
    wi = ii[None, :] + shifts[:, None]
    wj = jj[None, :] + shifts[:, None]
    inside = (wi >= 0) & (wi < fa.n_frames) & (wj >= 0) & (wj < fb.n_frames)
    static = np.full(wi.shape, np.nan)
    wii, wjj = wi[inside], wj[inside]
    if s.kernel == "numpy":
        static[inside] = ExactScorer(fa, fb, rescale=s.rescale).static(wii, wjj)
    else:
        out = np.empty(wii.size)
        degenerate = np.zeros(wii.size, dtype=bool)
        if fa.complete.all() and fb.complete.all():
            compiled_kernels().cells_complete(fa.coords, fa.radius, wii, fb.coords,
                                                 fb.radius, wjj, out, degenerate)
        else:
            compiled_kernels().cells(fa.coords, fa.valid, fa.radius, wii, fb.coords,
                                        fb.valid, fb.radius, wjj, s.floor, s.rescale, out,
                                        degenerate)
        if degenerate.any():
            out[degenerate] = ExactScorer(fa, fb, rescale=s.rescale).static(
                wii[degenerate], wjj[degenerate])
        static[inside] = out
    finite = ~np.isnan(static)
    count = finite.sum(axis=0)
    total = np.where(finite, static, 0.0).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)
