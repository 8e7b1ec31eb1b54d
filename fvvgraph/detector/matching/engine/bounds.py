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
form ``h(dr, dy) = max(|dr|, |dy|, c (|dr| + |dy|))``, ``c`` just below ``1/sqrt 2``, so that
``h <= hypot``) is what the single-precision screen starts from
(:mod:`~fvvgraph.detector.matching.engine.screen`), in two cheaper forms.

**Window bound.** ``h`` is a norm (a maximum of seminorms), so ``d(u, v) = sum_j h(u_j - v_j)``
is a metric on a frame's cylindrical coordinates ``u = (r_j, y_j)``, and it is convex: the
temporal filter's mean of the per-cell bounds along the window is at least the bound of the
window's *means*. With ``u-bar_i`` the mean of frame ``i``'s ``2t + 1`` window taps
(:func:`window_means`)::

    S_w(i, j) >= mean_s d(u_{i+s}, v_{j+s}) >= d(u-bar_i, v-bar_j) =: D(i, j)

wherever both windows lie inside their clips (at the clips' ends the filter averages fewer
taps; there the per-cell bound is averaged over the same taps instead). ``D`` costs one
per-cell bound a filtered cell, where the mean of the per-cell bounds costs one a static cell
and a window pass over them, and it is hardly weaker: on four blocks of 1500 x 1500 frames of
the real takes (each take against itself and the other) the mean of the bounds was 1.003 to
1.026 times ``D`` (medians), and at 40 mm per joint ``D`` let 1.2 to 2.1 times as many cells
through (0.08 to 3.9% of them).

**Pivot bounds.** Most cells of a long library lie far above an absolute threshold of a few
centimetres per joint, yet the block bound rules out few blocks (every block of a walk holds
every phase of the gait). ``D`` is a metric on the window means, so for any *pivot* frames
``p`` of clip a and ``q`` of clip b::

    S_w(i, j) >= D(i, j) >= D(p, q) - D_a(i, p) - D_b(j, q)

