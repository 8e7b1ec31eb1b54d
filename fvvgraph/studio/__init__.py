"""A virtual capture studio: camera rigs, a skinned proxy avatar, simulated OpenPose detections.

Public names are imported lazily (``fvvgraph.studio.cylinder_rig`` loads only the rig module).
"""

from __future__ import annotations

from fvvgraph._lazy import lazy_exports

_LAZY = {
    "cylinder_rig": "fvvgraph.studio.rig",
    "load_rig": "fvvgraph.studio.rig",
    "look_at": "fvvgraph.studio.rig",
    "apparent_height_px": "fvvgraph.studio.rig",
    "Avatar": "fvvgraph.studio.avatar",
    "build_avatar": "fvvgraph.studio.avatar",
    "skin": "fvvgraph.studio.skinning",
    "landmark_positions": "fvvgraph.studio.skinning",
    "joint_transforms": "fvvgraph.studio.skinning",
    "scale_positions": "fvvgraph.studio.skinning",
    "PERFORMER_HEIGHT": "fvvgraph.studio.avatar",
    "visibility": "fvvgraph.studio.visibility",
    "DetectionNoise": "fvvgraph.studio.detections",
    "simulate_detections": "fvvgraph.studio.detections",
    "reference_height_px": "fvvgraph.studio.detections",
    "write_capture": "fvvgraph.studio.capture",
    "MOTION_KINDS": "fvvgraph.studio.motions",
    "Motion": "fvvgraph.studio.motions",
    "find_motions": "fvvgraph.studio.motions",
    "cut_motions": "fvvgraph.studio.motions",
    "load_takes": "fvvgraph.studio.motions",
    "StagedClip": "fvvgraph.studio.scene",
    "stage_clips": "fvvgraph.studio.scene",
    "detect": "fvvgraph.studio.scene",
    "PAPER_NOISE_PX": "fvvgraph.studio.noise",
    "measure_capture_noise": "fvvgraph.studio.noise",
}

__all__ = sorted(_LAZY)


__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
