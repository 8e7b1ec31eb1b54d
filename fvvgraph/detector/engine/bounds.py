"""Exact lower bounds on the scores of a whole block of frame pairs, from per-frame features.

For complete frames (every joint present) the direct path scores ``sum_j |a_j - R b_j|`` with
both frames centred on their own centroids and ``R`` a rotation about the vertical axis through
that centroid. A rotation about that axis keeps each joint's distance from the axis ``r`` and
its height ``y``, so for *any* yaw::

    |a_j - R b_j| >= hypot(r_a - r_b, y_a - y_b)

and over a block of frames, with ``[lo, hi]`` the range of ``r`` (and ``y``) of joint ``j`` among
the block's row frames and among its column frames, the gap between the two ranges bounds every
pair of the block. The temporal filter averages static scores along a diagonal, and a mean is at
least the smallest term, so the bound of the static block that holds every window lower-bounds
every filtered cell. The bound costs ``O(J x frames)`` per block instead of ``O(J x pairs)``.

It is loose on footage whose poses all recur (a walk against a walk: every block holds every
phase of the gait) and tight where poses differ (standing against walking, arms up against
down). Why not the bound suggested in the issue, ``sqrt`` of the least summed squared distance
over yaw (from matrix products): on 2500 x 2500 frames of the real takes the summed distance of
22 joints was 3.8 times that root (median), and at the 5% quantile threshold it skipped no cell
at all, while costing a third of the exact kernel (measured while designing the engine).

Why not the same bound per cell (``sum_j hypot(r_a - r_b, y_a - y_b)`` for every pair, pruning
cells instead of tiles): on 2000 x 2000 frames of two turned copies of the real takes the
summed distance was 1.35 times that bound (median) and, at the library's 2.135 m threshold,
81% of static cells (82% of filtered cells with the square-root-free form
``max(|dr|, |dy|, (|dr| + |dy|) / sqrt 2)``) lay above it. But the bound, the filtered means
and the cells the kept windows need cost 1.8-2.0 ms per 262 x 262 block against 2.6-3.2 ms
for scoring the whole block, and a library build of 13,500 frames took 8.0-13.3 s with it
against 6.1-11.3 s without (same process, alternating, under load 2-3), so the engine scores
whole blocks (measured while revisiting the engine).
"""

from __future__ import annotations

import numpy as np

from fvvgraph.detector.engine.features import FrameFeatures

__all__ = ["block_lower_bound"]

# Rounding of the bound itself (a few operations per joint) stays far below this margin.
_SAFETY = 1.0 - 1e-12


def block_lower_bound(fa: FrameFeatures, r0: int, r1: int, fb: FrameFeatures, c0: int,
                      c1: int) -> float:
    """A lower bound (metres) of every static score of rows ``[r0, r1)`` x columns ``[c0, c1)``.

    Valid only when every frame of both ranges is complete (the caller checks
    :attr:`FrameFeatures.complete`); returns 0 for an empty range.
    """
    if r1 <= r0 or c1 <= c0:
        return 0.0
    ra, ya = fa.radius[:, r0:r1], fa.height[:, r0:r1]
    rb, yb = fb.radius[:, c0:c1], fb.height[:, c0:c1]
    gap_r = np.maximum(0.0, np.maximum(rb.min(axis=1) - ra.max(axis=1),
                                       ra.min(axis=1) - rb.max(axis=1)))
    gap_y = np.maximum(0.0, np.maximum(yb.min(axis=1) - ya.max(axis=1),
                                       ya.min(axis=1) - yb.max(axis=1)))
    return float(np.hypot(gap_r, gap_y).sum()) * _SAFETY
