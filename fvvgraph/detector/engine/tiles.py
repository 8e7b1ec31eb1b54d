"""Tile planning and the work on one tile: scores, candidates, threshold band, match candidates.

A pair's filtered matrix ``S_w`` is cut into square tiles (``TILE`` frames a side; a clip
against itself only where a cell may be a candidate, ``j - i > self_exclusion``). A tile's
static block reaches ``window`` frames beyond it (the temporal window) and one more with local
minima (the 8 neighbours of its edge cells), so tiles are independent: nothing is shared but the
read-only features, and their results merge in plan order whatever ran them (threads here,
Dask workers in :mod:`fvvgraph.detector.engine.distributed`).

A tile keeps only what the final decision needs: its candidate count, how many candidates lie
certainly below the threshold band's low end, the band's values, the cells that may be match
points, and its best candidates. With the compiled kernel every value carries the tolerance
``tol`` of :func:`~fvvgraph.detector.engine.kernel.block_tolerance`, and every test is made
with that margin: a cell is dropped only if it certainly fails, and is marked ``ambiguous``
when only an exact score can tell (:mod:`fvvgraph.detector.engine.search` settles those).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fvvgraph.detector.engine.bounds import block_lower_bound
from fvvgraph.detector.engine.exact import ExactScorer
from fvvgraph.detector.engine.features import FrameFeatures
from fvvgraph.detector.engine.kernel import block_tolerance, compiled_kernels
from fvvgraph.detector.engine.screen import SCREEN_CHUNK, screen_kernels, screen_tolerance
from fvvgraph.detector.temporal import temporal_filter

__all__ = ["TILE", "PairJob", "Settings", "Tile", "TileResult", "filtered_cells", "plan_tiles",
           "process_tile"]

#: Tile side in frames: a 256 x 256 tile's working set (~2 MB) fits one core's L2 cache.
TILE = 256
_NEIGHBOURS = [(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]


@dataclass(frozen=True)
class Settings:
    """What every tile of a pass needs to know (plain values: cheap to send to a worker).

    ``low`` and ``high`` bound the threshold in metres (equal for a fixed threshold; the
    quantile's estimated interval otherwise; may be infinite).
    """

    window: int
    self_exclusion: int
    local_minima: bool
    rescale: bool
    floor: bool
    low: float
    high: float
    kernel: str = "numba"


@dataclass(frozen=True, eq=False)
class PairJob:
    """One pair of clips: indices, features (the same object for a clip against itself), the
    score tolerance of the kernel used (0 for the exact numpy path), ``skip_above``, for two
    clips of one take the offset of ``b`` in ``a``'s timeline
    (:func:`~fvvgraph.detector.matchpoints.take_offset`), and the margin of the
    single-precision screen of complete tiles (:mod:`~fvvgraph.detector.engine.screen`).
    Reported values carry ``tol`` (screened ones are refined first), the band's ``screen_tol``.

    Lower bounds may rule out tiles and cells above ``max(high, skip_above)``: with
    ``skip_above = inf`` (the default) a tile reports its own best exactly; with an upper bound
    of the pair's best score, that best is still found; with ``-inf`` a tile's best is right
    only if it is at most ``high`` (the caller checks: :func:`~.search.run_engine`)."""

    a: int
    b: int
    fa: FrameFeatures
    fb: FrameFeatures
    tol: float
    skip_above: float = np.inf
    take_offset: int | None = None
    screen_tol: float = np.inf

    @property
    def same(self) -> bool:
        return self.a == self.b

    @classmethod
    def make(cls, a: int, b: int, fa: FrameFeatures, fb: FrameFeatures, kernel: str,
             take_offset: int | None = None) -> PairJob:
        fb = fa if a == b else fb
        incomplete = not (bool(fa.complete.all()) and bool(fb.complete.all()))
        tol = 0.0 if kernel == "numpy" else block_tolerance(fa.extent(), fb.extent(),
                                                            fa.n_joints, incomplete)
        screen_tol = (np.inf if kernel == "numpy"
                      else screen_tolerance(fa.extent(), fb.extent(), fa.n_joints))
        return cls(a, b, fa, fb, tol, take_offset=None if a == b else take_offset,
                   screen_tol=screen_tol)

    def candidate(self, ii: np.ndarray, jj: np.ndarray, self_exclusion: int) -> np.ndarray:
        """Whether cells may be candidates (if finite): outside the trivial band."""
        if self.same:
            return np.asarray(jj - ii > self_exclusion)
        if self.take_offset is not None:
            return np.asarray(np.abs(ii - (jj + self.take_offset)) > self_exclusion)
        return np.ones(np.broadcast(ii, jj).shape, dtype=bool)


@dataclass(frozen=True)
class Tile:
    """Rows ``[i0, i1)`` x columns ``[j0, j1)`` of pair ``pair`` (its index in the plan)."""

    pair: int
    i0: int
    i1: int
    j0: int
    j1: int

    @property
    def area(self) -> int:
        return (self.i1 - self.i0) * (self.j1 - self.j0)


@dataclass
class TileResult:
    """What one tile found; flat cell indices are ``i * Fb + j`` of the pair's matrix."""

    n_candidates: int = 0
    n_below: int = 0
    band_values: np.ndarray = field(default_factory=lambda: np.empty(0))
    band_cells: np.ndarray = field(default_factory=lambda: np.empty(0, np.int64))
    match_cells: np.ndarray = field(default_factory=lambda: np.empty(0, np.int64))
    match_values: np.ndarray = field(default_factory=lambda: np.empty(0))
    match_ambiguous: np.ndarray = field(default_factory=lambda: np.empty(0, bool))
    best_value: float = np.inf
    best_cells: np.ndarray = field(default_factory=lambda: np.empty(0, np.int64))
    best_values: np.ndarray = field(default_factory=lambda: np.empty(0))
    skipped: bool = False
    exact_cells: int = 0


def plan_tiles(pair: int, job: PairJob, self_exclusion: int, side: int = TILE) -> list[Tile]:
    """The tiles of one pair, row-major; a clip against itself keeps tiles holding candidates."""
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
    """Static scores of a block, and how many degenerate cells were recomputed exactly."""
    fa, fb = job.fa, job.fb
    if s.kernel == "numpy":
        return ExactScorer(fa, fb, rescale=s.rescale).block(r0, r1, c0, c1), 0
    kernels = compiled_kernels()
    out = np.empty((r1 - r0, c1 - c0))
    degenerate = np.zeros(out.shape, dtype=bool)
    if fa.complete[r0:r1].all() and fb.complete[c0:c1].all():
        kernels["block_complete"](fa.coords, fa.radius, r0, r1, fb.coords, fb.radius, c0, c1,
                                  out, degenerate)
    else:
        kernels["block_masked"](fa.coords, fa.valid, fa.radius, r0, r1, fb.coords, fb.valid,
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
    if s.kernel != "numpy" and complete and np.isfinite(job.screen_tol):
        return _screened_tile(job, tile, s, r0, r1, c0, c1)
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
    ambiguous = np.zeros(v.shape, dtype=bool)
    if s.local_minima:
        not_min = np.zeros(v.shape, dtype=bool)
        for di, dj in _NEIGHBOURS:
            nb = ring[rows + 1 + di, cols + 1 + dj]
            not_min |= v > nb + 2 * tol
            ambiguous |= v >= nb - 2 * tol
        ambiguous &= ~not_min
        # Ties between exactly equal values are minima by the definition; only a nonzero
        # tolerance makes a near-tie undecidable here.
        if tol == 0.0:
            ambiguous[:] = False
        keep &= ~not_min
    res.match_cells, res.match_values = flat[keep], v[keep]
    res.match_ambiguous = ambiguous[keep]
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
    kernels["ring_filter"](static, r0, c0, max(0, tile.i0 - 1), min(fa, tile.i1 + 1),
                           max(0, tile.j0 - 1), min(fb, tile.j1 + 1), s.window, ring,
                           tile.i0 - 1, tile.j0 - 1)
    n = tile.area
    band_v, match_v, best_v = np.empty(n), np.empty(n), np.empty(n)
    band_c, match_c, best_c = (np.empty(n, np.int64) for _ in range(3))
    match_amb = np.empty(n, dtype=bool)
    n_cand, n_below, n_band, n_match, n_best = kernels["scan"](
        ring, tile.i0, tile.i1, tile.j0, tile.j1, fb, job.same, job.take_offset is not None,
        job.take_offset or 0, s.self_exclusion,
        s.local_minima, s.low, s.high, job.tol, band_v, band_c, match_c, match_v, match_amb,
        best_c, best_v)
    res = TileResult(n_candidates=n_cand, n_below=n_below, exact_cells=n_exact)
    if n_cand:
        res.band_values, res.band_cells = band_v[:n_band].copy(), band_c[:n_band].copy()
        res.match_cells, res.match_values = match_c[:n_match].copy(), match_v[:n_match].copy()
        res.match_ambiguous = match_amb[:n_match].copy()
        res.best_cells, res.best_values = best_c[:n_best].copy(), best_v[:n_best].copy()
        res.best_value = float(best_v[:n_best].min())
    return res


def _screened_tile(job: PairJob, tile: Tile, s: Settings, r0: int, r1: int, c0: int,
                   c1: int) -> TileResult:
    """:func:`process_tile` for complete frames: screen in float32, refine in float64.

    The screen's tests use ``job.screen_tol``; every cell they leave open is rescored in double
    precision and tested again with ``job.tol``, so the result is the double kernel's.
    """
    kernels = screen_kernels()
    fa, fb = job.fa, job.fb
    static = np.empty((r1 - r0, c1 - c0), np.float32)
    degenerate = np.zeros(static.shape, dtype=bool)
    ring = np.full((tile.i1 - tile.i0 + 2, tile.j1 - tile.j0 + 2), np.inf, np.float32)
    ring_rows = (max(0, tile.i0 - 1), min(fa.n_frames, tile.i1 + 1))
    ring_cols = (max(0, tile.j0 - 1), min(fb.n_frames, tile.j1 + 1))
    # A cell above this can be neither in the band, nor a match, nor the pair's best (the
    # probe's score bounds that); the margin covers the bound's and the screen's rounding.
    cutoff = max(s.high, job.skip_above) + 2 * job.screen_tol
    prune = bool(np.isfinite(cutoff))
    need = np.full((static.shape[0], -(-static.shape[1] // SCREEN_CHUNK)), not prune)
    if prune:
        kernels["bound32"](fa.radius32, fa.height32, r0, r1, fb.radius32, fb.height32, c0, c1,
                           static)
        kernels["window32"](static, r0, c0, *ring_rows, *ring_cols, s.window, ring,
                            tile.i0 - 1, tile.j0 - 1)
        kernels["needed"](ring, cutoff, r0, c0, tile.i0 - 1, tile.j0 - 1, s.window, need)
    columns = kernels["chunked"](fb.coords, fb.coords32, fb.radius_norm, c0, c1)
    kernels["block32"](fa.coords, fa.coords32, fa.radius_norm, r0, r1, columns, c1 - c0, need,
                       static, degenerate)
    exact = _LazyExact(fa, fb, s.rescale)
    n_degenerate = 0
    if degenerate.any():
        bad = np.nonzero(degenerate)
        static[bad] = exact.scorer.static(bad[0] + r0, bad[1] + c0)
        n_degenerate = int(bad[0].size)
    kernels["window32"](static, r0, c0, *ring_rows, *ring_cols, s.window, ring, tile.i0 - 1,
                        tile.j0 - 1)
    size = 2 * tile.area
    rec_i, rec_j = np.empty(size, np.int64), np.empty(size, np.int64)
    kind, ties = np.empty(size, np.uint8), np.empty(size, np.uint8)
    n_cand, n_below, n_rec = kernels["screen"](
        ring, tile.i0, tile.i1, tile.j0, tile.j1, job.same, job.take_offset is not None,
        job.take_offset or 0, s.self_exclusion, s.local_minima, s.low, s.high, job.screen_tol,
        rec_i, rec_j, kind, ties)
    res = TileResult(n_candidates=n_cand, exact_cells=n_degenerate)
    if not n_cand:
        return res
    rec_i, rec_j, kind, ties = rec_i[:n_rec], rec_j[:n_rec], kind[:n_rec], ties[:n_rec]
    fbn = fb.n_frames
    # Band: screened values (the quantile's resolution allows for job.screen_tol).
    band = (kind & 1).astype(bool)
    res.n_below = n_below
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
    ambiguous = np.zeros(v.shape, dtype=bool)
    if s.local_minima and maybe.any():
        for bit, (di, dj) in enumerate(_NEIGHBOURS):
            tied = maybe & ((ties >> bit) & 1).astype(bool)
            if not tied.any():
                continue
            nb = refiner.filtered(rec_i[tied] + di, rec_j[tied] + dj)
            centre = v[tied]
            idx = np.flatnonzero(tied)
            ambiguous[idx] |= centre >= nb - 2 * tol
            maybe[idx[centre > nb + 2 * tol]] = False
        ambiguous &= maybe
    res.match_cells, res.match_values = flat[maybe], v[maybe]
    res.match_ambiguous = ambiguous[maybe]
    best = kind == 4
    if best.any():  # none when the bound ruled out every cell: all above the pair's best
        res.best_value = float(v[best].min())
        near = best & (v <= res.best_value + 2 * tol)
        res.best_cells, res.best_values = flat[near], v[near]
    res.exact_cells += refiner.n_exact
    return res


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
        kernels = screen_kernels()
        ii, jj = np.ascontiguousarray(ii, np.int64), np.ascontiguousarray(jj, np.int64)
        if kernels["taps64"](fa.coords, fa.radius, fb.coords, fb.radius, self.r0, self.c0,
                             fa.n_frames, fb.n_frames, self.window, ii, jj, self.static,
                             self.done, self.degenerate):
            ri, rj = np.nonzero(self.degenerate)
            self.static[ri, rj] = self.exact.scorer.static(ri + self.r0, rj + self.c0)
            self.degenerate[ri, rj] = False
            self.n_exact += int(ri.size)
        out = np.empty(ii.size)
        kernels["means64"](self.static, self.r0, self.c0, fa.n_frames, fb.n_frames,
                           self.window, ii, jj, out)
        return out


def filtered_cells(job: PairJob, ii: np.ndarray, jj: np.ndarray, s: Settings) -> np.ndarray:
    """Filtered scores of scattered cells, each within ``job.tol`` of the direct path's (taps
    whose yaw is ill-conditioned are scored exactly): probes, samples and near-ties."""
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
            compiled_kernels()["cells_complete"](fa.coords, fa.radius, wii, fb.coords,
                                                 fb.radius, wjj, out, degenerate)
        else:
            compiled_kernels()["cells"](fa.coords, fa.valid, fa.radius, wii, fb.coords,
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
