"""Measuring a capture's 2D errors: each detection against the joint triangulated from the other
cameras (leave one camera out), relative to the performer's apparent height, and the statistics
the fit and the calibration read from them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fvvgraph.cameras import Camera
from fvvgraph.errors import InputError
from fvvgraph.skeleton import SkeletonLayout
from fvvgraph.studio.error_model.geometry import VIEWS, camera_views, steady_height

__all__ = [
    "ErrorSample", "correlation", "joint_view_stats", "measure_errors", "median_centred",
    "time_correlation",
]


@dataclass(frozen=True, eq=False)
class ErrorSample:
    """Relative 2D errors of a capture, cameras-first.

    Parameters
    ----------
    relative : (C, F, J, 2) float
        Detection minus leave-one-out reference, over the apparent height (NaN where unknown).
    swapped : (C, F, J) bool
        The joint's detection is nearer its left/right twin's reference than its own (and the
        twin's nearer this one's); only meaningful for joints with a twin.
    view : (C, F) int
        0 front, 1 side, 2 back, -1 unknown.
    ray_offset : (C, F, J, 3) float
        The error as a 3D offset at the reference point, over the apparent height (for the
        correlation between cameras).
    layout : SkeletonLayout
    """

    relative: np.ndarray
    swapped: np.ndarray
    view: np.ndarray
    ray_offset: np.ndarray
    layout: SkeletonLayout

    def camera_offsets(self) -> np.ndarray:
        """``(C, 2)`` each camera's median error over its joints and frames (swaps left out):
        common to every joint, it is the calibration's error, not the detector's."""
        clean = np.where(self.swapped[..., None], np.nan, self.relative)
        return np.asarray(np.nanmedian(clean.reshape(clean.shape[0], -1, 2), axis=1))


def measure_errors(points: np.ndarray, confidence: np.ndarray, cameras: list[Camera],
                   layout: SkeletonLayout, *, cutoff: float = 0.5,
                   reference: np.ndarray | None = None) -> ErrorSample:
    """Measure relative detection errors against leave-one-camera-out references.

    Parameters
    ----------
    points : (C, F, J, 2) float, pixels
    confidence : (C, F, J) float
    cameras : list of Camera, length C
    layout : SkeletonLayout
        Needs ``LHip``, ``RHip`` and ``Neck`` or ``UpperNeck`` (for the view).
    cutoff : float
        Detections below this confidence are neither judged nor used in a reference.
    reference : (F, J, 3) float, metres, optional
        A known reference (the virtual studio's truth) instead of the leave-one-out triangulation.

    Returns
    -------
    ErrorSample
    """
    from fvvgraph.detector.triangulation.paper import triangulate_points

    C, F, J = points.shape[:3]
    if C < 3 and reference is None:
        raise InputError(f"error model: leave-one-out references need 3 cameras or more, got {C}")
    for name in ("LHip", "RHip"):
        if name not in layout.joints:
            raise InputError(f"error model: layout '{layout.name}' has no {name!r} joint")
    full = (reference if reference is not None else
            triangulate_points(points, confidence, cameras, cutoff=cutoff).positions)
    relative = np.full((C, F, J, 2), np.nan)
    swapped = np.zeros((C, F, J), dtype=bool)
    ray_offset = np.full((C, F, J, 3), np.nan)
    view = np.full((C, F), -1, dtype=np.int64)
    mirror = np.asarray(layout.mirror)
    for c, cam in enumerate(cameras):
        if reference is None:
            others = [k for k in range(C) if k != c]
            ref = triangulate_points(points[others], confidence[others],
                                     [cameras[k] for k in others], cutoff=cutoff).positions
        else:
            ref = reference
        projected = cam.project(ref)
        height = steady_height(full, cam)
        seen = (confidence[c] >= cutoff) & np.isfinite(points[c]).all(axis=-1)
        err = np.where(seen[..., None], points[c] - projected, np.nan)
        relative[c] = err / height[:, None, None]
        own = np.linalg.norm(err, axis=-1)
        twin = np.linalg.norm(points[c] - projected[:, mirror], axis=-1)
        swapped[c] = (twin < own) & (twin[:, mirror] < own[:, mirror]) & (mirror != np.arange(J))
        view[c] = camera_views(full, layout, cam)
        # the pixel error as an offset at the reference point's depth, in world axes
        depth = (ref @ cam.R.T + cam.t)[..., 2]
        focal = 0.5 * (cam.K[0, 0] + cam.K[1, 1])
        offset_cam = np.concatenate([err * (depth / focal)[..., None], np.zeros((F, J, 1))],
                                    axis=-1)
        ray_offset[c] = (offset_cam @ cam.R) / (height * depth.mean(axis=1) / focal)[:, None,
                                                                                      None]
    return ErrorSample(relative, swapped, view, ray_offset, layout)


def correlation(x: np.ndarray, y: np.ndarray) -> float | None:
    """Pearson correlation of ``x`` and ``y`` where both are finite; None below 20 values or
    for a constant."""
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 20:
        return None
    x, y = x[ok] - x[ok].mean(), y[ok] - y[ok].mean()
    denom = np.sqrt((x * x).sum() * (y * y).sum())
    return float((x * y).sum() / denom) if denom > 0 else None


def median_centred(x: np.ndarray) -> np.ndarray:
    """Median-centred values: correlations of errors, not of biases."""
    return x - np.nanmedian(x, axis=1, keepdims=True)


def time_correlation(sample: ErrorSample) -> float:
    """Lag-one correlation of the median-centred errors (swaps and camera offsets left out)."""
    C, F, J = sample.relative.shape[:3]
    clean = np.where(sample.swapped[..., None], np.nan, sample.relative)
    centred = median_centred(clean.reshape(C, F * J, 2)).reshape(C, F, J, 2)
    return correlation(centred[:, 1:], centred[:, :-1]) or 0.0


def joint_view_stats(sample: ErrorSample) -> dict[tuple[str, str], tuple[np.ndarray, float]]:
    """Median ``(2,)`` of the relative errors per joint and view, and the median distance from
    it (at least 30 observations), each camera's common offset removed (as
    :func:`fit_error_model` does)."""
    clean = np.where(sample.swapped[..., None], np.nan, sample.relative)
    clean = clean - sample.camera_offsets()[:, None, None, :]
    view = sample.view
    out = {}
    for j, name in enumerate(sample.layout.joints):
        for k, v in enumerate(VIEWS):
            x = clean[:, :, j][view == k]
            x = x[np.isfinite(x).all(axis=1)]
            if len(x) >= 30:
                med = np.median(x, axis=0)
                out[(name, v)] = (med, float(np.median(np.linalg.norm(x - med, axis=1))))
    return out
