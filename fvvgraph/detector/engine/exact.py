"""Scores of chosen cells exactly as the direct path computes them, bit for bit.

:func:`fvvgraph.detector.distance.frame_distances` scores square tiles on a fixed grid, and a
BLAS product's last bits depend on how it is called: a matrix with one row or column goes to
``gemv``, a clip's diagonal tile against itself to ``syrk`` (the same buffer twice), and whether
a tile has a frame with missing joints decides the translation term. Any sub-block of a grid
tile with at least two rows and two columns, scored with that tile's ``complete`` flag, gives
the same bits as the whole tile (``tests/detector/engine/test_exact.py`` checks it); one-row or
one-column tiles and diagonal tiles of a clip against itself are therefore scored whole, as
the direct path does, and a clip against itself is mirrored the same way (the cell ``(i, j)``
with ``i > j`` is the value computed for ``(j, i)``).

:func:`filtered` then sums each cell's temporal window in the order
:func:`fvvgraph.detector.temporal.temporal_filter` does (the cell, then ``+1``, ``-1``, ``+2``
… along the diagonal), so filtered values are bit-identical too.
"""

from __future__ import annotations

import numpy as np

from fvvgraph.detector.distance import TILE_BYTES, score_tile, tile_side
from fvvgraph.detector.engine.features import FrameFeatures

__all__ = ["ExactScorer"]

# Diagonal tiles kept per scorer: a pair's exact look-ups cluster along few diagonals.
_CACHE_TILES = 16
# Rows per block when scattered cells are scored in bands.
_BAND = 8


