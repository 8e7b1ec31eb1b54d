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

The same bound per cell (``sum_j hypot(r_a - r_b, y_a - y_b)``, or its square-root-free
form ``max(|dr|, |dy|, (|dr| + |dy|) / sqrt 2)``) is what the single-precision screen uses
(:mod:`~fvvgraph.detector.matching.engine.screen`): on 1500 x 1500 frames of the two real
takes, at the default preset's 2.1355 m threshold, it rules out 82% of the filtered cells (the
summed distance is 1.42 times the bound, median), which leaves 25% of the static cells to score.
Per cell it costs a quarter of a score; per block, as here, almost nothing, which is why whole
tiles are tried first.

**Pivot bounds.** Most cells of a long library lie far above an absolute threshold of a few
centimetres per joint, yet the block bound rules out few blocks (every block of a walk holds
every phase of the gait). The per-cell bound is a metric: with ``u_i = (r_i, y_i)`` a frame's
cylindrical coordinates and ``h(dr, dy) = max(|dr|, |dy|, c (|dr| + |dy|))`` (``c`` just
below ``1/sqrt 2``; a maximum of seminorms is a norm, and ``h <= hypot``),
``d(u, v) = sum_j h(u_j - v_j)`` satisfies the triangle inequality, and so does its temporal
mean over the window, ``D(i, j) = mean_s d(u_{i+s}, v_{j+s})`` (a sum of metrics on the
stacked window), which lower-bounds every filtered score whose window lies inside the matrix.
So for any *pivot* frames ``p`` of clip a and ``q`` of clip b::

    S_w(i, j) >= D(i, j) >= D(p, q) - D_a(i, p) - D_b(j, q)

where ``D_a(i, p)`` is the same mean distance between two windows of clip a itself. The
engine takes pivots every :data:`PIVOT` frames, computes ``D`` on the grid of pivot pairs only
(a 64th of the cells) and each frame's distances to the pivots just below and above it once per
clip (:func:`pivot_features`), and bounds every cell by the best of its four surrounding pivot
pairs at three operations a cell. On 2000 frames of the real takes at the default preset's
40 mm per joint this rules out 73 to 94% of the cells (the per-cell bound 82 to 99.9%); whole
tiles it rules out are never given the per-cell bound, and the others only where their windows
need it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from fvvgraph.detector.matching.engine.features import FrameFeatures
from fvvgraph.errors import InputError

__all__ = ["PIVOT", "PIVOT_SLOPE", "PivotFeatures", "block_lower_bound", "pivot_features",
           "pivot_lower_bound"]

# Rounding of the bound itself (a few operations per joint) stays far below this margin.
_SAFETY = 1.0 - 1e-12
#: Frames between pivots (see the module docstring): the pivot grid costs ``1 / PIVOT**2`` of
#: a per-cell bound.
PIVOT = 8
#: ``c`` of the per-joint norm ``h``: the largest float32 below ``1/sqrt 2`` (so ``h <= hypot``
#: in both precisions).
PIVOT_SLOPE = float(np.nextafter(np.float32(np.sqrt(0.5)), np.float32(0)))


class PivotFeatures(NamedTuple):
    """A clip's pivots for temporal window ``t`` (see the module docstring).

    Attributes
    ----------
    grid : (2, 2t + 1, J, P) float32, metres
        ``r`` and ``y`` of every joint in each window tap of pivot frames ``0, PIVOT, ...``
        (``P = (F - 1) // PIVOT + 2``, so that every frame has a pivot above it).
    usable : (P,) bool
        Pivots whose window lies inside the clip.
    radii : (2, F) float32, metres
        ``D(i, p)`` to the pivot at or below frame ``i`` and to the next one, rounded up; inf
        where either window leaves the clip (no bound is taken from it).
    """

    grid: np.ndarray
    usable: np.ndarray
    radii: np.ndarray


def _norm(dr: np.ndarray, dy: np.ndarray) -> np.ndarray:
    dr, dy = np.abs(dr), np.abs(dy)
    return np.maximum(np.maximum(dr, dy), (dr + dy) * PIVOT_SLOPE)


def pivot_features(f: FrameFeatures, window: int,
                   radii: np.ndarray | None = None) -> PivotFeatures:
    """A clip's pivots for temporal window ``window`` (see :class:`PivotFeatures`).

    Cached on ``f`` per window; linear in the frames (``2 (2t + 1) J`` norms a frame, half a
    second for an hour of frames). ``radii`` gives :attr:`PivotFeatures.radii` as stored
    before (the on-set library keeps them with each take's features), instead of computing
    them.
    """
    key = ("pivots", int(window))
    if key not in f.derived:
        f.derived[key] = _pivot_features(f, int(window), radii)
    return f.derived[key]


