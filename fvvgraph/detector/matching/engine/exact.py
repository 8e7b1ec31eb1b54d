"""Canonical scores of chosen cells, from the engine's per-clip features.

:class:`ExactScorer` is :class:`~fvvgraph.detector.matching.canonical.CanonicalScorer` over a pair's
:class:`~fvvgraph.detector.matching.engine.features.FrameFeatures` (whose coordinates are the
canonical :func:`~fvvgraph.detector.matching.distance.prepare_frames` output): the values every
decision the kernels' tolerance leaves open is settled with
(:mod:`fvvgraph.detector.matching.decision`), the same bits on every machine and the same as the
direct path settles with.
"""

from __future__ import annotations

import numpy as np

from fvvgraph.detector.matching.canonical import CanonicalScorer
from fvvgraph.detector.matching.engine.features import FrameFeatures

__all__ = ["ExactScorer"]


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
