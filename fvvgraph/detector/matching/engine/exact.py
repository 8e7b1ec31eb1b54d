"""Canonical scores of chosen cells, from the engine's per-clip features.

:class:`ExactScorer` is :class:`~fvvgraph.detector.matching.canonical.CanonicalScorer` over a pair's
:class:`~fvvgraph.detector.matching.engine.features.FrameFeatures` (whose coordinates are the
canonical :func:`~fvvgraph.detector.matching.distance.prepare_frames` output): the values every
decision the kernels' tolerance leaves open is settled with
(:mod:`fvvgraph.detector.matching.decision`), the same bits on every machine and the same as the
direct path settles with.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fvvgraph.detector.matching.canonical import CanonicalScorer, tap_mean
from fvvgraph.detector.matching.engine.features import FrameFeatures

__all__ = ["ExactScorer", "LibraryScorer"]


class ExactScorer(CanonicalScorer):
    """Canonical static and filtered scores of any cells of one pair of clips.

    Parameters
    ----------
    fa, fb : FrameFeatures
        Rows and columns; pass the same object for a clip against itself.
    rescale : bool
        The preset's ``missing_joints == "rescale"``.
    """

    def __init__(self, fa: FrameFeatures, fb: FrameFeatures, *, rescale: bool) -> None:
        super().__init__(fa.coords, fa.valid, fb.coords, fb.valid,
                         floor=fa.alignment == "floor", rescale=rescale)
        self.fa, self.fb = fa, fb

    def block(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        """``S_s`` of every cell of rows ``[r0, r1)`` x columns ``[c0, c1)``: ``(r1-r0, c1-c0)``."""
        ii, jj = np.meshgrid(np.arange(r0, r1), np.arange(c0, c1), indexing="ij")
        return self.static(ii.ravel(), jj.ravel()).reshape(r1 - r0, c1 - c0)


class LibraryScorer:
    """Canonical filtered scores of cells of many pairs at once, one call for all of them.

    Every canonical value is computed elementwise per cell (each sum runs over the joints,
    then over the window's taps, in a fixed order; see
    :class:`~fvvgraph.detector.matching.canonical.CanonicalScorer`), so scoring the cells of
    thousands of pairs together gives each one the bits its pair's :class:`ExactScorer` gives:
    what changes is only the number of numpy calls (a library of segmented clips has a
    million pairs, each with a best cell or two to settle).

    Parameters
    ----------
    pairs : sequence of (FrameFeatures, FrameFeatures)
        Rows and columns of each pair (the same object twice for a clip against itself).
    rescale : bool
        The preset's ``missing_joints == "rescale"``.
    """

    def __init__(self, pairs: Sequence[tuple[FrameFeatures, FrameFeatures]], *,
                 rescale: bool) -> None:
        start: dict[int, int] = {}
        feats: list[FrameFeatures] = []
        for fa, fb in pairs:
            for f in (fa, fb):
                if id(f) not in start:
                    start[id(f)] = sum(g.n_frames for g in feats)
                    feats.append(f)
        self.n_frames = sum(f.n_frames for f in feats)
        if feats:
            coords = np.concatenate([f.coords for f in feats], axis=2)
            valid = np.concatenate([f.valid for f in feats], axis=1)
            floor = feats[0].alignment == "floor"
        else:
            coords, valid, floor = np.empty((3, 0, 0)), np.empty((0, 0), bool), False
        self._scorer = CanonicalScorer(coords, valid, coords, valid, floor=floor,
                                       rescale=rescale)
        self.row_start = np.array([start[id(fa)] for fa, _ in pairs], np.int64)
        self.col_start = np.array([start[id(fb)] for _, fb in pairs], np.int64)
        self.rows = np.array([fa.n_frames for fa, _ in pairs], np.int64)
        self.cols = np.array([fb.n_frames for _, fb in pairs], np.int64)

    def filtered(self, pair: np.ndarray, ii: np.ndarray, jj: np.ndarray,
                 window: int) -> np.ndarray:
        """``S_w`` of cell ``(ii[k], jj[k])`` of pair ``pair[k]`` (indices into ``pairs``),
        half-width ``window``: ``(n,)`` float64, as :meth:`ExactScorer.filtered` of that
        pair."""
        pair = np.asarray(pair, dtype=np.int64).ravel()
        ii = np.asarray(ii, dtype=np.int64).ravel()
        jj = np.asarray(jj, dtype=np.int64).ravel()
        shifts = np.arange(-int(window), int(window) + 1)[:, None]
        wi, wj = ii[None, :] + shifts, jj[None, :] + shifts
        inside = (wi >= 0) & (wi < self.rows[pair]) & (wj >= 0) & (wj < self.cols[pair])
        values = np.full(wi.shape, np.nan)
        if inside.any():
            gi = (wi + self.row_start[pair])[inside]
            gj = (wj + self.col_start[pair])[inside]
            uniq, inverse = np.unique(gi * self.n_frames + gj, return_inverse=True)
            values[inside] = self._scorer.static(uniq // self.n_frames,
                                                 uniq % self.n_frames)[inverse]
        return tap_mean(values)
