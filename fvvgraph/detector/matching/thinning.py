"""Thinning: one transition per dip of the distance field.

Local minima of a filtered score matrix are not one per dip: a valley running along the diagonal
(two clips moving alike for a while) holds several minima a frame or two apart, each of which
would become its own cut of both clips. Kovar, Gleicher & Pighin (2002) keep one transition per
dip; this module does so with a minimum spacing, per clip pair, of about one blend length:

* the match points of each clip pair ``(a, b)`` are visited cheapest first (ties broken by
  ``(a, b, i, j)``, so the order never depends on anything but the scores as compared numbers);
* a match point is kept unless an already kept one of the same pair lies closer than
  ``spacing`` frames in *both* clips (``|i - i'| < spacing`` and ``|j - j'| < spacing``);
* for a clip with itself, ``(i, j)`` and ``(j, i)`` are the same pair of frames and count as
  close.

Two dips closer than the spacing in one clip but far apart in the other (a pose that returns
in the other clip) are both kept: they are different transitions.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from fvvgraph.errors import InputError

__all__ = ["thin_match_points", "thin_match_set", "thinning_keep"]


def thinning_keep(a: np.ndarray, i: np.ndarray, b: np.ndarray, j: np.ndarray,
                  score: np.ndarray, spacing: int) -> np.ndarray:
    """Which match points survive thinning (see the module docstring).

    Parameters
    ----------
    a, b : (M,) int
        Clip indices of each match point.
    i, j : (M,) int, frames
        Frames of clip ``a`` and clip ``b``.
    score : (M,) float, metres summed over joints
        Lower is better; only compared, never summed.
    spacing : int, frames
        Minimum spacing between kept match points of one clip pair; 0 or 1 keeps everything.

    Returns
    -------
    (M,) bool
        True for the match points kept.
    """
    if int(spacing) != spacing or spacing < 0:
        raise InputError(f"thinning: 'spacing' must be a whole number of frames >= 0, "
                         f"got {spacing!r}")
    a, i, b, j = (np.asarray(x, dtype=np.int64) for x in (a, i, b, j))
    score = np.asarray(score, dtype=np.float64)
    m = a.shape[0]
    keep = np.zeros(m, dtype=bool)
    if m == 0 or spacing <= 1:
        keep[:] = True
        return keep
    # Cheapest first within each pair; lexsort's last key is the primary one.
    order = np.lexsort((j, i, b, a, score))
    # Kept points by pair and by square bucket of ``spacing`` frames: a point closer than the
    # spacing in both frames lies in one of the 3 x 3 buckets around it (its mirror, for a clip
    # with itself, around the mirrored bucket), so each test looks at a few points, not all.
    buckets: dict[tuple[int, int, int, int], list[tuple[int, int]]] = {}

    def near(pair: tuple[int, int], p: int, q: int) -> bool:
        bp, bq = p // spacing, q // spacing
        for dp in (-1, 0, 1):
            for dq in (-1, 0, 1):
                for x, y in buckets.get((*pair, bp + dp, bq + dq), ()):
                    if abs(p - x) < spacing and abs(q - y) < spacing:
                        return True
        return False

    for k in order.tolist():
        ak, bk, ik, jk = int(a[k]), int(b[k]), int(i[k]), int(j[k])
        pair = (min(ak, bk), max(ak, bk))
        p, q = (ik, jk) if ak <= bk else (jk, ik)
        if near(pair, p, q) or (ak == bk and near(pair, q, p)):
            continue
        buckets.setdefault((*pair, p // spacing, q // spacing), []).append((p, q))
        keep[k] = True
    return keep


def thin_match_points(columns: Mapping[str, np.ndarray], spacing: int) -> dict[str, np.ndarray]:
    """The match columns (``a, i, b, j, score`` and any others of the same length) after
    :func:`thinning_keep`, in their original order."""
    keep = thinning_keep(columns["a"], columns["i"], columns["b"], columns["j"],
                         columns["score"], spacing)
    return {name: np.asarray(values)[keep] for name, values in columns.items()}


def thin_match_set(matches: Mapping[str, np.ndarray], pairs: Sequence[Any],
                   spacing: int) -> tuple[dict[str, np.ndarray], list[Any]]:
    """Thin a match set's columns and recount its pair summaries (``a``, ``b``, ``count``).

    ``spacing`` 0 or 1 returns both unchanged (as a dict and a list).
    """
    from dataclasses import replace

    if spacing <= 1:
        return dict(matches), list(pairs)
    matches = thin_match_points(matches, spacing)
    counts: dict[tuple[int, int], int] = {}
    for a, b in zip(np.asarray(matches["a"]).tolist(), np.asarray(matches["b"]).tolist(),
                    strict=True):
        counts[(a, b)] = counts.get((a, b), 0) + 1
    return matches, [replace(p, count=counts.get((p.a, p.b), 0)) for p in pairs]
