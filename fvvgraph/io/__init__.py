"""File formats shared by every stage: motion capture (BVH, TRC), calibrations, OpenPose
keypoints, capture folders, and the clip and match-point files.

Readers validate what they read and raise :class:`~fvvgraph.errors.InputError` naming the file,
the field and what was expected; writers write atomically. Names are imported lazily.
"""

from __future__ import annotations

from fvvgraph._lazy import lazy_exports

_LAZY = {
    "read_bvh": "bvh",
    "read_trc": "trc",
    "write_trc": "trc",
    "read_clip_file": "mocap",
    "read_calibration": "calibration",
    "write_calibration_toml": "calibration",
    "MultiViewKeypoints": "keypoints",
    "read_openpose_camera": "keypoints",
    "read_openpose_views": "keypoints",
    "write_openpose_camera": "keypoints",
    "Capture": "capture",
    "open_capture": "capture",
    "UnitChoice": "units",
    "choose_units": "units",
    "standing_height": "units",
    "MatchSet": "matchfile",
    "read_matches": "matchfile",
    "write_matches": "matchfile",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
