"""A match-point engine for whole capture days: the direct path's results, tiled and pruned.

:func:`find_match_points_fast` returns what
:func:`fvvgraph.detector.matching.matchpoints.find_match_points` returns, without computing or
storing any pair's full matrix: the C kernels (both cores) score independent tiles,
exact block lower bounds skip tiles that cannot matter, a quantile threshold comes from two exactly
computed order statistics, and every decision closer than the kernel's rounding tolerance is settled
with bit-identical scores. :class:`MatchLibrary` keeps per-frame features and match points on disk,
so that adding a take on set computes only its new rows and columns; :func:`dask_runner` runs the
same tiles on a Dask cluster.

Names are imported lazily (``import fvvgraph`` stays light).
"""

from __future__ import annotations

from fvvgraph._lazy import lazy_exports

_LAZY = {
    "EngineResult": "search",
    "EngineStats": "search",
    "KERNELS": "search",
    "find_match_points_fast": "dispatch",
    "run_engine": "search",
    "FrameFeatures": "features",
    "frame_features": "features",
    "ExactScorer": "exact",
    "block_lower_bound": "bounds",
    "MatchLibrary": "library",
    "dask_runner": "distributed",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
