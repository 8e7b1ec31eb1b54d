"""Every public name of the package tables imports from its package, and is the object its
defining module exports (not a copy)."""

from __future__ import annotations

import importlib

import pytest

#: Package -> its public names, as its ``__init__`` lists them.
PUBLIC = {
    "fvvgraph": (
        "BODY_25", "BODY_25B", "COCO_17", "Clip", "FvvGraphError", "GraphError", "HALPE_26",
        "InputError", "NoPathError", "SkeletonLayout", "__version__", "get_layout", "load_clip",
        "save_clip",
    ),
    "fvvgraph.cli": (
        "main",
    ),
    "fvvgraph.demo": (
        "run_demo",
    ),
    "fvvgraph.detector": (
        "Camera", "CameraSet", "Capture", "MatchLibrary", "MatchSet", "MultiViewKeypoints",
        "PRESETS", "Preset", "Threshold", "Triangulation", "apply_yaw", "filtered_matrices",
        "find_match_points", "find_match_points_fast", "frame_distances", "get_preset",
        "joint_distances", "matches_table", "open_capture", "per_joint_mm", "read_bvh",
        "read_calibration", "read_clip_file", "read_matches", "read_openpose_camera",
        "read_openpose_views", "read_trc", "segment_take", "take_offset", "temporal_filter",
        "triangulate_capture", "triangulate_keypoints", "triangulate_points", "triangulate_robust",
        "world_transform", "write_calibration_toml", "write_matches", "write_openpose_camera",
        "write_takes", "write_trc", "yaw_align",
    ),
    "fvvgraph.detector.pose2d": (
        "ADAPTERS", "BLAZEPOSE_TO_BODY_25", "BUNDLED_MODELS", "BlazePoseAdapter",
        "COCO_18_TO_BODY_25", "CameraKeypoints", "Crop", "DEFAULT_MODEL", "Detection",
        "FrameSource", "LayoutMapping", "ModelSession", "POSE2D_FORMAT", "PRECISIONS",
        "PafAdapter", "PoseAdapter", "PoseEstimator", "PoseSettings", "Track", "bundled_model",
        "choose_providers", "completed_cameras", "dask_cameras", "decode_paf", "derive_model",
        "detect_adapter", "discover_sources", "estimate_capture", "estimate_keypoints",
        "iter_keypoints", "make_adapter", "open_session", "open_source", "pick_performer",
        "prefetch", "write_capture",
    ),
    "fvvgraph.export": (
        "EXPORT_KINDS", "Pose", "ProxyMesh", "Rig", "UsdLibrary", "export_files",
        "forward_kinematics", "godot_state_machine", "make_rig", "proxy_mesh", "read_usd_joints",
        "solve_pose", "validate_stage", "walk_clip", "write_clip_usd", "write_glb",
        "write_godot_state_machine", "write_usd_library",
    ),
    "fvvgraph.graph": (
        "Budget", "ClipInfo", "Controller", "CostEstimate", "CostRates", "CutTable", "DwellPolicy",
        "Edge", "FrameState", "MatchTable", "MotionGraph", "Planner", "PruneReport",
        "QualityReport", "RootTransform", "Walk", "WalkFrames", "apply_labels",
        "assert_graph_quality", "blend_poses", "build_graph", "build_graph_arrays",
        "check_requirements", "check_walk", "cost_estimate", "draw_graph", "frame_budget",
        "graph_arrays", "graph_quality", "load_clips", "load_schema", "matchset_table",
        "measure_cuts", "node_id", "parse_requirement", "plan_walk", "prune_graph", "random_walk",
        "read_graph", "read_matches_table", "read_walk", "walk_frames", "walk_segments",
        "write_graph", "write_walk",
    ),
    "fvvgraph.player": (
        "Clock", "Playback", "Player", "Renderer", "Scene", "ViewCamera", "blend_poses",
        "create_context", "make_player", "make_scene", "orbit_camera", "proxy_mesh",
        "render_frames", "run_window", "write_preview",
    ),
    "fvvgraph.studio": (
        "Avatar", "DetectionNoise", "MOTION_KINDS", "Motion", "PAPER_NOISE_PX", "PERFORMER_HEIGHT",
        "StagedClip", "apparent_height_px", "build_avatar", "cut_motions", "cylinder_rig",
        "detect", "find_motions", "joint_transforms", "landmark_positions", "load_rig",
        "load_takes", "look_at", "measure_capture_noise", "reference_height_px", "scale_positions",
        "simulate_detections", "skin", "stage_clips", "visibility", "write_capture",
    ),
}


@pytest.mark.parametrize("package", sorted(PUBLIC))
def test_public_names_import_from_their_package(package: str) -> None:
    module = importlib.import_module(package)
    missing = [name for name in PUBLIC[package] if not hasattr(module, name)]
    assert missing == [], f"{package} lost {missing}"
    assert set(PUBLIC[package]) <= set(dir(module))


def test_package_names_are_their_defining_modules_objects() -> None:
    from fvvgraph.cameras import Camera
    from fvvgraph.detector import Camera as DetectorCamera
    from fvvgraph.detector import find_match_points_fast, triangulate_robust
    from fvvgraph.detector.matching.engine.dispatch import find_match_points_fast as moved
    from fvvgraph.detector.triangulation.robust.solve import triangulate_robust as robust
    from fvvgraph.evaluation import PAPER_TABLE as REPORTED
    from fvvgraph.evaluation.published import PAPER_TABLE

    assert DetectorCamera is Camera and find_match_points_fast is moved
    assert triangulate_robust is robust and REPORTED is PAPER_TABLE
