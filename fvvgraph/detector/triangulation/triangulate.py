"""Triangulate a take: multi-view keypoints to a 3D clip, by the paper's method or the robust
one."""

from __future__ import annotations

from typing import Any

import numpy as np

from fvvgraph.cameras import CameraSet
from fvvgraph.clip import Clip
from fvvgraph.conventions import DEFAULT_FPS
from fvvgraph.detector.triangulation.paper import triangulate_points
from fvvgraph.detector.triangulation.result import METHODS, Triangulation
from fvvgraph.detector.triangulation.robust import triangulate_robust
from fvvgraph.errors import InputError
from fvvgraph.io.keypoints import MultiViewKeypoints

__all__ = ["METHODS", "Triangulation", "triangulate_keypoints", "triangulate_points"]


def triangulate_keypoints(
    keypoints: MultiViewKeypoints,
    cameras: CameraSet,
    *,
    method: str = "paper",
    fps: float | None = None,
    name: str | None = None,
    **options: Any,
) -> tuple[Clip, Triangulation]:
    """Triangulate a take's multi-view keypoints into a 3D :class:`~fvvgraph.clip.Clip`.

    Parameters
    ----------
    keypoints : MultiViewKeypoints
        2D joints, ``points (C, F, J, 2)`` pixels; cameras are matched to ``cameras`` by name.
    cameras : CameraSet
        Calibrated cameras (a camera missing from it raises naming it).
    method : {'paper', 'robust'}
        ``"paper"``: :func:`triangulate_points`; ``"robust"``:
        :func:`~fvvgraph.detector.triangulation.robust.triangulate_robust`.
    fps : float, optional
        Frame rate; defaults to the keypoints' own, else :data:`~fvvgraph.conventions.DEFAULT_FPS`.
    name : str, optional
        Clip name; defaults to the take's name.
    **options
        Passed to the method (``cutoff``, ``undistort`` for ``"paper"``).

    Returns
    -------
    clip : Clip
        Positions in metres; confidence is the mean confidence of the observations used (0 where
        missing); extras ``n_cameras (F, J)`` and ``reprojection_px (F, J)``.
    triangulation : Triangulation
    """
    if method not in METHODS:
        raise InputError(f"triangulation method: expected one of {list(METHODS)}, got {method!r}")
    cams = cameras.ordered(keypoints.camera_names)
    if method == "paper":
        tri = triangulate_points(keypoints.points, keypoints.confidence, cams, **options)
    else:
        tri = triangulate_robust(keypoints.points, keypoints.confidence, cams, **options)
    used = tri.used
    with np.errstate(invalid="ignore", divide="ignore"):
        conf = np.where(used, keypoints.confidence, 0.0).sum(axis=0) / used.sum(axis=0)
    conf = np.where(tri.valid, np.nan_to_num(conf), 0.0)
    clip = Clip(
        positions=tri.positions,
        confidence=conf,
        fps=float(fps or keypoints.fps or DEFAULT_FPS),
        name=name or keypoints.take,
        layout=keypoints.layout,
        extras={"n_cameras": tri.n_cameras, "reprojection_px": tri.reprojection_px},
        source=f"{keypoints.take}: {method} triangulation from {len(cams)} cameras",
    )
    return clip, tri
