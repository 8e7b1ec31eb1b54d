"""Screening a complete tile in single precision, then refining what it reports in double.

Almost every cell of a tile only needs to be known to be *above* the threshold band and not the
pair's best; few need a precise score. So a tile whose frames all have every joint is scored in
three steps:

0. **Bound** (float32, no square root): first the pivot bound of :mod:`~.bounds` (from a
   grid of pivot pairs: one operation for a block of :data:`SCREEN_CHUNK` columns of a row,
   then a few a cell), then, in the blocks it leaves open, the window bound (the
   yaw-invariant per-cell bound of the frames' window means). A filtered cell whose bound
   exceeds ``max(high, skip_above)`` by the margin cannot matter and is marked ``PRUNED``, as
   is every cell that is neither a candidate nor a candidate's neighbour (a clip's trivial
   matches with itself: frames a few apart, nearly all below any threshold, which the bounds
   cannot rule out); a tile with nothing left is done, and otherwise only the static cells
   that the others' windows need are scored, and later steps (window, screen) visit only the
   blocks that hold a cell left. The bounds' rounding (float32 window means and sums of
   ``J`` terms) is within the screen's error budget below, and the cutoff carries twice its
   margin.
1. **Screen** (float32, the C kernels ``block32``, ``window32``, ``screen``): the yaw moments
   ``A, B`` are summed in double precision from the double coordinates (their rounding sets the
   yaw, and single-precision sums would err by ``~50 u g / r`` radians, 30 times the rest of the
   error budget), then each joint distance and their sum are computed in float32, whose SIMD
   lanes are twice as many and whose square roots are twice as fast. The
   temporal window and the tile's tests run on those values with the margin ``screen_tol``
   (:func:`screen_tolerance`).
2. **Refine** (float64): every match candidate and best candidate the screen could not rule out, and
   the neighbours a local-minimum test found within the margin, is rescored with the double formula
   of :mod:`fvvgraph.detector.matching.engine.kernel` (``taps64``: each static cell once), and
   the tile's tests are made again on those values with the double tolerance ``job.tol``: the tile
   reports the matches and best cells the double kernel would have reported. The threshold band (a
   quantile's candidates, up to millions of cells) is reported with its screened values: the
   quantile is settled by order statistics that rescore exactly the cells within the screen's margin
   of them (:func:`~.decide.resolve_quantile`).

Error budget of the screen (``u = 2**-24``, ``J`` joints, ``|p|`` a joint's distance from its
frame's centroid): rounding the coordinates to float32 and the yaw's cosine and sine (from
``A, B`` rounded to float32: an angle error of at most ``u``, then about ``4 u`` more for the
normalisation) moves each joint distance by at most ``19 u (|p_a| + |p_b|)``; summing ``J``
distances in float32 adds ``J u`` of the sum, and the window's mean ``6 u`` more. Every score is
at most the sum of its frames' extents, so ``(25 + J) u (extent_a + extent_b)`` bounds the
error; :func:`screen_tolerance` takes four times that.
"""

from __future__ import annotations

from fvvgraph.detector.matching.engine.screen_layout import PRUNED, SCREEN_CHUNK

__all__ = ["PRUNED", "SCREEN_CHUNK", "screen_tolerance"]

_U = 2.0**-24
_SAFETY = 4.0


def screen_tolerance(extent_a: float, extent_b: float, n_joints: int) -> float:
    """Largest difference (metres) between a screened score (static or filtered) and the
    direct path's, for complete frames of extents ``extent_a``, ``extent_b``."""
    return _SAFETY * (25 + n_joints) * _U * (extent_a + extent_b) + 1e-30
