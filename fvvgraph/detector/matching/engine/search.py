"""The engine's entry point: every pair of clips, tiled, both cores, exactly the direct result.

:func:`find_match_points_fast` (:mod:`~.dispatch`, which takes the direct path for small work)
returns the :class:`~fvvgraph.io.matchfile.MatchSet` that
:func:`fvvgraph.detector.matching.matchpoints.find_match_points` returns for the same arguments —
the same match points in the same order, the same pair counts and best cells, the same threshold
(bit for bit, also for a quantile) — without ever holding a pair's full matrix:

1. per-frame features once per clip (:mod:`~fvvgraph.detector.matching.engine.features`);
2. for a quantile threshold, an interval for it from a uniform sample of cells
   (:mod:`~fvvgraph.detector.matching.engine.threshold`);
3. one pass over independent tiles (:mod:`~.tiles`) on a pool of threads (the compiled kernels
   release the GIL) or on a Dask cluster (:mod:`~.distributed`). Tiles of complete frames are
   screened in single precision after pivot and per-cell lower bounds have ruled out what
   lies above the threshold interval, and what they report is refined in double
   (:mod:`~.screen`); exact block bounds skip whole tiles (:mod:`~.bounds`);
4. a pair whose best cell lies above the interval (the pass ruled it out) has its tiles run
   again for that cell alone, bounded by a probe of its scores (:func:`_settle_best`); with an
   absolute threshold, a pair of small pivot grid (a short take against the others) is probed
   where its poses are closest before the pass, which then finds its best itself
   (:func:`_guide`);
5. the threshold from two order statistics, and every decision the kernels' tolerance leaves
   open settled with bit-identical scores (:mod:`~.exact`); see :mod:`~.decide`.

Match scores are the double kernel's (within ``1e-9`` of the frames' extent of the direct
path's, about ``1e-14`` relative in practice; exact with ``kernel="numpy"``); each pair's best
score, the threshold and the match points' transforms are the direct path's bit for bit.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from typing import Any, cast

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.detector.matching.engine.bounds import PIVOT, pivot_features
from fvvgraph.detector.matching.engine.decide import Accumulator, build_matchset, resolve_quantile
from fvvgraph.detector.matching.engine.features import FrameFeatures, frame_features
from fvvgraph.detector.matching.engine.kernel import KERNELS, choose_kernel
from fvvgraph.detector.matching.engine.threshold import quantile_interval
from fvvgraph.detector.matching.engine.tiles import (
    PairJob,
    Settings,
    Tile,
    TileResult,
    filtered_cells,
    plan_tiles,
    process_tile,
)
from fvvgraph.detector.matching.matchpoints import (
    Threshold,
    clip_pairs,
    take_offset,
)
from fvvgraph.detector.presets import Preset, get_preset
from fvvgraph.detector.presets import resolve_window as _window
from fvvgraph.errors import InputError
from fvvgraph.io.matchfile import MatchSet

__all__ = ["KERNELS", "EngineResult", "EngineStats", "check_clips", "run_engine"]

log = logging.getLogger(__name__)

# Below this many candidate cells the band simply holds all of them (no sample needed).
_SMALL = 4_000_000
_PROBES = 256
# Frames between the pivots a guided probe compares (every other pivot: the probe's matrix
# product a quarter of the whole grid's).
_GUIDE_STEP = 2 * PIVOT
# Pairs with at most this many pairs of those get a guided probe before the pass (_guide): a
# 10 s take against a stored take of up to 4 min (39 x 900: the probe costs about a third of
# the pair's pass, a rerun all of it), not two long takes, where few pairs lack a match and
# probing all would cost more than rerunning those.
_GUIDED_PIVOTS = 50_000
# Pairs of at most this many cells (two clips of a few seconds, as a segmented library holds by
# the thousand) are screened whole with an absolute threshold: the pass finds their best
# itself, and screening every cell of one costs less than a probe's Python glue (10 minutes of
# segmented clips, 6,786 such pairs, one core: 9.5 s of CPU against 12.3 s with probes).
_WHOLE_CELLS = 40_000
_SAMPLE_CHUNK = 16_384
_Z = 6.0

Runner = Callable[[Callable[[Tile], TileResult], Sequence[Tile]], Iterable[TileResult]]


@dataclass(frozen=True)
class EngineStats:
    """How the engine got there (for reports and benchmarks; not part of the result)."""

    kernel: str
    workers: int
    tiles: int
    tiles_skipped: int
    cells: int
    band: int
    exact_cells: int
    passes: int
    threshold_interval: tuple[float, float]
    best_reruns: int = 0


@dataclass(frozen=True)
class EngineResult:
    matchset: MatchSet
    stats: EngineStats


def check_clips(clips: Sequence[Clip]) -> list[Clip]:
    """Clips the engine can compare: a non-empty list of uniquely named clips of one layout."""
    clips = list(clips)
    if not clips:
        raise InputError("find_match_points_fast: no clips given")
    for k, c in enumerate(clips):
        if not isinstance(c, Clip):
            raise InputError(
                f"find_match_points_fast: clips[{k}] is a {type(c).__name__}, not a Clip")
    names = [c.name for c in clips]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise InputError(f"clip names must be unique; repeated: {dupes}")
    first = clips[0]
    for c in clips[1:]:
        if c.layout.joints != first.layout.joints:
            raise InputError(
                f"clip '{c.name}': layout '{c.layout.name}' ({c.n_joints} joints) differs from "
                f"clip '{first.name}''s layout '{first.layout.name}' ({first.n_joints} joints); "
                "clips compared must share one joint layout"
            )
    return clips




def _candidate_area(job: PairJob, self_exclusion: int) -> int:
    fa, fb = job.fa.n_frames, job.fb.n_frames
    if job.take_offset is not None:
        rows = np.arange(fa)[:, None]
        inside = np.clip(np.minimum(fb - 1, rows - job.take_offset + self_exclusion)
                         - np.maximum(0, rows - job.take_offset - self_exclusion) + 1, 0, None)
        return int(fa * fb - inside.sum())
    if not job.same:
        return fa * fb
    d = fa - self_exclusion - 1
    return d * (d + 1) // 2 if d > 0 else 0


def _random_cells(job: PairJob, count: int, self_exclusion: int,
                  gen: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``count`` cells drawn uniformly among the pair's candidate positions."""
    fa, fb = job.fa.n_frames, job.fb.n_frames
    ii, jj, have = [], [], 0
    while have < count:
        i = gen.integers(0, fa, 4 * (count - have) + 16)
        j = gen.integers(0, fb, i.size)
        ok = job.candidate(i, j, self_exclusion)
        ii.append(i[ok])
        jj.append(j[ok])
        have += int(ok.sum())
    return np.concatenate(ii)[:count], np.concatenate(jj)[:count]


