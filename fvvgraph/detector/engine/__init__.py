"""The match-point engine's former address: it lives in :mod:`fvvgraph.detector.matching.engine`.

Kept so that ``from fvvgraph.detector.engine import find_match_points_fast`` (and every other
public name the engine had here) goes on working; new code imports from the new address.
"""

from __future__ import annotations

from fvvgraph._lazy import lazy_exports

_LAZY = {
    "EngineResult": "fvvgraph.detector.matching.engine.search",
    "EngineStats": "fvvgraph.detector.matching.engine.search",
    "KERNELS": "fvvgraph.detector.matching.engine.search",
    "find_match_points_fast": "fvvgraph.detector.matching.engine.dispatch",
    "run_engine": "fvvgraph.detector.matching.engine.search",
    "FrameFeatures": "fvvgraph.detector.matching.engine.features",
    "frame_features": "fvvgraph.detector.matching.engine.features",
    "ExactScorer": "fvvgraph.detector.matching.engine.exact",
    "block_lower_bound": "fvvgraph.detector.matching.engine.bounds",
    "MatchLibrary": "fvvgraph.detector.matching.engine.library",
    "dask_runner": "fvvgraph.detector.matching.engine.distributed",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
