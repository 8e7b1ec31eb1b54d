"""Matching: skeleton distances between every pair of frames, and the match points they give.

* :mod:`~.align` — the yaw-only rigid alignment of one pose onto another;
* :mod:`~.distance` — the aligned distance matrices (paper Eq. 1);
* :mod:`~.temporal` — the temporal filter over a window of frames (paper Eq. 2);
* :mod:`~.canonical` and :mod:`~.decision` — the CPU-independent scores and the one rule that
  decides match points from them;
* :mod:`~.thinning` — one transition per dip;
* :mod:`~.matchpoints` — the direct path: matrices, thresholds, local minima, match sets;
* :mod:`~.engine` — the same match points for whole capture days, tiled and pruned.

The presets that parameterise it (and the triangulation) are in :mod:`fvvgraph.detector.presets`.

Names are imported lazily.
"""

from __future__ import annotations

from fvvgraph._lazy import lazy_exports

_LAZY = {
    "yaw_align": "align",
    "apply_yaw": "align",
    "frame_distances": "distance",
    "per_joint_mm": "distance",
    "temporal_filter": "temporal",
    "Threshold": "matchpoints",
    "find_match_points": "matchpoints",
    "filtered_matrices": "matchpoints",
    "matches_table": "matchpoints",
    "take_offset": "matchpoints",
    "find_match_points_fast": "engine",
    "MatchLibrary": "engine",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
