"""The detector: 2D keypoints and cameras to 3D skeletons, scores and match points.

Names are imported lazily from the module that defines them (``_LAZY``: name -> module), so
``import fvvgraph.detector`` stays cheap. Add a line per public name.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "Camera": "fvvgraph.detector.cameras",
    "CameraSet": "fvvgraph.detector.cameras",
    "MultiViewKeypoints": "fvvgraph.detector.keypoints",
    "Triangulation": "fvvgraph.detector.triangulate",
    "triangulate_points": "fvvgraph.detector.triangulate",
    "triangulate_keypoints": "fvvgraph.detector.triangulate",
    "yaw_align": "fvvgraph.detector.align",
    "apply_yaw": "fvvgraph.detector.align",
    "frame_distances": "fvvgraph.detector.distance",
    "per_joint_mm": "fvvgraph.detector.distance",
    "temporal_filter": "fvvgraph.detector.temporal",
    "Preset": "fvvgraph.detector.presets",
    "PRESETS": "fvvgraph.detector.presets",
    "get_preset": "fvvgraph.detector.presets",
    "Threshold": "fvvgraph.detector.matchpoints",
    "MatchSet": "fvvgraph.detector.matchpoints",
    "find_match_points": "fvvgraph.detector.matchpoints",
    "filtered_matrices": "fvvgraph.detector.matchpoints",
    "read_matches": "fvvgraph.detector.matchpoints",
    "write_matches": "fvvgraph.detector.matchpoints",
    "matches_table": "fvvgraph.detector.matchpoints",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'fvvgraph.detector' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
