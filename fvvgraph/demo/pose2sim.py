"""Demo step: triangulate Pose2Sim's balancing trial; its distance to Pose2Sim's own result.

The trial (4 cameras, OpenPose BODY_25B, 60 fps) ships with Pose2Sim's triangulation as a TRC;
its axes are fvvgraph's once the Z-up calibration world is turned Y-up (``up = "auto"`` finds z).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fvvgraph.demo.summary import Section, Table

__all__ = ["POSE2SIM_FPS", "section", "step"]

#: The trial's frame rate (OpenPose JSON does not state it; the TRC header does).
POSE2SIM_FPS = 60.0


def step(out: Path, context: dict[str, Any], progress: Any) -> dict[str, Any]:
    from fvvgraph.detector.triangulation.compare import POSE2SIM_MARKER_NAMES, joint_distances
    from fvvgraph.detector.triangulation.pipeline import triangulate_capture, write_takes
    from fvvgraph.io.trc import read_trc
    from fvvgraph.samples import pose2sim_demo

    trial = pose2sim_demo()
    reference = read_trc(trial / "opensim" / "Balancing_for_IK.trc")
    summary: dict[str, Any] = {"reference": "Pose2Sim 0.4.15 Demo, Balancing_for_IK.trc",
                               "trc_fps": reference.fps}
    for method in ("paper", "robust"):
        results = triangulate_capture(trial, method=method, layout="BODY_25B", fps=POSE2SIM_FPS,
                                      progress=progress)
        write_takes(results, out / "pose2sim" / method)
        clip = results[0].clip
        dist = joint_distances(clip, reference, aliases=POSE2SIM_MARKER_NAMES)
        context.setdefault("pose2sim", {})[method] = clip
        quality = results[0].summary.to_dict()
        summary[method] = {
            "median_cm": round(100 * dist.median, 2),
            "mean_cm": round(100 * dist.mean, 2),
            "joints_compared": len(dist.joints),
            "missing_joint_frames": int(clip.n_frames * clip.n_joints - clip.valid_mask().sum()),
            "mean_reprojection_px": round(quality["reprojection_px"]["mean"], 2),
            "flagged_cameras": quality["flagged_cameras"],
        }
    return summary


def section(result: dict[str, Any]) -> Section:
    """The report's section of :func:`step`."""
    rows = [(method, r["median_cm"], r["mean_cm"], r["joints_compared"],
             r["missing_joint_frames"], r["mean_reprojection_px"],
             ", ".join(r["flagged_cameras"]) or "none")
            for method, r in result.items() if isinstance(r, dict)]
    return Section(
        "Triangulation against markers",
        "The Pose2Sim trial's shipped OpenPose keypoints triangulated by the paper's method and "
        f"by the robust one, each compared with the trial's marker reference "
        f"({result['reference']}).",
        tables=[Table(("method", "median, cm", "mean, cm", "joints compared",
                       "missing joint-frames", "mean reprojection, px", "flagged cameras"),
                      rows)])
