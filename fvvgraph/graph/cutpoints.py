"""Where clips are cut: no node shorter than a minimum length, the cheapest cuts first.

Every match point ``(a, i, b, j)`` cuts clip ``a`` at frame ``i + 1`` and clip ``b`` at
``j + 1``. Left alone, neighbouring match points split a clip into nodes of a frame or two — a
graph with as many nodes as frames, whose walks change clip twenty times a second. Here each clip
keeps its cut points at least ``min_frames`` apart (and as far from its own first and last frame,
which are cuts already):

1. Match points are visited cheapest first (ties by ``(a, b, i, j)``: only compared scores decide).
2. A match point whose two cuts each land on a kept cut, or at least ``min_frames`` from every
   kept cut of its clip, is kept.
3. Otherwise it is *merged* into the cheaper cut nearby, which stands for it: the match point
   is dropped. (Moving it onto the kept cut without measuring again is no good: on the real
   takes the two clips' roots drift apart by about 9 mm a frame, so a moved cut with the old
   transform jumps far more than either original.)

The result is a set of cuts per clip that no two are closer than ``min_frames``, so no node is
shorter — except a clip shorter than that, which stays one node.

With the clips at hand (:func:`merge_cuts_measured`, what :func:`fvvgraph.graph.build_graph`
uses), step 3 can do better than drop: the match point is moved so its cut lands on the kept cut
(one end, or both along the diagonal), its floor transform fitted again to the moved frames, and
it is kept if the moved cut, measured on the clips, still passes the cut check. Match points are
then visited by their measured jump rather than their score.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable

import numpy as np

__all__ = ["merge_cuts", "merge_cuts_measured"]


def _clear(cuts: list[int], c: int, min_frames: int) -> bool:
    """Whether cut ``c`` is on a kept cut or at least ``min_frames`` from all of them."""
    k = bisect.bisect_left(cuts, c)
    if k < len(cuts) and cuts[k] == c:
        return True
    if k < len(cuts) and cuts[k] - c < min_frames:
        return False
    return not (k > 0 and c - cuts[k - 1] < min_frames)


def merge_cuts(frames: np.ndarray, a: np.ndarray, i: np.ndarray, b: np.ndarray, j: np.ndarray,
               score: np.ndarray, min_frames: int | np.ndarray,
               ) -> np.ndarray:
    """Keep or drop match points so every clip's cuts are ``min_frames`` apart.

    Parameters
    ----------
    frames : (C,) int
        Frames of each clip.
    a, b : (M,) int
        Clip indices of each match point.
    i, j : (M,) int, frames
        Matched frames; the cuts are at ``i + 1`` and ``j + 1``.
    score : (M,) float
        Lower is better (only compared).
    min_frames : int or (C,) int
        Minimum spacing of cuts in a clip (per clip, or one for all); 1 or less keeps every
        match point as it is.

    Returns
    -------
    keep : (M,) bool
        Match points kept.
    """
    a, i, b, j = (np.asarray(x, dtype=np.int64) for x in (a, i, b, j))
    m = a.shape[0]
    spacing = np.broadcast_to(np.asarray(min_frames, dtype=np.int64), np.shape(frames)).tolist()
    if m == 0 or max(spacing, default=0) <= 1:
        return np.ones(m, dtype=bool)
    keep = np.zeros(m, dtype=bool)
    cuts: list[list[int]] = [[0, int(f)] for f in np.asarray(frames).tolist()]
    order = np.lexsort((j, i, b, a, np.asarray(score, dtype=np.float64)))
    for k in order.tolist():
        ak, bk, ca, cb = int(a[k]), int(b[k]), int(i[k]) + 1, int(j[k]) + 1
        sa, sb = spacing[ak], spacing[bk]
        if ak == bk and abs(ca - cb) < sa:
            continue
        if _clear(cuts[ak], ca, sa) and _clear(cuts[bk], cb, sb):
            for clip, c in ((ak, ca), (bk, cb)):
                pos = bisect.bisect_left(cuts[clip], c)
                if pos == len(cuts[clip]) or cuts[clip][pos] != c:
                    cuts[clip].insert(pos, c)
            keep[k] = True
    return keep


# Decimals of millimetres to which merging compares jumps.
_JUMP_DECIMALS = 6
# Match points whose likely moves are measured at once (merge_cuts_measured's prefetch).
_WINDOW = 1024


def merge_cuts_measured(
    frames: np.ndarray, a: np.ndarray, i: np.ndarray, b: np.ndarray, j: np.ndarray,
    jump_mm: np.ndarray, min_frames: int | np.ndarray, limit_mm: float,
    remeasure: Callable[[int, int, int], tuple[float, float, float, float]],
    prefetch: Callable[[list[tuple[int, int, int]]], None] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[int, tuple[float, float, float]]]:
    """:func:`merge_cuts` with the clips at hand: a match point too close to a kept cut is
    moved onto it when the moved cut, measured again, still jumps at most ``limit_mm``.

    Match points are visited by their jump at the cut (lowest first, to a nanometre; ties by
    ``(a, b, i, j)``).
    One that does not fit as it is tries each way of landing its cuts on kept cuts closer than
    ``min_frames``, or just ``min_frames`` clear of them (one end moved, or both by the same
    shift along the diagonal); ``remeasure(k,
    i', j')`` gives the floor transform fitted to the moved frames and its jump, and the fitting
    way with the lowest jump at most ``limit_mm`` is kept. Only moves are measured here; the
    match points as they are were measured by the caller (``jump_mm``).

    Parameters
    ----------
    frames : (C,) int
    a, i, b, j : (M,) int
    jump_mm : (M,) float, millimetres per joint
        Each match point's jump at the cut as it is.
    min_frames : int or (C,) int
    limit_mm : float
        Moved cuts must jump at most this.
    remeasure : callable ``(k, i', j') -> (jump_mm, yaw, offset_x, offset_z)``
        A pure function of its arguments.
    prefetch : callable ``([(k, i', j'), ...]) -> None``, optional
        Told, before each run of :data:`_WINDOW` match points, the moves ``remeasure`` will
        probably be asked for (those the cuts kept so far allow), so that it can measure them
        all at once; what it is then asked is decided as without it.

    Returns
    -------
    keep : (M,) bool
    i, j : (M,) int
        Frames after moving (the input where not moved).
    moved : dict
        ``{k: (yaw, offset_x, offset_z)}``: the transforms of the moved match points.
    """
    a, i, b, j = (np.asarray(x, dtype=np.int64) for x in (a, i, b, j))
    m = a.shape[0]
    new_i, new_j = i.copy(), j.copy()
    moved: dict[int, tuple[float, float, float]] = {}
    spacing = np.broadcast_to(np.asarray(min_frames, dtype=np.int64), np.shape(frames)).tolist()
    keep = np.zeros(m, dtype=bool)
    cuts: list[list[int]] = [[0, int(f)] for f in np.asarray(frames).tolist()]
    jumps = np.asarray(jump_mm, dtype=np.float64)
    # Jumps within a nanometre per joint are equal (perfect cuts differ only by rounding):
    # then (a, b, i, j) orders them, and the smallest move wins.
    order = np.lexsort((j, i, b, a, np.where(np.isfinite(jumps),
                                             np.round(jumps, _JUMP_DECIMALS), np.inf)))

    def fits(ak: int, bk: int, ca: int, cb: int) -> bool:
        if not (1 <= ca <= int(frames[ak]) and 1 <= cb <= int(frames[bk])):
            return False
        if ak == bk and abs(ca - cb) < spacing[ak]:
            return False
        return _clear(cuts[ak], ca, spacing[ak]) and _clear(cuts[bk], cb, spacing[bk])

    def near(clip: int, c: int) -> list[int]:
        """Shifts putting ``c`` on a kept cut closer than the spacing, or just clear of it."""
        sp = spacing[clip]
        kept = cuts[clip]
        lo = bisect.bisect_left(kept, c - sp + 1)
        hi = bisect.bisect_right(kept, c + sp - 1)
        out = {x - c + off for x in kept[lo:hi] for off in (0, -sp, sp)}
        return sorted(d for d in out if 0 < abs(d) < 2 * sp)

    def ways(ak: int, bk: int, ca: int, cb: int) -> list[tuple[int, int]]:
        """Moves of a match point's cuts onto (or just clear of) kept cuts that fit, fewest
        frames first."""
        da = near(ak, ca)
        db = near(bk, cb)
        out = {(d, 0) for d in da} | {(0, d) for d in db} | {(d, d) for d in da + db}
        out |= {(x, y) for x in da for y in db}
        return [w for w in sorted(out, key=lambda w: (abs(w[0]) + abs(w[1]), w))
                if fits(ak, bk, ca + w[0], cb + w[1])]

    def ends(k: int) -> tuple[int, int, int, int]:
        return int(a[k]), int(b[k]), int(i[k]) + 1, int(j[k]) + 1

    visit = [k for k in order.tolist() if jumps[k] <= limit_mm]
    for w0 in range(0, len(visit), _WINDOW):
        run = visit[w0:w0 + _WINDOW]
        if prefetch is not None:
            # The moves onto the cuts kept so far: at most a few per end, since kept cuts are
            # min_frames apart (moves onto cuts the run itself keeps are measured when asked;
            # taking the run's candidate cuts too, unspaced, asks for the square of a cluster).
            asked = []
            for k in run:
                ak, bk, ca, cb = ends(k)
                if not fits(ak, bk, ca, cb) and max(spacing[ak], spacing[bk]) > 1:
                    asked += [(k, ca + x - 1, cb + y - 1) for x, y in ways(ak, bk, ca, cb)]
            prefetch(asked)
        for k in run:
            ak, bk, ca, cb = ends(k)
            chosen: tuple[int, int] | None = (0, 0) if fits(ak, bk, ca, cb) else None
            if chosen is None and max(spacing[ak], spacing[bk]) > 1:
                best: tuple[float, int, int] | None = None
                for x, y in ways(ak, bk, ca, cb):
                    jump, yaw, ox, oz = remeasure(k, ca + x - 1, cb + y - 1)
                    jump = round(jump, _JUMP_DECIMALS)
                    if jump <= limit_mm and (best is None or jump < best[0]):
                        best = (jump, x, y)
                        moved[k] = (yaw, ox, oz)
                if best is not None:
                    chosen = (best[1], best[2])
            if chosen is None:
                moved.pop(k, None)
                continue
            x, y = chosen
            for clip, c in ((ak, ca + x), (bk, cb + y)):
                pos = bisect.bisect_left(cuts[clip], c)
                if pos == len(cuts[clip]) or cuts[clip][pos] != c:
                    cuts[clip].insert(pos, c)
            keep[k] = True
            new_i[k], new_j[k] = ca + x - 1, cb + y - 1
    return keep, new_i, new_j, moved