def _pivot_features(f: FrameFeatures, t: int, stored: np.ndarray | None) -> PivotFeatures:
    n = f.n_frames
    r, y = f.radius, f.height
    n_piv = (n - 1) // PIVOT + 2
    frames = np.arange(n_piv) * PIVOT
    usable = (frames >= t) & (frames < n - t)
    taps = np.arange(-t, t + 1)
    at = np.clip(frames[None, :] + taps[:, None], 0, n - 1)  # (taps, P)
    grid = np.stack([r[:, at].transpose(1, 0, 2), y[:, at].transpose(1, 0, 2)])
    if stored is not None:
        radii32 = np.asarray(stored, dtype=np.float32)
        if radii32.shape != (2, n):
            raise InputError(f"pivot radii: expected shape (2, {n}), got {radii32.shape}")
    else:
        radii = _pivot_radii(r, y, t)
        # Rounded up (the radii are subtracted): far more than the sums' rounding.
        radii = np.where(np.isfinite(radii), radii * (1 + 2.0**-20) + 1e-12, np.inf)
        radii32 = radii.astype(np.float32)
        radii32 = np.where(radii32 < radii, np.nextafter(radii32, np.float32(np.inf)),
                           radii32)
    out = PivotFeatures(np.ascontiguousarray(grid, dtype=np.float32), usable,
                        np.ascontiguousarray(radii32, dtype=np.float32))
    for arr in out:
        arr.flags.writeable = False
    return out


def _pivot_radii(r: np.ndarray, y: np.ndarray, t: int) -> np.ndarray:
    """``(2, F)``: each frame's ``D`` to the pivot at or below it and to the next one (the
    caller rounds up); inf where either window leaves the clip. Strided views of
    the padded clip, one block of :data:`PIVOT` frames per pivot, a few thousand frames at a
    time (so that the temporaries stay in cache)."""
    n_joints, n = r.shape
    blocks = -(-n // PIVOT)
    span = blocks * PIVOT
    # Frame f at padded column f + t; the padding never reaches a finite radius.
    padded = np.zeros((2, n_joints, span + PIVOT + 2 * t))
    padded[0, :, t:t + n], padded[1, :, t:t + n] = r, y
    total = np.zeros((2, blocks, PIVOT))
    step = 256  # blocks at a time
    for b0 in range(0, blocks, step):
        nb = min(step, blocks - b0)
        for s in range(-t, t + 1):
            lo = t + s + b0 * PIVOT  # frame m * PIVOT + q + s at t + s + m * PIVOT + q
            frames = padded[:, :, lo:lo + nb * PIVOT].reshape(2, n_joints, nb, PIVOT)
            for side in (0, 1):
                start = lo + side * PIVOT
                pivot = padded[:, :, start:start + nb * PIVOT:PIVOT][:, :, :, None]
                total[side, b0:b0 + nb] += _norm(frames[0] - pivot[0],
                                                 frames[1] - pivot[1]).sum(axis=0)
    mean = total.reshape(2, span)[:, :n].astype(np.float64) / (2 * t + 1)
    i = np.arange(n)
    radii = np.full((2, n), np.inf)
    for side in (0, 1):
        p = (i // PIVOT + side) * PIVOT
        ok = (i >= t) & (i < n - t) & (p >= t) & (p < n - t)
        radii[side, ok] = mean[side, ok]
    return radii


def pivot_lower_bound(fa: FrameFeatures, fb: FrameFeatures, window: int) -> np.ndarray:
    """``(Fa, Fb)`` the pivot bound of every cell in numpy (-inf where none is taken).

    The reference of the compiled kernel ``pivot_bound`` (for tests, on small clips): the best
    of the four pivot pairs around each cell, with the grid's ``D`` made smaller by ``2**-16``
    of itself as the float32 kernel does (a margin for its sums).
    """
    pa, pb = pivot_features(fa, window), pivot_features(fb, window)
    ga, gb = pa.grid.astype(np.float64), pb.grid.astype(np.float64)
    d = _norm(ga[0][:, :, :, None] - gb[0][:, :, None, :],
              ga[1][:, :, :, None] - gb[1][:, :, None, :]).sum(axis=(0, 1))
    d = d / (2 * window + 1) * (1 - 2.0**-16)
    d[~pa.usable] = -np.inf
    d[:, ~pb.usable] = -np.inf
    ia, ib = np.arange(fa.n_frames) // PIVOT, np.arange(fb.n_frames) // PIVOT
    best = np.full((fa.n_frames, fb.n_frames), -np.inf)
    ra, rb = pa.radii.astype(np.float64), pb.radii.astype(np.float64)
    for sa in (0, 1):
        for sb in (0, 1):
            best = np.maximum(best, d[np.ix_(ia + sa, ib + sb)] - ra[sa][:, None]
                              - rb[sb][None, :])
    return best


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
