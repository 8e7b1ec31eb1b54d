"""Triangulation: a take's multi-view 2D keypoints to a 3D clip in fvvgraph's world frame.

* :mod:`~.result` — what every method returns (:class:`Triangulation`);
* :mod:`~.paper` — the paper's least-squares ray intersection;
* :mod:`~.robust` — consensus of ray pairs, swap repair, reweighted refinement;
* :mod:`~.continuity` — left/right kept straight over a take (the robust method's last step);
* :mod:`~.normal_equations` — the 3x3 solve both methods end in;
* :mod:`~.triangulate` — one entry point choosing the method;
* :mod:`~.smoothing`, :mod:`~.world`, :mod:`~.summary`, :mod:`~.compare` — gap filling and
  low-pass, the world frame, per-camera diagnostics, distances to a reference;
* :mod:`~.pipeline` — a capture folder's takes end to end.

Names are imported lazily.
"""

from __future__ import annotations

from fvvgraph._lazy import lazy_exports

_LAZY = {
    "METHODS": "result",
    "Triangulation": "result",
    "triangulate_points": "paper",
    "triangulate_robust": "robust",
    "RobustSettings": "robust",
    "RobustTriangulation": "robust",
    "triangulate_keypoints": "triangulate",
    "smooth_clip": "smoothing",
    "WorldTransform": "world",
    "world_transform": "world",
    "TriangulationSummary": "summary",
    "summarize_triangulation": "summary",
    "joint_distances": "compare",
    "triangulate_capture": "pipeline",
    "write_takes": "pipeline",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
