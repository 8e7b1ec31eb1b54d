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
   is dropped. (Moving it along its diagonal to land on the kept cut was tried and rejected: the
   floor transform was fitted at the matched frames, and on the real takes the two clips' roots
   drift apart by about 9 mm a frame, so a moved cut jumps far more than either original.)

The result is a set of cuts per clip that no two are closer than ``min_frames``, so no node is
shorter — except a clip shorter than that, which stays one node.
"""

from __future__ import annotations

import bisect

import numpy as np

__all__ = ["merge_cuts"]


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
