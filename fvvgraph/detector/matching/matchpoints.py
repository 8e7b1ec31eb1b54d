"""Match points: frame pairs where two clips can be cut together.

The definition (the reference a faster engine must reproduce exactly). For every unordered pair
of clips ``(a, b)``, ``a <= b`` in input order, each clip with itself included:

1. ``S_s = frame_distances(a, b, preset)`` and ``S_w = temporal_filter(S_s, window)``
   (:func:`filtered_matrices`).
2. **Candidates**: finite cells of ``S_w``; for a clip with itself only ``j - i > self_exclusion``
   (the matrix is symmetric and cells near the diagonal are trivial matches). Two clips cut from
   one take (the same non-empty :attr:`Clip.take <fvvgraph.clip.Clip.take>`) share its timeline:
   cells whose take frames lie within ``self_exclusion`` of each other,
   ``|(take_start_a + i) - (take_start_b + j)| <= self_exclusion``, are the recording's own
   continuity, not matches (:func:`take_offset`).
3. **Threshold**: one value in metres summed over joints for all pairs (:class:`Threshold`); a
   quantile is taken over the candidate cells of every pair compared.
4. **Match points**: candidates with ``S_w(i, j) <= threshold`` and, with ``local_minima``, no
   finite 8-neighbour lower than them (``S_w(i, j) <= S_w(n)``; ties are all kept, neighbours in
   the trivial band count, NaN neighbours do not); a cell whose temporal window the matrix edge
   cuts short must also be a minimum when its neighbours are scored with the same taps.
5. Ordered by ``(a, b, i, j)``. Each carries the yaw-only transform (:func:`yaw_align` of those
   two frames alone, the preset's translation model) carrying ``b[j]`` onto ``a[i]``.

A pair's **best** cell is its lowest candidate (first in ``(i, j)`` order on ties), whatever the
threshold — the paper's Table 2.

**On every machine the same.** Every comparison above (and the quantile's order statistics) is made
on the *canonical* scores of :mod:`fvvgraph.detector.matching.canonical`, computed in one fixed
order of IEEE-754 operations; matrices computed by BLAS decide only where they are clearly on one
side, and the rest is settled by :mod:`fvvgraph.detector.matching.decision`. Scores are recorded
rounded to 10 µm (summed over joints), transforms canonically. So the same clips give the same match
points and the same file on any x86-64 or ARM64 machine, whichever SIMD kernels numpy and OpenBLAS
pick there, and the engine (:mod:`fvvgraph.detector.matching.engine`) gives them too.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.detector.matching.canonical import (
    CanonicalScorer,
    canonical_transforms,
    frame_extent,
    score_tolerance,
)
from fvvgraph.detector.matching.decision import (
    NEIGHBOURS,
    SCORE_DECIMALS,
    band_order_statistic,
    border_minima,
    minimum_tests,
    quantile_from_order_statistics,
    round_scores,
    settle_best,
    settle_matches,
)
from fvvgraph.detector.matching.distance import frame_distances, per_joint_mm, prepare_frames
from fvvgraph.detector.matching.temporal import temporal_filter
from fvvgraph.detector.matching.thinning import thin_match_set
from fvvgraph.detector.presets import Preset, get_preset, resolve_window
from fvvgraph.errors import InputError
from fvvgraph.io.matchfile import (
    MATCH_COLUMNS,
    BestMatch,
    MatchedClip,
    MatchSet,
    PairSummary,
    matches_table,
    read_matches,
    write_matches,
)

__all__ = [
    "THRESHOLD_SYNTAX",
    "BestMatch",
    "MatchSet",
    "MatchedClip",
    "PairSummary",
    "Threshold",
    "add_pair_columns",
    "assemble_match_set",
    "candidate_mask",
    "clip_pairs",
    "filtered_matrices",
    "find_match_points",
    "local_minima_mask",
    "match_points_from_matrices",
    "matches_table",
    "n_frame_pairs",
    "read_matches",
    "take_offset",
    "write_matches",
]

#: How a threshold is written (shown by ``fvvgraph detect --help``).
THRESHOLD_SYNTAX = (
    "'1.2' = metres summed over joints; '45mm' = mean millimetres per joint; "
    "'q0.05' or '5%' = that quantile of the candidate filtered scores of all pairs compared"
)
_NUMBER = r"[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?"


@dataclass(frozen=True)
class Threshold:
    """A match threshold as written by the user, resolved to metres summed over joints.

    Parameters
    ----------
    spec : str
        ``"1.2"`` (metres summed over the J joints), ``"45mm"`` (mean millimetres per joint,
        i.e. ``45 * J / 1000`` metres) or ``"q0.05"`` / ``"5%"`` (a quantile of the candidate
        filtered scores of every pair compared, numpy's linear interpolation).
    kind : {'metres', 'mm', 'quantile'}
    value : float
        Metres, millimetres per joint, or the quantile in [0, 1].
    """

    spec: str
    kind: str
    value: float

    @classmethod
    def parse(cls, spec: str | float | Threshold) -> Threshold:
        """Parse a spec; a malformed one raises :class:`InputError` showing the syntax."""
        if isinstance(spec, Threshold):
            return spec
        text = str(spec).strip().lower()
        patterns = (
            ("metres", rf"({_NUMBER})(?:m)?", 1.0),
            ("mm", rf"({_NUMBER})\s*mm", 1.0),
            ("quantile", rf"q({_NUMBER})", 1.0),
            ("quantile", rf"({_NUMBER})\s*%", 0.01),
        )
        for kind, pattern, scale in patterns:
            m = re.fullmatch(pattern, text)
            if m:
                value = float(m.group(1)) * scale
                if kind == "quantile" and not 0.0 <= value <= 1.0:
                    raise InputError(f"threshold {spec!r}: a quantile must be in [0, 1]")
                if kind != "quantile" and value <= 0:
                    raise InputError(f"threshold {spec!r}: must be positive")
                return cls(str(spec).strip(), kind, value)
        raise InputError(f"threshold: expected {THRESHOLD_SYNTAX}, got {spec!r}")

    def metres(self, n_joints: int, candidates: Sequence[np.ndarray] = ()) -> float:
        """The threshold in metres summed over ``n_joints`` joints.

        ``candidates`` (finite candidate scores, metres) are needed for a quantile; with none,
        a quantile resolves to NaN (nothing matches).
        """
        if self.kind == "metres":
            return self.value
        if self.kind == "mm":
            return self.value * n_joints / 1000.0
        values = np.concatenate([np.ravel(c) for c in candidates]) if candidates else np.empty(0)
        return float(np.quantile(values, self.value)) if values.size else float("nan")


def clip_pairs(n_clips: int) -> list[tuple[int, int]]:
    """Every unordered pair ``(a, b)``, ``a <= b``, in the order they are compared."""
    return [(a, b) for a in range(n_clips) for b in range(a, n_clips)]


def n_frame_pairs(clips: Sequence[Clip]) -> int:
    """Frame pairs scored by :func:`find_match_points` (the ``progress`` total)."""
    return sum(clips[a].n_frames * clips[b].n_frames for a, b in clip_pairs(len(clips)))


def take_offset(a: Clip, b: Clip) -> int | None:
    """``b.take_start - a.take_start`` for two different clips cut from one take, else None.

    Frame ``j`` of ``b`` is frame ``j + offset`` of ``a``'s timeline.
    """
    if a is b or not a.take or a.take != b.take:
        return None
    return b.take_start - a.take_start


def candidate_mask(scores: np.ndarray, same_clip: bool, self_exclusion: int,
                   offset: int | None = None) -> np.ndarray:
    """``(Fa, Fb) bool``: finite cells that may be match points.

    For a clip with itself (``same_clip``) only ``j - i > self_exclusion``; for two clips of one
    take (``offset`` from :func:`take_offset`) not ``|i - (j + offset)| <= self_exclusion``.
    """
    mask = ~np.isnan(scores)
    if same_clip:
        mask &= np.triu(np.ones(scores.shape, dtype=bool), self_exclusion + 1)
    elif offset is not None:
        # the band is a diagonal strip: cheap to cut out of the (rarely touched) overlap only
        rows = np.arange(scores.shape[0])[:, None]
        cols = np.arange(scores.shape[1])[None, :] + offset
        mask &= np.abs(rows - cols) > self_exclusion
    return mask


def local_minima_mask(scores: np.ndarray) -> np.ndarray:
    """``(Fa, Fb) bool``: cells no finite 8-neighbour is lower than (NaN cells are False)."""
    filled = np.where(np.isnan(scores), np.inf, scores)
    padded = np.pad(filled, 1, constant_values=np.inf)
    rows, cols = scores.shape
    keep = ~np.isnan(scores)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                keep &= filled <= padded[1 + di: rows + 1 + di, 1 + dj: cols + 1 + dj]
    return keep


def _check_clips(clips: Sequence[Clip]) -> list[Clip]:
    clips = list(clips)
    if not clips:
        raise InputError("find_match_points: no clips given")
    for k, c in enumerate(clips):
        if not isinstance(c, Clip):
            raise InputError(f"find_match_points: clips[{k}] is a {type(c).__name__}, not a Clip")
    names = [c.name for c in clips]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise InputError(f"clip names must be unique; repeated: {dupes}")
    return clips


def filtered_matrices(
    clips: Sequence[Clip],
    preset: str | Preset = "paper",
    *,
    window: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> Iterator[tuple[int, int, np.ndarray]]:
    """The direct reference path: ``(a, b, S_w)`` for every pair of :func:`clip_pairs`.

    ``S_w`` is the ``(Fa, Fb)`` filtered score matrix, metres summed over joints. ``window``
    overrides the preset's. ``progress`` is called with frame pairs scored.
    """
    clips = _check_clips(clips)
    p = get_preset(preset)
    t = resolve_window(p, window)
    for a, b in clip_pairs(len(clips)):
        static = frame_distances(clips[a], clips[b] if a != b else clips[a], p, progress=progress)
        yield a, b, temporal_filter(static, t)


def find_match_points(
    clips: Sequence[Clip],
    preset: str | Preset = "paper",
    *,
    window: int | None = None,
    threshold: str | float | Threshold | None = None,
    progress: Callable[[int], None] | None = None,
) -> MatchSet:
    """Compare every pair of clips (each with itself too) and collect their match points.

    Parameters
    ----------
    clips : sequence of Clip
        Unique names, one joint layout.
    preset : str or Preset
        ``"paper"`` or ``"default"`` (see :mod:`fvvgraph.detector.presets`).
    window : int, optional
        Temporal window t, overriding the preset's.
    threshold : str, float or Threshold, optional
        Overrides the preset's threshold spec (:class:`Threshold`).
    progress : callable, optional
        Called with the number of frame pairs just scored (:func:`n_frame_pairs` in all).

    Returns
    -------
    MatchSet
        As defined in this module's docstring; its ``parameters`` record every setting used.
    """
    clips = _check_clips(clips)
    p = get_preset(preset)
    t = resolve_window(p, window)
    thr = Threshold.parse(p.threshold if threshold is None else threshold)
    matrices = list(filtered_matrices(clips, p, window=t, progress=progress))
    return match_points_from_matrices(clips, matrices, p, window=t, threshold=thr)


def match_points_from_matrices(
    clips: Sequence[Clip],
    matrices: Sequence[tuple[int, int, np.ndarray]],
    preset: str | Preset = "paper",
    *,
    window: int | None = None,
    threshold: str | float | Threshold | None = None,
) -> MatchSet:
    """Steps 2-5 of the definition on already filtered matrices.

    ``matrices`` is the output of :func:`filtered_matrices` for the same ``clips``, ``preset``
    and ``window`` (recorded in the parameters as given); :func:`find_match_points` is
    ``filtered_matrices`` followed by this. Their values decide where they are clear; every
    closer decision is settled with canonical scores (:mod:`fvvgraph.detector.matching.decision`).
    """
    clips = _check_clips(clips)
    p = get_preset(preset)
    t = resolve_window(p, window)
    thr = Threshold.parse(p.threshold if threshold is None else threshold)
    expected = clip_pairs(len(clips))
    if [(a, b) for a, b, _ in matrices] != expected:
        raise InputError(f"match points: expected matrices for the pairs {expected}")
    n_joints = clips[0].n_joints
    frames = [_PairFrames.of(c, p) for c in clips]
    exact = [frames[a].scorer(frames[b], p, t) for a, b, _ in matrices]
    tols = [frames[a].tolerance(frames[b]) for a, b, _ in matrices]
    masks = [candidate_mask(m, a == b, p.self_exclusion, take_offset(clips[a], clips[b]))
             for a, b, m in matrices]
    if thr.kind == "quantile":
        cut = _quantile(thr.value, [m[k] for (_, _, m), k in zip(matrices, masks, strict=True)],
                        [np.flatnonzero(k) for k in masks], exact, max(tols, default=0.0))
    else:
        cut = thr.metres(n_joints)
    columns: dict[str, list[np.ndarray]] = {k: [] for k in MATCH_COLUMNS}
    pairs = []
    for k, (a, b, scores) in enumerate(matrices):
        cand, tol, pair_exact = masks[k], tols[k], exact[k]
        fb = scores.shape[1]
        flat = np.flatnonzero(cand)
        values = scores.ravel()[flat]
        best = None
        found = settle_best(flat, values, tol, pair_exact)
        if found is not None:
            score = float(np.round(found[1], SCORE_DECIMALS))
            best = BestMatch(found[0] // fb, found[0] % fb, score,
                             float(per_joint_mm(score, n_joints)))
        possible = values <= cut + tol
        cells, values = flat[possible], values[possible]
        ties = np.zeros(cells.size, dtype=np.uint8)
        if p.local_minima:
            not_min, ties = minimum_tests(values, _neighbours(scores, cells), tol)
            cells, values, ties = cells[~not_min], values[~not_min], ties[~not_min]
        cells, values, settled = settle_matches(scores.shape, cells, values, ties, cut, tol,
                                                p.local_minima, pair_exact)
        if p.local_minima:
            edge_ok = border_minima(frames[a].canonical(frames[b], p), cells, t)
            cells, values, settled = cells[edge_ok], values[edge_ok], settled[edge_ok]
        written = round_scores(values, tol, settled, _at(pair_exact, cells))
        ii, jj = cells // fb, cells % fb
        yaw, offset = canonical_transforms(clips[a].positions, clips[b].positions, ii, jj,
                                           floor=p.alignment == "floor")
        add_pair_columns(columns, a, b, ii, jj, written, yaw, offset)
        pairs.append(PairSummary(a, b, int(ii.size), best))
    return assemble_match_set(clips, p, t, thr, cut, pairs, columns)


@dataclass(frozen=True, eq=False)
class _PairFrames:
    """One clip's canonical coordinates (:func:`prepare_frames`) and error scale."""

    coords: np.ndarray
    valid: np.ndarray
    extent: float
    complete: bool

    @classmethod
    def of(cls, clip: Clip, p: Preset) -> _PairFrames:
        coords, valid = prepare_frames(clip.positions, p.alignment)
        return cls(coords, valid, frame_extent(coords), bool(valid.all()))

    def canonical(self, other: _PairFrames, p: Preset) -> CanonicalScorer:
        return CanonicalScorer(self.coords, self.valid, other.coords, other.valid,
                               floor=p.alignment == "floor",
                               rescale=p.missing_joints == "rescale")

    def scorer(self, other: _PairFrames, p: Preset,
               window: int) -> Callable[[np.ndarray], np.ndarray]:
        """Canonical filtered scores of flat cells of this clip (rows) against ``other``."""
        canonical = self.canonical(other, p)
        fb = other.coords.shape[2]
        return lambda cells: canonical.filtered(cells // fb, cells % fb, window)

    def tolerance(self, other: _PairFrames) -> float:
        return score_tolerance(self.extent, other.extent, self.coords.shape[1],
                               not (self.complete and other.complete))


def _at(exact: Callable[[np.ndarray], np.ndarray],
        cells: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """``exact`` of ``cells[idx]`` for indices ``idx``."""
    return lambda idx: exact(cells[idx])


def _neighbours(scores: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """``(n, 8)`` filtered scores of each flat cell's neighbours (:data:`NEIGHBOURS` order;
    inf outside the matrix or where NaN)."""
    cols = scores.shape[1]
    padded = np.pad(np.where(np.isnan(scores), np.inf, scores), 1, constant_values=np.inf)
    ii, jj = cells // cols + 1, cells % cols + 1
    return np.stack([padded[ii + di, jj + dj] for di, dj in NEIGHBOURS], axis=1)


def _quantile(q: float, values: Sequence[np.ndarray], cells: Sequence[np.ndarray],
              exact: Sequence[Callable[[np.ndarray], np.ndarray]], tol: float) -> float:
    """numpy's ``"linear"`` quantile of the canonical values of every candidate of every pair,
    from the fast ``values`` (within ``tol``) and canonical look-ups of the near-ties."""
    band = np.concatenate([np.ravel(v) for v in values]) if values else np.empty(0)
    if not band.size:
        return float("nan")
    pair_of = np.concatenate([np.full(c.size, k, np.int64) for k, c in enumerate(cells)])
    cell_of = np.concatenate(cells)

    def canonical(idx: np.ndarray) -> np.ndarray:
        out = np.empty(idx.size)
        for pair in np.unique(pair_of[idx]).tolist():
            sel = pair_of[idx] == pair
            out[sel] = exact[pair](cell_of[idx][sel])
        return out

    def order_statistic(rank: int) -> float:
        # The band is every candidate, so every rank lies in it.
        value = band_order_statistic(rank, 0, band, tol, canonical)
        return float("nan") if value is None else value

    return quantile_from_order_statistics(band.size, q, order_statistic)


def add_pair_columns(columns: dict[str, list[np.ndarray]], a: int, b: int, ii: np.ndarray,
                     jj: np.ndarray, scores: np.ndarray, yaw: np.ndarray,
                     offset: np.ndarray) -> None:
    """Append one pair's match points (rows ``ii``, columns ``jj``) to the column lists."""
    for key, values in (("a", np.full(ii.size, a)), ("i", ii), ("b", np.full(ii.size, b)),
                        ("j", jj), ("score", scores), ("yaw", yaw),
                        ("offset_x", offset[:, 0]), ("offset_z", offset[:, 2])):
        columns.setdefault(key, []).append(values)


def assemble_match_set(clips: Sequence[Clip], preset: Preset, window: int, threshold: Threshold,
                       cut: float, pairs: Sequence[PairSummary],
                       columns: dict[str, list[np.ndarray]]) -> MatchSet:
    """The :class:`MatchSet` of ``clips`` from per-pair summaries and match columns, with every
    parameter recorded (the direct path and the engine build theirs the same way)."""
    parameters = preset.to_dict()
    parameters.update(window=window, threshold={"spec": threshold.spec, "kind": threshold.kind,
                                                "value": threshold.value, "metres": cut})
    matches, pairs = thin_match_set({k: np.concatenate(v) for k, v in columns.items()}, pairs,
                                    preset.thinning)
    infos = tuple(
        MatchedClip(c.name, c.n_frames, c.fps, c.n_joints, c.layout.name, c.labels,
                 c.source or None, c.take, c.take_start, c.file_units, c.units_note)
        for c in clips
    )
    return MatchSet(infos, parameters, tuple(pairs), matches)