def _probe(job: PairJob, s: Settings, gen: np.random.Generator) -> PairJob:
    """The pair's job with ``skip_above``: the lowest score of a few of its cells.

    The cells are drawn at random and, with the compiled kernels, also taken where the pivot
    grid (:mod:`~.bounds`) says the poses are closest: a probe near the pair's best makes
    ``skip_above`` tight, so the bounds rule out almost all of the pair when it is run again.
    """
    area = _candidate_area(job, s.self_exclusion)
    if area == 0 or s.kernel == "numpy":
        return job
    ii, jj = _random_cells(job, min(_PROBES, area), s.self_exclusion, gen)
    gi, gj = _guided_cells(job, s)
    values = filtered_cells(job, np.concatenate([ii, gi]), np.concatenate([jj, gj]), s)
    finite = values[np.isfinite(values)]
    return replace(job, skip_above=float(finite.min()) + job.tol) if finite.size else job


def _guided_cells(job: PairJob, s: Settings) -> tuple[np.ndarray, np.ndarray]:
    """Up to :data:`_PROBES` candidate cells at the pivot pairs (every :data:`_GUIDE_STEP`
    frames) whose frames' cylindrical coordinates (:mod:`~.bounds`, their window means) are
    closest in squared distance, from one matrix product: a heuristic choice of cells, whose
    scores are then computed, so any choice (whatever the BLAS's rounding) gives the same
    result."""
    pa, pb = pivot_features(job.fa, s.window), pivot_features(job.fb, s.window)
    step = _GUIDE_STEP // PIVOT  # every step-th pivot
    ua = pa.grid[:, :, ::step].reshape(-1, pa.grid[0, 0, ::step].size).T.astype(np.float64)
    ub = pb.grid[:, :, ::step].reshape(-1, pb.grid[0, 0, ::step].size).T.astype(np.float64)
    d = (ua * ua).sum(axis=1)[:, None] + (ub * ub).sum(axis=1)[None, :] - 2.0 * (ua @ ub.T)
    d[~pa.usable[::step]] = np.inf
    d[:, ~pb.usable[::step]] = np.inf
    ii, jj = np.divmod(np.arange(d.size), d.shape[1])
    ii, jj = ii * _GUIDE_STEP, jj * _GUIDE_STEP
    ok = (ii < job.fa.n_frames) & (jj < job.fb.n_frames) & np.isfinite(d.ravel())
    ok &= job.candidate(ii, jj, s.self_exclusion)
    flat = np.flatnonzero(ok)
    if flat.size > _PROBES:
        flat = flat[np.argpartition(d.ravel()[flat], _PROBES)[:_PROBES]]
    return ii[flat], jj[flat]


