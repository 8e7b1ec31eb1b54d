"""What a tile is given and what it gives back: plain values, cheap to send to a worker.

:class:`Settings` (one pass's parameters), :class:`PairJob` (one pair of clips and its tolerances),
:class:`Tile` (a block of one pair's matrix) and :class:`TileResult` (what the decision needs of
it), shared by the double path (:mod:`~fvvgraph.detector.matching.engine.tiles`) and the
single-precision screen (:mod:`~fvvgraph.detector.matching.engine.screened`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fvvgraph.detector.matching.decision import NEIGHBOURS
from fvvgraph.detector.matching.engine.features import FrameFeatures
from fvvgraph.detector.matching.engine.kernel import block_tolerance
from fvvgraph.detector.matching.engine.screen import screen_tolerance

__all__ = ["NEIGHBOURS", "PairJob", "Settings", "Tile", "TileResult"]



@dataclass(frozen=True)
class Settings:
    """What every tile of a pass needs to know (plain values: cheap to send to a worker).

    ``low`` and ``high`` bound the threshold in metres (equal for a fixed threshold; the
    quantile's estimated interval otherwise; may be infinite).
    """

    window: int
    self_exclusion: int
    local_minima: bool
    rescale: bool
    floor: bool
    low: float
    high: float
    kernel: str = "c"


@dataclass(frozen=True, eq=False)
class PairJob:
    """One pair of clips: indices, features (the same object for a clip against itself), the
    score tolerance of the kernels against canonical scores, ``skip_above``, for two
    clips of one take the offset of ``b`` in ``a``'s timeline
    (:func:`~fvvgraph.detector.matching.matchpoints.take_offset`), and the margin of the
    single-precision screen of complete tiles (:mod:`~fvvgraph.detector.matching.engine.screen`).
    Reported values carry ``tol`` (screened ones are refined first), the band's ``screen_tol``.

    Lower bounds may rule out tiles and cells above ``max(high, skip_above)``: with
    ``skip_above = inf`` (the default) a tile reports its own best exactly; with an upper bound
    of the pair's best score, that best is still found; with ``-inf`` a tile's best is right
    only if it is at most ``high`` (the caller checks: :func:`~.search.run_engine`)."""

    a: int
    b: int
    fa: FrameFeatures
    fb: FrameFeatures
    tol: float
    skip_above: float = np.inf
    take_offset: int | None = None
    screen_tol: float = np.inf

    @property
    def same(self) -> bool:
        return self.a == self.b

    @classmethod
    def make(cls, a: int, b: int, fa: FrameFeatures, fb: FrameFeatures, kernel: str,
             take_offset: int | None = None) -> PairJob:
        fb = fa if a == b else fb
        incomplete = not (bool(fa.complete.all()) and bool(fb.complete.all()))
        tol = block_tolerance(fa.extent(), fb.extent(), fa.n_joints, incomplete)
        screen_tol = (np.inf if kernel == "numpy"
                      else screen_tolerance(fa.extent(), fb.extent(), fa.n_joints))
        return cls(a, b, fa, fb, tol, take_offset=None if a == b else take_offset,
                   screen_tol=screen_tol)

    def candidate(self, ii: np.ndarray, jj: np.ndarray, self_exclusion: int) -> np.ndarray:
        """Whether cells may be candidates (if finite): outside the trivial band."""
        if self.same:
            return np.asarray(jj - ii > self_exclusion)
        if self.take_offset is not None:
            return np.asarray(np.abs(ii - (jj + self.take_offset)) > self_exclusion)
        return np.ones(np.broadcast(ii, jj).shape, dtype=bool)


@dataclass(frozen=True)
class Tile:
    """Rows ``[i0, i1)`` x columns ``[j0, j1)`` of pair ``pair`` (its index in the plan)."""

    pair: int
    i0: int
    i1: int
    j0: int
    j1: int

    @property
    def area(self) -> int:
        return (self.i1 - self.i0) * (self.j1 - self.j0)


@dataclass
class TileResult:
    """What one tile found; flat cell indices are ``i * Fb + j`` of the pair's matrix."""

    n_candidates: int = 0
    n_below: int = 0
    band_values: np.ndarray = field(default_factory=lambda: np.empty(0))
    band_cells: np.ndarray = field(default_factory=lambda: np.empty(0, np.int64))
    match_cells: np.ndarray = field(default_factory=lambda: np.empty(0, np.int64))
    match_values: np.ndarray = field(default_factory=lambda: np.empty(0))
    match_ties: np.ndarray = field(default_factory=lambda: np.empty(0, np.uint8))
    best_value: float = np.inf
    best_cells: np.ndarray = field(default_factory=lambda: np.empty(0, np.int64))
    best_values: np.ndarray = field(default_factory=lambda: np.empty(0))
    skipped: bool = False
    exact_cells: int = 0
