"""The detector: 2D keypoints and cameras to 3D skeletons, scores and match points.

Names are imported lazily from the module that defines them (``_LAZY``: name -> module), so
``import fvvgraph.detector`` stays cheap. Add a line per public name.
"""

from __future__ import annotations

from fvvgraph._lazy import lazy_exports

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
    "take_offset": "fvvgraph.detector.matchpoints",
    "read_calibration": "fvvgraph.detector.calibration",
    "write_calibration_toml": "fvvgraph.detector.calibration",
    "Capture": "fvvgraph.detector.capture",
    "open_capture": "fvvgraph.detector.capture",
    "read_openpose_camera": "fvvgraph.detector.keypoints",
    "read_openpose_views": "fvvgraph.detector.keypoints",
    "write_openpose_camera": "fvvgraph.detector.keypoints",
    "read_bvh": "fvvgraph.detector.bvh",
    "read_trc": "fvvgraph.detector.trc",
    "write_trc": "fvvgraph.detector.trc",
    "read_clip_file": "fvvgraph.detector.mocap",
    "segment_take": "fvvgraph.detector.segment",
    "triangulate_robust": "fvvgraph.detector.robust",
    "triangulate_capture": "fvvgraph.detector.pipeline",
    "write_takes": "fvvgraph.detector.pipeline",
    "world_transform": "fvvgraph.detector.world",
    "joint_distances": "fvvgraph.detector.compare",
    "find_match_points_fast": "fvvgraph.detector.engine",
    "MatchLibrary": "fvvgraph.detector.engine",
}

__all__ = sorted(_LAZY)


__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
