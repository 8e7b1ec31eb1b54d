"""A match-point engine for whole capture days: the direct path's results, tiled and pruned.

:func:`find_match_points_fast` returns what :func:`fvvgraph.detector.matchpoints.find_match_points`
returns, without computing or storing any pair's full matrix: a compiled kernel (numba, both
cores) scores independent tiles, exact block lower bounds skip tiles that cannot matter, a
quantile threshold comes from two exactly computed order statistics, and every decision closer
than the kernel's rounding tolerance is settled with bit-identical scores. :class:`MatchLibrary`
keeps per-frame features and match points on disk, so that adding a take on set computes only
its new rows and columns; :func:`dask_runner` runs the same tiles on a Dask cluster.

Names are imported lazily (``import fvvgraph`` stays light).
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "EngineResult": "fvvgraph.detector.engine.search",
    "EngineStats": "fvvgraph.detector.engine.search",
    "KERNELS": "fvvgraph.detector.engine.search",
    "find_match_points_fast": "fvvgraph.detector.engine.search",
    "run_engine": "fvvgraph.detector.engine.search",
    "FrameFeatures": "fvvgraph.detector.engine.features",
    "frame_features": "fvvgraph.detector.engine.features",
    "ExactScorer": "fvvgraph.detector.engine.exact",
    "block_lower_bound": "fvvgraph.detector.engine.bounds",
    "MatchLibrary": "fvvgraph.detector.engine.library",
    "dask_runner": "fvvgraph.detector.engine.distributed",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'fvvgraph.detector.engine' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
