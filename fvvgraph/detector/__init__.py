"""The detector: 2D keypoints and cameras to 3D skeletons, scores and match points.

Names are imported lazily from the module that defines them (``_LAZY``: name -> module), so
``import fvvgraph.detector`` stays cheap. Add a line per public name.
"""

from __future__ import annotations

from fvvgraph._lazy import lazy_exports

_LAZY = {
    "Camera": "fvvgraph.cameras",
    "CameraSet": "fvvgraph.cameras",
    "MultiViewKeypoints": "fvvgraph.io.keypoints",
    "Triangulation": "fvvgraph.detector.triangulation.result",
    "triangulate_points": "fvvgraph.detector.triangulation.paper",
    "triangulate_keypoints": "fvvgraph.detector.triangulation.triangulate",
    "yaw_align": "fvvgraph.detector.matching.align",
    "apply_yaw": "fvvgraph.detector.matching.align",
    "frame_distances": "fvvgraph.detector.matching.distance",
    "per_joint_mm": "fvvgraph.detector.matching.distance",
    "temporal_filter": "fvvgraph.detector.matching.temporal",
    "Preset": "fvvgraph.detector.presets",
    "PRESETS": "fvvgraph.detector.presets",
    "get_preset": "fvvgraph.detector.presets",
    "Threshold": "fvvgraph.detector.matching.matchpoints",
    "MatchSet": "fvvgraph.detector.matching.matchpoints",
    "find_match_points": "fvvgraph.detector.matching.matchpoints",
    "filtered_matrices": "fvvgraph.detector.matching.matchpoints",
    "read_matches": "fvvgraph.detector.matching.matchpoints",
    "write_matches": "fvvgraph.detector.matching.matchpoints",
    "matches_table": "fvvgraph.detector.matching.matchpoints",
    "take_offset": "fvvgraph.detector.matching.matchpoints",
    "read_calibration": "fvvgraph.io.calibration",
    "write_calibration_toml": "fvvgraph.io.calibration",
    "Capture": "fvvgraph.io.capture",
    "open_capture": "fvvgraph.io.capture",
    "read_openpose_camera": "fvvgraph.io.keypoints",
    "read_openpose_views": "fvvgraph.io.keypoints",
    "write_openpose_camera": "fvvgraph.io.keypoints",
    "read_bvh": "fvvgraph.io.bvh",
    "read_trc": "fvvgraph.io.trc",
    "write_trc": "fvvgraph.io.trc",
    "read_clip_file": "fvvgraph.io.mocap",
    "segment_take": "fvvgraph.detector.segment",
    "triangulate_robust": "fvvgraph.detector.triangulation.robust.solve",
    "triangulate_capture": "fvvgraph.detector.triangulation.pipeline",
    "write_takes": "fvvgraph.detector.triangulation.pipeline",
    "world_transform": "fvvgraph.detector.triangulation.world",
    "joint_distances": "fvvgraph.detector.triangulation.compare",
    "find_match_points_fast": "fvvgraph.detector.matching.engine",
    "MatchLibrary": "fvvgraph.detector.matching.engine",
}

__all__ = sorted(_LAZY)


__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