def _sample(jobs: list[PairJob], areas: np.ndarray, size: int, s: Settings,
            gen: np.random.Generator, workers: int = 1) -> np.ndarray:
    """Filtered scores of ``size`` cells drawn uniformly among all pairs' candidates (drawn in
    order from ``gen``; scored in chunks on ``workers`` threads: the kernel releases the GIL)."""
    counts = gen.multinomial(size, areas / areas.sum())
    chunks = []
    for job, count in zip(jobs, counts.tolist(), strict=True):
        if count:
            ii, jj = _random_cells(job, count, s.self_exclusion, gen)
            chunks += [(job, ii[k:k + _SAMPLE_CHUNK], jj[k:k + _SAMPLE_CHUNK])
                       for k in range(0, ii.size, _SAMPLE_CHUNK)]

    def score(chunk: tuple[PairJob, np.ndarray, np.ndarray]) -> np.ndarray:
        return filtered_cells(chunk[0], chunk[1], chunk[2], s)

    if workers > 1 and len(chunks) > 1:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            values = list(pool.map(score, chunks))
    else:
        values = [score(c) for c in chunks]
    sample = np.concatenate(values) if values else np.empty(0)
    return sample[np.isfinite(sample)]


def _thread_runner(workers: int) -> Runner:
    def run(fn: Callable[[Tile], TileResult], tiles: Sequence[Tile]) -> Iterator[TileResult]:
        if workers <= 1:
            yield from map(fn, tiles)
            return
        with ThreadPoolExecutor(max_workers=workers) as pool:
            # Bounded look-ahead keeps the results waiting to be merged few.
            window = 8 * workers
            pending = [pool.submit(fn, t) for t in tiles[:window]]
            for k in range(len(tiles)):
                result = pending[k].result()
                pending[k] = None  # type: ignore[call-overload]
                if k + window < len(tiles):
                    pending.append(pool.submit(fn, tiles[k + window]))
                yield result
    return run


