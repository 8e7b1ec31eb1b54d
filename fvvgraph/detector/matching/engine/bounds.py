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

The same bound per cell (``sum_j hypot(r_a - r_b, y_a - y_b)``, or its square-root-free form
``max(|dr|, |dy|, (|dr| + |dy|) / sqrt 2)``) is what the single-precision screen uses
(:mod:`fvvgraph.detector.matching.engine.screen`): on 1500 x 1500 frames of the two real takes, at
the default preset's 2.1355 m threshold, it rules out 82% of the filtered cells (the summed distance
is 1.42 times the bound, median), which leaves 25% of the static cells to score. Per cell it costs a
quarter of a score; per block, as here, almost nothing, which is why whole tiles are tried first.
"""

from __future__ import annotations

import numpy as np

from fvvgraph.detector.matching.engine.features import FrameFeatures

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
