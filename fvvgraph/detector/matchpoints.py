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
   the trivial band count, NaN neighbours do not).
5. Ordered by ``(a, b, i, j)``. Each carries the yaw-only transform (:func:`yaw_align` of those
   two frames alone, the preset's translation model) carrying ``b[j]`` onto ``a[i]``.

A pair's **best** cell is its lowest candidate (first in ``(i, j)`` order on ties), whatever the
threshold — the paper's Table 2.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.detector.align import yaw_align_frames
from fvvgraph.detector.distance import frame_distances, per_joint_mm
from fvvgraph.detector.matchfile import (
    BestMatch,
    ClipInfo,
    MatchSet,
    PairSummary,
    matches_table,
    read_matches,
    write_matches,
)
from fvvgraph.detector.presets import Preset, get_preset
from fvvgraph.detector.temporal import temporal_filter
from fvvgraph.detector.thinning import thin_match_set
from fvvgraph.errors import InputError

__all__ = [
    "THRESHOLD_SYNTAX",
    "BestMatch",
    "ClipInfo",
    "MatchSet",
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
    t = _window(p, window)
    for a, b in clip_pairs(len(clips)):
        static = frame_distances(clips[a], clips[b] if a != b else clips[a], p, progress=progress)
        yield a, b, temporal_filter(static, t)


def _window(p: Preset, window: int | None) -> int:
    t = p.window if window is None else window
    if isinstance(t, bool) or int(t) != t or t < 0:
        raise InputError(f"window: expected an integer >= 0 (frames), got {window!r}")
    return int(t)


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
    t = _window(p, window)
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
    ``filtered_matrices`` followed by this.
    """
    clips = _check_clips(clips)
    p = get_preset(preset)
    t = _window(p, window)
    thr = Threshold.parse(p.threshold if threshold is None else threshold)
    expected = clip_pairs(len(clips))
    if [(a, b) for a, b, _ in matrices] != expected:
        raise InputError(f"match points: expected matrices for the pairs {expected}")
    n_joints = clips[0].n_joints
    masks = [candidate_mask(m, a == b, p.self_exclusion, take_offset(clips[a], clips[b]))
             for a, b, m in matrices]
    cut = thr.metres(n_joints, [m[k] for (_, _, m), k in zip(matrices, masks, strict=True)])
    columns: dict[str, list[np.ndarray]] = {k: [] for k in
                                            ("a", "i", "b", "j", "score", "yaw", "offset_x",
                                             "offset_z")}
    pairs = []
    for (a, b, scores), cand in zip(matrices, masks, strict=True):
        best = None
        if cand.any():
            flat = int(np.argmin(np.where(cand, scores, np.inf)))
            bi, bj = divmod(flat, scores.shape[1])
            best = BestMatch(bi, bj, float(scores[bi, bj]),
                             float(per_joint_mm(scores[bi, bj], n_joints)))
        hit = cand & (scores <= cut)
        if p.local_minima:
            hit &= local_minima_mask(scores)
        ii, jj = np.nonzero(hit)  # row-major: ordered by (i, j)
        yaw, offset = yaw_align_frames(clips[a].positions, clips[b].positions, ii, jj,
                                       translation=p.alignment)
        add_pair_columns(columns, a, b, ii, jj, scores[ii, jj], yaw, offset)
        pairs.append(PairSummary(a, b, int(ii.size), best))
    return assemble_match_set(clips, p, t, thr, cut, pairs, columns)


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
        ClipInfo(c.name, c.n_frames, c.fps, c.n_joints, c.layout.name, c.labels,
                 c.source or None, c.take, c.take_start)
        for c in clips
    )
    return MatchSet(infos, parameters, tuple(pairs), matches)