def run_engine(
    clips: Sequence[Clip],
    preset: str | Preset = "paper",
    *,
    window: int | None = None,
    threshold: str | float | Threshold | None = None,
    progress: Callable[[int], None] | None = None,
    workers: int = 2,
    kernel: str = "auto",
    rng: np.random.Generator | int | None = 0,
    runner: Runner | None = None,
    features: Sequence[FrameFeatures] | None = None,
    pairs: Sequence[tuple[int, int]] | None = None,
) -> EngineResult:
    """:func:`find_match_points_fast` with its statistics.

    ``runner`` maps the tile function over tiles in order (default: a pool of ``workers`` threads);
    ``features`` reuses per-clip features (one per clip, the preset's alignment); ``pairs`` compares
    only those ``(a, b)``, ``a <= b`` (the result's ``pairs`` and matches cover just them: the
    on-set path of :class:`~fvvgraph.detector.matching.engine.library.MatchLibrary`; a quantile is
    then taken over those pairs only). ``rng`` seeds the threshold sample and the probes, which
    change the work done, never the result.
    """
    clips = check_clips(clips)
    p = get_preset(preset)
    t = _window(p, window)
    thr = Threshold.parse(p.threshold if threshold is None else threshold)
    kern = choose_kernel(kernel)
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise InputError(f"workers: expected an integer >= 1, got {workers!r}")
    started = time.perf_counter()
    gen = cast("np.random.Generator", _LazyGenerator(rng))  # forwards every attribute
    if features is None:
        feats = [frame_features(c, p.alignment) for c in clips]
    else:
        feats = list(features)
        if len(feats) != len(clips) or any(f.alignment != p.alignment for f in feats):
            raise InputError(f"features: expected {len(clips)} with alignment '{p.alignment}'")
    base = Settings(window=t, self_exclusion=p.self_exclusion, local_minima=p.local_minima,
                    rescale=p.missing_joints == "rescale", floor=p.alignment == "floor",
                    low=-np.inf, high=np.inf, kernel=kern)
    wanted = clip_pairs(len(clips)) if pairs is None else [(int(a), int(b)) for a, b in pairs]
    for a, b in wanted:
        if not 0 <= a <= b < len(clips):
            raise InputError(f"pairs: expected 0 <= a <= b < {len(clips)}, got ({a}, {b})")
    if kern == "c":
        # The screen's bounds take each clip's pivots: made here, once, where every tile would
        # otherwise make them on first use, both threads at once.
        for k in sorted({k for pair in wanted for k in pair}):
            if feats[k].complete.all():
                pivot_features(feats[k], t)
    # Tiles may rule out everything above the band (skip_above -inf); a pair whose best then
    # lies above the band is rescored for its best alone after the pass (see _settle_best).
    jobs = [replace(PairJob.make(a, b, feats[a], feats[b], kern, take_offset(clips[a], clips[b])),
                    skip_above=-np.inf) for a, b in wanted]
    areas = np.array([_candidate_area(j, p.self_exclusion) for j in jobs], dtype=np.float64)
    n_joints = clips[0].n_joints
    z = _Z
    low, high = -np.inf, np.inf
    sample = np.empty(0)
    if thr.kind != "quantile":
        low = high = thr.metres(n_joints)
    elif areas.sum() > _SMALL:
        size = int(min(2_000_000, max(20_000, areas.sum() // 1000)))
        sample = _sample(jobs, areas, size, base, gen, int(workers))
        low, high = quantile_interval(sample, thr.value, z=z)
    if thr.kind != "quantile":
        guide = replace(base, low=low, high=high)
        jobs = [_guide(job, guide) for job in jobs]
    run = runner or _thread_runner(int(workers))
    passes = 0
    while True:
        passes += 1
        s = replace(base, low=low, high=high)
        acc = Accumulator(jobs, s)
        tiles = [tile for k, job in enumerate(jobs)
                 for tile in plan_tiles(k, job, s.self_exclusion)]
        shares = _progress_shares(jobs, tiles) if progress is not None and passes == 1 else None
        for k, result in enumerate(run(_TileFn(jobs, s), tiles)):
            acc.add(tiles[k].pair, result)
            if shares is not None and progress is not None and shares[k]:
                progress(shares[k])
        if thr.kind != "quantile":
            cut = low
            break
        resolved = resolve_quantile(acc, thr.value)
        if resolved is not None:
            cut = resolved
            break
        log.info("threshold interval [%g, %g] missed the quantile; widening", low, high)
        if not (np.isfinite(low) or np.isfinite(high)):
            raise RuntimeError("quantile threshold not found with an unbounded band")
        z *= 8
        low, high = ((-np.inf, np.inf) if z > 1e4 or not sample.size
                     else quantile_interval(sample, thr.value, z=z))
    reruns = _settle_best(acc, jobs, s, run, gen)
    matchset = build_matchset(clips, p, t, thr, cut, acc, int(workers))
    log.info("engine (%s kernels): %.2f s, %d tiles (%d skipped by the bound), %d pass(es)",
             kern, time.perf_counter() - started, len(tiles), acc.skipped, passes)
    stats = EngineStats(kern, int(workers), len(tiles), acc.skipped, acc.cells, acc.band_size,
                        acc.exact_cells, passes, (float(low), float(high)), reruns)
    return EngineResult(matchset, stats)


def _settle_best(acc: Accumulator, jobs: list[PairJob], s: Settings, run: Runner,
                 gen: np.random.Generator) -> int:
    """Rescore, for their best cell only, the pairs whose best the pass may have missed.

    The pass ruled out cells above ``max(s.high, skip_above)``, so a pair's best is certain
    when a tile found a score at most ``s.high``, or when its ``skip_above`` was an upper
    bound of its best (a probe's: see :func:`_guide`); any other pair's tiles run again with
    ``skip_above`` from a probe and only their best cells replace the pass's. Returns the
    number of pairs rescored.
    """
    again = []
    for k, job in enumerate(jobs):
        found = min((r.best_value for r in acc.best[k]), default=np.inf)
        if (job.skip_above == -np.inf and not found + job.tol <= s.high
                and _candidate_area(job, s.self_exclusion) > 0):
            again.append(k)
    if not again:
        return 0
    probed = list(jobs)
    for k in again:
        probed[k] = _probe(replace(jobs[k], skip_above=np.inf), s, gen)
    tiles = [tile for k in again for tile in plan_tiles(k, probed[k], s.self_exclusion)]
    best: dict[int, list[TileResult]] = {k: [] for k in again}
    for tile, result in zip(tiles, run(_TileFn(probed, s), tiles), strict=True):
        if np.isfinite(result.best_value):
            best[tile.pair].append(result)
    for k in again:
        acc.best[k] = best[k]
    return len(again)


def _guide(job: PairJob, s: Settings) -> PairJob:
    """A pair of small pivot grid (an on-set take against the library) with ``skip_above``
    from a guided probe when that probe found no score at most ``s.high``: the pass then finds
    the pair's best itself, at a cutoff just above ``s.high``, instead of running the pair's
    tiles again afterwards; a pair of at most :data:`_WHOLE_CELLS` cells with ``skip_above``
    inf (screened whole, no probe). Other pairs, and the ``numpy`` kernel, keep
    ``skip_above``."""
    if s.kernel == "numpy" or not np.isfinite(s.high) or not (
            job.fa.complete.all() and job.fb.complete.all()):
        return job
    if job.fa.n_frames * job.fb.n_frames <= _WHOLE_CELLS:
        return replace(job, skip_above=np.inf)
    pivots = (((job.fa.n_frames - 1) // _GUIDE_STEP + 2)
              * ((job.fb.n_frames - 1) // _GUIDE_STEP + 2))
    if pivots > _GUIDED_PIVOTS or _candidate_area(job, s.self_exclusion) == 0:
        return job
    ii, jj = _guided_cells(job, s)
    values = filtered_cells(job, ii, jj, s)
    finite = values[np.isfinite(values)]
    if not finite.size or finite.min() <= s.high:
        return job
    return replace(job, skip_above=float(finite.min()) + job.tol)


class _LazyGenerator:
    """``np.random.default_rng(seed)``, made when first drawn from: most runs with an absolute
    threshold draw nothing, and importing ``numpy.random`` costs a fresh command 10 ms."""

    def __init__(self, seed: np.random.Generator | int | None) -> None:
        self._seed = seed
        self._gen: np.random.Generator | None = None

    def __getattr__(self, name: str) -> Any:
        if self._gen is None:
            self._gen = np.random.default_rng(self._seed)
        return getattr(self._gen, name)


class _TileFn:
    """``process_tile`` bound to the jobs and settings (a picklable callable for Dask)."""

    def __init__(self, jobs: list[PairJob], s: Settings) -> None:
        self.jobs, self.s = jobs, s

    def __call__(self, tile: Tile) -> TileResult:
        return process_tile(self.jobs[tile.pair], tile, self.s)


def _progress_shares(jobs: list[PairJob], tiles: list[Tile]) -> list[int]:
    """Frame pairs to report per tile: each pair's ``Fa * Fb`` spread over its tiles."""
    shares = [0] * len(tiles)
    by_pair: dict[int, list[int]] = {}
    for k, tile in enumerate(tiles):
        by_pair.setdefault(tile.pair, []).append(k)
    for pair, idx in by_pair.items():
        total = jobs[pair].fa.n_frames * jobs[pair].fb.n_frames
        area = sum(tiles[k].area for k in idx)
        done = 0
        for k in idx:
            shares[k] = total * tiles[k].area // area
            done += shares[k]
        shares[idx[-1]] += total - done
    return shares