class ExactScorer:
    """Bit-identical static and filtered scores of any cells of one pair of clips.

    Parameters
    ----------
    fa, fb : FrameFeatures
        Rows and columns; pass the same object for a clip against itself.
    rescale : bool
        The preset's ``missing_joints == "rescale"``.
    tile_bytes : int
        The direct path's tile budget (its default).
    """

    def __init__(self, fa: FrameFeatures, fb: FrameFeatures, *, rescale: bool,
                 tile_bytes: int = TILE_BYTES) -> None:
        self.fa, self.fb = fa, fb
        self.same = fa is fb
        self.rescale = rescale
        self.floor = fa.alignment == "floor"
        self.side = tile_side(fa.n_joints, tile_bytes)
        self._row_ok = self._tile_flags(fa)
        self._col_ok = self._row_ok if self.same else self._tile_flags(fb)
        self._cache: dict[tuple[int, int], np.ndarray] = {}

    def _tile_flags(self, f: FrameFeatures) -> np.ndarray:
        complete = f.complete
        return np.array([bool(complete[i0:i0 + self.side].all())
                         for i0 in range(0, f.n_frames, self.side)])

    def _score(self, r0: int, r1: int, c0: int, c1: int, complete: bool) -> np.ndarray:
        a, b = self.fa, self.fb
        return score_tile(a.coords[:, :, r0:r1], a.valid[:, r0:r1], b.coords[:, :, c0:c1],
                          b.valid[:, c0:c1], floor=self.floor, rescale=self.rescale,
                          complete=complete)

    def _whole(self, ti: int, tj: int, i0: int, i1: int, j0: int, j1: int,
               complete: bool) -> np.ndarray:
        key = (ti, tj)
        if key not in self._cache:
            if len(self._cache) >= _CACHE_TILES:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = self._score(i0, i1, j0, j1, complete)
        return self._cache[key]

    def static(self, ii: np.ndarray, jj: np.ndarray) -> np.ndarray:
        """``S_s`` of the cells ``(ii[k], jj[k])`` (frame indices into ``fa``, ``fb``).

        Returns ``(n,)`` float64, metres summed over joints (NaN below 3 common joints).
        """
        ii = np.asarray(ii, dtype=np.int64).ravel()
        jj = np.asarray(jj, dtype=np.int64).ravel()
        rows, cols = (np.minimum(ii, jj), np.maximum(ii, jj)) if self.same else (ii, jj)
        side = self.side
        n_cols = -(-self.fb.n_frames // side)
        key = (rows // side) * n_cols + cols // side
        order = np.argsort(key, kind="stable")
        keys, starts = np.unique(key[order], return_index=True)
        stops = np.append(starts[1:], order.size)
        out = np.empty(ii.size)
        for k, start, stop in zip(keys.tolist(), starts.tolist(), stops.tolist(), strict=True):
            idx = order[start:stop]
            ti, tj = divmod(k, n_cols)
            i0, j0 = ti * side, tj * side
            i1, j1 = min(self.fa.n_frames, i0 + side), min(self.fb.n_frames, j0 + side)
            complete = bool(self._row_ok[ti] and self._col_ok[tj])
            r, c = rows[idx], cols[idx]
            if (self.same and ti == tj) or i1 - i0 == 1 or j1 - j0 == 1:
                block = self._whole(ti, tj, i0, i1, j0, j1, complete)
                out[idx] = block[r - i0, c - j0]
                continue
            for part in _bands(r, c):
                rp, cp = r[part], c[part]
                r0, r1 = _span(int(rp.min()), int(rp.max()), i0, i1)
                c0, c1 = _span(int(cp.min()), int(cp.max()), j0, j1)
                out[idx[part]] = self._score(r0, r1, c0, c1, complete)[rp - r0, cp - c0]
        return out

    def block(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        """``S_s`` of every cell of rows ``[r0, r1)`` x columns ``[c0, c1)``: ``(r1-r0, c1-c0)``."""
        ii, jj = np.meshgrid(np.arange(r0, r1), np.arange(c0, c1), indexing="ij")
        return self.static(ii.ravel(), jj.ravel()).reshape(r1 - r0, c1 - c0)

    def filtered(self, ii: np.ndarray, jj: np.ndarray, window: int) -> np.ndarray:
        """``S_w`` of the cells ``(ii[k], jj[k])``, bit-identical to ``temporal_filter``."""
        ii = np.asarray(ii, dtype=np.int64).ravel()
        jj = np.asarray(jj, dtype=np.int64).ravel()
        fa, fb = self.fa.n_frames, self.fb.n_frames
        reach = min(window, min(fa, fb) - 1) if window > 0 else 0
        # The window's cells in temporal_filter's order of summation: 0, +1, -1, +2, -2, ...
        shifts = [0] + [s for k in range(1, reach + 1) for s in (k, -k)]
        wi = ii[None, :] + np.array(shifts)[:, None]
        wj = jj[None, :] + np.array(shifts)[:, None]
        inside = (wi >= 0) & (wi < fa) & (wj >= 0) & (wj < fb)
        values = np.full(wi.shape, np.nan)
        if inside.any():
            flat = wi[inside] * fb + wj[inside]
            uniq, inverse = np.unique(flat, return_inverse=True)
            values[inside] = self.static(uniq // fb, uniq % fb)[inverse]
        finite = ~np.isnan(values)
        total = np.where(finite[0], values[0], 0.0)
        for row in range(1, len(shifts)):
            total = np.where(finite[row], total + values[row], total)
        count = finite.sum(axis=0).astype(np.float64)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(count > 0, total / count, np.nan)


def _bands(r: np.ndarray, c: np.ndarray) -> list[np.ndarray]:
    """Cells of one tile split into bands of ``_BAND`` rows when their bounding box would be
    much larger than they are (cells along a diagonal), so each block scored stays small."""
    if (np.ptp(r) + 1) * (np.ptp(c) + 1) <= 4 * r.size + 64:
        return [np.arange(r.size)]
    order = np.argsort(r, kind="stable")
    band = (r[order] - r.min()) // _BAND
    cuts = np.flatnonzero(np.diff(band)) + 1
    return np.split(order, cuts)


def _span(lo: int, hi: int, start: int, stop: int) -> tuple[int, int]:
    """``[lo, hi]`` as a half-open range of at least two frames inside ``[start, stop)``."""
    if hi > lo:
        return lo, hi + 1
    return (lo, lo + 2) if lo + 1 < stop else (lo - 1, lo + 1)