where ``D_a(i, p)`` is the same distance between two window means of clip a itself. The
engine takes pivots every :data:`PIVOT` frames, computes ``D`` on the grid of pivot pairs only
(a 16th of the cells, one per-cell bound each) and each frame's distances to the pivots just
below and above it once per clip (:func:`pivot_features`), and bounds every cell by the best
of its four surrounding pivot pairs at three operations a cell. Over a block of a row's
columns, the least of the best pivot pairs' values less the row frame's radii bounds every cell
of the block, so the screen first tests whole blocks at one operation each (on the real takes
at 40 mm per joint that test left 11.5% of them open, the cells' own 11.4%); it computes the
cells' pivot bound, then ``D`` itself, only in the blocks left open. On four blocks of 1200 x 1200
frames of the real takes at the default preset's 40 mm per joint the pivots rule out 89 to
99.5% of the cells and ``D`` itself 95 to 99.9%; pivots every 8 frames ruled out 82 to 97%,
and the same on the means of the per-cell bounds over the window (whose pivot grid costs
``2t + 1`` times as much) 82 to 96% (measured while designing the screen).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from fvvgraph.detector.matching.engine.features import FrameFeatures
from fvvgraph.errors import InputError

__all__ = ["PIVOT", "PIVOT_SLOPE", "PivotFeatures", "WindowMeans", "block_lower_bound",
           "pivot_features", "pivot_lower_bound", "window_lower_bound", "window_means"]

# Rounding of the bound itself (a few operations per joint) stays far below this margin.
_SAFETY = 1.0 - 1e-12
#: Frames between pivots (see the module docstring): the pivot grid costs ``1 / PIVOT**2`` of
#: a per-cell bound.
PIVOT = 4
#: ``c`` of the per-joint norm ``h``: the largest float32 below ``1/sqrt 2`` (so ``h <= hypot``
#: in both precisions).
PIVOT_SLOPE = float(np.nextafter(np.float32(np.sqrt(0.5)), np.float32(0)))


class PivotFeatures(NamedTuple):
    """A clip's pivots for temporal window ``t`` (see the module docstring).

    Attributes
    ----------
    grid : (2, J, P) float32, metres
        The window means (:class:`WindowMeans`) of ``r`` and ``y`` of every joint at pivot
        frames ``0, PIVOT, ...`` (``P = (F - 1) // PIVOT + 2``, so that every frame has a pivot
        above it; 0 at pivots past the clip's end).
    usable : (P,) bool
        Pivots whose window lies inside the clip.
    radii : (2, F) float32, metres
        ``D(i, p)`` to the pivot at or below frame ``i`` and to the next one, rounded up; inf
        where either window leaves the clip (no bound is taken from it).
    """

    grid: np.ndarray
    usable: np.ndarray
    radii: np.ndarray


class WindowMeans(NamedTuple):
    """A clip's cylindrical coordinates averaged over the temporal window (the module
    docstring's ``u-bar``).

    Attributes
    ----------
    means : (2, J, F) float32, metres
        ``r`` and ``y`` of every joint, each the mean of its frame's ``2t + 1`` window taps
        (summed tap by tap in double precision, then rounded); 0 where the window leaves the
        clip.
    weight : (F,) float32
        1 where the frame's window lies inside the clip, else 0 (no bound is taken there).
    by_frame : (F, 2, J) float32, metres
        ``means`` frame by frame (a frame's values side by side, as a tile's rows read them).
    """

    means: np.ndarray
    weight: np.ndarray
    by_frame: np.ndarray


def window_means(f: FrameFeatures, window: int,
                 means64: np.ndarray | None = None) -> WindowMeans:
    """A clip's :class:`WindowMeans` for temporal window ``window``, cached on ``f``; linear in
    the frames (``2 (2t + 1) J`` additions a frame). ``means64``: the double-precision means,
    if the caller has them (:func:`_window_means64`)."""
    key = ("window means", int(window))
    if key not in f.derived:
        f.derived[key] = _window_means(f, int(window), means64)
    return f.derived[key]


def _window_means64(f: FrameFeatures, t: int) -> np.ndarray:
    """``(2, J, F)`` the window means in double precision, 0 where a window leaves the clip."""
    n = f.n_frames
    inner = max(0, n - 2 * t)
    total = np.zeros((2, f.n_joints, inner))
    for s in range(2 * t + 1):  # tap by tap, elementwise: the same bits on every machine
        total[0] += f.radius[:, s:s + inner]
        total[1] += f.height[:, s:s + inner]
    means = np.zeros((2, f.n_joints, n))
    means[:, :, t:t + inner] = total / (2 * t + 1)
    return means


def _window_means(f: FrameFeatures, t: int, means64: np.ndarray | None) -> WindowMeans:
    weight = np.zeros(f.n_frames, np.float32)
    weight[t:f.n_frames - t] = 1.0
    means = (_window_means64(f, t) if means64 is None else means64).astype(np.float32)
    out = WindowMeans(means, weight, np.ascontiguousarray(means.transpose(2, 0, 1)))
    for arr in out:
        arr.flags.writeable = False
    return out


def window_lower_bound(fa: FrameFeatures, fb: FrameFeatures, window: int) -> np.ndarray:
    """``(Fa, Fb)`` the window bound of every cell in numpy (0 where none is taken): the
    reference of the compiled kernel ``window_bound`` (for tests, on small clips)."""
    ma, mb = window_means(fa, window), window_means(fb, window)
    a, b = ma.means.astype(np.float64), mb.means.astype(np.float64)
    d = _norm(a[0][:, :, None] - b[0][:, None, :], a[1][:, :, None] - b[1][:, None, :])
    return d.sum(axis=0) * ma.weight[:, None] * mb.weight[None, :]


def _norm(dr: np.ndarray, dy: np.ndarray) -> np.ndarray:
    dr, dy = np.abs(dr), np.abs(dy)
    return np.maximum(np.maximum(dr, dy), (dr + dy) * PIVOT_SLOPE)


def pivot_features(f: FrameFeatures, window: int,
                   radii: np.ndarray | None = None) -> PivotFeatures:
    """A clip's pivots for temporal window ``window`` (see :class:`PivotFeatures`).

    Cached on ``f`` per window; linear in the frames (``4 J`` norms a frame). ``radii`` gives
    :attr:`PivotFeatures.radii` as stored before (the on-set library keeps them with each
    take's features), instead of computing them.
    """
    key = ("pivots", int(window))
    if key not in f.derived:
        f.derived[key] = _pivot_features(f, int(window), radii)
    return f.derived[key]


def _pivot_features(f: FrameFeatures, t: int, stored: np.ndarray | None) -> PivotFeatures:
    n = f.n_frames
    means64 = None
    if stored is not None:
        radii32 = np.asarray(stored, dtype=np.float32)
        if radii32.shape != (2, n):
            raise InputError(f"pivot radii: expected shape (2, {n}), got {radii32.shape}")
    else:
        # The double means, made once here for the radii and the float32 means alike.
        means64 = _window_means64(f, t)
        radii = _pivot_radii(means64, t)
        # Rounded up (the radii are subtracted): far more than the sums' rounding.
        radii = np.where(np.isfinite(radii), radii * (1 + 2.0**-20) + 1e-12, np.inf)
        radii32 = radii.astype(np.float32)
        radii32 = np.where(radii32 < radii, np.nextafter(radii32, np.float32(np.inf)),
                           radii32)
    means = window_means(f, t, means64)
    n_piv = (n - 1) // PIVOT + 2
    frames = np.arange(n_piv) * PIVOT
    inside = frames < n
    grid = np.zeros((2, f.n_joints, n_piv), np.float32)
    grid[:, :, inside] = means.means[:, :, frames[inside]]
    usable = (frames >= t) & (frames < n - t)
    out = PivotFeatures(grid, usable, np.ascontiguousarray(radii32, dtype=np.float32))
    for arr in out:
        arr.flags.writeable = False
    return out


def _pivot_radii(means: np.ndarray, t: int) -> np.ndarray:
    """``(2, F)``: each frame's ``D`` to the pivot at or below it and to the next one, from the
    double window means (the caller rounds up); inf where either window leaves the clip."""
    n = means.shape[2]
    i = np.arange(n)
    radii = np.full((2, n), np.inf)
    for side in (0, 1):
        p = (i // PIVOT + side) * PIVOT
        ok = (i >= t) & (i < n - t) & (p >= t) & (p < n - t)
        at, piv = i[ok], p[ok]
        total = np.zeros(at.size)
        for k in range(means.shape[1]):  # joint by joint: the same bits on every machine
            total += _norm(means[0, k, at] - means[0, k, piv], means[1, k, at] - means[1, k, piv])
        radii[side, ok] = total
    return radii


def pivot_lower_bound(fa: FrameFeatures, fb: FrameFeatures, window: int) -> np.ndarray:
    """``(Fa, Fb)`` the pivot bound of every cell in numpy (-inf where none is taken).

    The reference of the compiled kernel ``pivot_bound`` (for tests, on small clips): the best
    of the four pivot pairs around each cell, with the grid's ``D`` made smaller by ``2**-16``
    of itself as the float32 kernel does (a margin for its sums).
    """
    pa, pb = pivot_features(fa, window), pivot_features(fb, window)
    ga, gb = pa.grid.astype(np.float64), pb.grid.astype(np.float64)
    d = _norm(ga[0][:, :, None] - gb[0][:, None, :], ga[1][:, :, None] - gb[1][:, None, :]).sum(
        axis=0)
    d = d * (1 - 2.0**-16)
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
    (ra_lo, ra_hi, ya_lo, ya_hi), (rb_lo, rb_hi, yb_lo, yb_hi) = (
        _ranges(fa, r0, r1), _ranges(fb, c0, c1))
    gap_r = np.maximum(0.0, np.maximum(rb_lo - ra_hi, ra_lo - rb_hi))
    gap_y = np.maximum(0.0, np.maximum(yb_lo - ya_hi, ya_lo - yb_hi))
    return float(np.hypot(gap_r, gap_y).sum()) * _SAFETY


def _ranges(f: FrameFeatures, start: int, stop: int) -> tuple[np.ndarray, ...]:
    """``(J,)`` each joint's least and greatest ``r`` and ``y`` over frames ``[start, stop)``,
    cached on ``f``: a pair's tiles share their row and column ranges."""
    key = ("ranges", start, stop)
    found = f.derived.get(key)
    if found is None:
        r, y = f.radius[:, start:stop], f.height[:, start:stop]
        found = f.derived[key] = (r.min(axis=1), r.max(axis=1), y.min(axis=1), y.max(axis=1))
    return found
