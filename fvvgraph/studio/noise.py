"""Calibrate the simulated OpenPose's noise on a real capture (the Pose2Sim balancing trial).

The real trial's OpenPose keypoints are triangulated with the paper's method; each used
observation's reprojection residual ``e`` (pixels) estimates the 2D noise. For isotropic Gaussian
noise of ``sigma`` per coordinate and a point triangulated from ``C`` rays, the residual is (close
to) 2D Gaussian with variance ``sigma² (1 - 3 / (2C))`` per coordinate (3 of the 2C degrees of
freedom go to the point), so its **median** norm is ``sigma · sqrt(2 ln 2) · sqrt(1 - 3/(2C))``.
The median is used so that the real data's gross errors — simulated apart, as outliers — do not
inflate ``sigma``. Noise is then expressed relative to the performer's apparent size (the extent of
the confident keypoints, ≈ 0.93 of the stature from eyes to heels) and carried to the virtual rig
at its reference apparent height (:func:`fvvgraph.studio.detections.reference_height_px`).

:data:`PAPER_NOISE_PX` is that level for the default 50-camera rig, as measured by
:func:`measure_capture_noise` on the trial: sigma 13.56 px on a 792 px performer (1.71 %), times
the rig's 917.5 px reference height (``tests/studio/test_noise.py`` measures it again).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from fvvgraph.errors import InputError

__all__ = ["KEYPOINT_EXTENT_FRACTION", "PAPER_NOISE_PX", "measure_capture_noise"]

#: 2D noise (pixels per coordinate) at the default rig's reference apparent height, measured on
#: the Pose2Sim balancing trial by :func:`measure_capture_noise` (relative sigma 1.71 % of the
#: stature x 917.5 px).
PAPER_NOISE_PX = 15.7
#: Extent of the BODY_25(B) keypoints (eyes to heels) as a fraction of the stature.
KEYPOINT_EXTENT_FRACTION = 0.93


def measure_capture_noise(
    path: str | os.PathLike[str], *, layout: str = "BODY_25B", cutoff: float = 0.5
) -> dict[str, Any]:
    """Measure OpenPose's noise and failure rates on a real capture folder.

    Parameters
    ----------
    path : path
        A capture folder :func:`~fvvgraph.io.capture.open_capture` reads (the Pose2Sim
        demo: :func:`fvvgraph.samples.pose2sim_demo`).
    layout : str
        Keypoint layout of its JSON.
    cutoff : float
        The paper's confidence cutoff for triangulation.

    Returns
    -------
    dict with ``sigma_px`` (noise per coordinate, pixels), ``apparent_height_px`` (median keypoint
    extent / :data:`KEYPOINT_EXTENT_FRACTION`), ``sigma_relative`` (their ratio),
    ``mean_reprojection_px``, ``median_residual_px``, ``zero_confidence_rate``,
    ``low_confidence_rate`` (below ``cutoff``), ``observations``.
    """
    from fvvgraph.detector.triangulation.triangulate import triangulate_keypoints
    from fvvgraph.io.capture import open_capture

    capture = open_capture(path)
    if not capture.take_names:
        raise InputError(f"{path}: no takes to measure")
    kp = capture.read_take(capture.take_names[0], layout=layout)
    _, tri = triangulate_keypoints(kp, capture.cameras, method="paper", cutoff=cutoff)
    cams = capture.cameras.ordered(kp.camera_names)
    used = np.asarray(tri.used)
    n_rays = used.sum(axis=0)  # (F, J)
    residual = np.stack(
        [
            np.linalg.norm(cam.project(tri.positions) - kp.points[c], axis=-1)
            for c, cam in enumerate(cams)
        ]
    )
    ok = used & np.isfinite(residual) & (n_rays >= 2)[None]
    if not ok.any():
        raise InputError(f"{path}: no joint was triangulated; cannot measure the noise")
    dof = np.sqrt(1.0 - 3.0 / (2.0 * np.broadcast_to(n_rays, used.shape)[ok]))
    # residual / dof is Rayleigh(sigma): its median is sigma * sqrt(2 ln 2)
    sigma = float(np.median(residual[ok] / dof) / np.sqrt(2.0 * np.log(2.0)))
    confident = kp.confidence >= cutoff
    ys = np.where(confident, kp.points[..., 1], np.nan)
    seen = np.isfinite(ys).any(axis=2)  # frames where a camera has a confident keypoint
    top = np.where(np.isfinite(ys), ys, -np.inf).max(axis=2)
    bottom = np.where(np.isfinite(ys), ys, np.inf).min(axis=2)
    extent = np.where(seen, top - bottom, np.nan)
    height = float(np.nanmedian(extent)) / KEYPOINT_EXTENT_FRACTION
    return {
        "source": str(path),
        "layout": layout,
        "cutoff": cutoff,
        "sigma_px": sigma,
        "apparent_height_px": height,
        "sigma_relative": sigma / height,
        "mean_reprojection_px": float(np.nanmean(tri.reprojection_px)),
        "median_residual_px": float(np.median(residual[ok])),
        "zero_confidence_rate": float(np.mean(kp.confidence <= 0)),
        "low_confidence_rate": float(np.mean(kp.confidence < cutoff)),
        "observations": int(ok.sum()),
    }
