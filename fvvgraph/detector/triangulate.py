"""The paper's triangulation: per joint, the point closest to the camera rays.

Each 2D joint seen with confidence at least ``cutoff`` (the paper: 0.5) is a ray from its camera's
centre ``o`` along the unit direction ``d``. The 3D joint is the point with the least summed
squared distance to its rays, the solution of the normal equations::

    sum_c (I - d_c d_c^T) x = sum_c (I - d_c d_c^T) o_c

A joint seen by fewer than two cameras, or whose rays are (numerically) parallel, is NaN. The work
is vectorised over frames and joints; the only Python loop is over cameras.
"""

from __future__ import annotations

import importlib
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.conventions import DEFAULT_FPS
from fvvgraph.detector.cameras import Camera, CameraSet
from fvvgraph.detector.keypoints import MultiViewKeypoints
from fvvgraph.errors import InputError

__all__ = ["METHODS", "Triangulation", "triangulate_keypoints", "triangulate_points"]

log = logging.getLogger(__name__)

#: Triangulation methods of :func:`triangulate_keypoints` (``"robust"`` needs
#: :mod:`fvvgraph.detector.robust`).
METHODS = ("paper", "robust")

# Rays whose normal matrix has its smallest eigenvalue below this fraction of its trace are
# treated as parallel: for two rays at angle theta that eigenvalue is 1 - cos(theta), so this
# refuses pairs closer than ~1e-5 rad, where pixel noise would be amplified ~1e5 times.
_DEGENERATE_RATIO = 1e-10


@dataclass(frozen=True, eq=False)
class Triangulation:
    """3D joints triangulated from several cameras, with per-joint diagnostics.

    Parameters
    ----------
    positions : (F, J, 3) float64, metres
        NaN where not triangulated.
    n_cameras : (F, J) int
        Cameras (rays) used for each joint, whether or not they gave a point.
    reprojection_px : (F, J) float64, pixels
        Mean reprojection error over the cameras used; NaN where no point.
    used : (C, F, J) bool
        Which observations were used.
    """

    positions: np.ndarray
    n_cameras: np.ndarray
    reprojection_px: np.ndarray
    used: np.ndarray

    def __post_init__(self) -> None:
        pos = np.asarray(self.positions, dtype=np.float64)
        if pos.ndim != 3 or pos.shape[2] != 3:
            raise InputError(f"Triangulation: 'positions' must be (F, J, 3), got {pos.shape}")
        n_cam = np.asarray(self.n_cameras).astype(np.int64)
        reproj = np.asarray(self.reprojection_px, dtype=np.float64)
        used = np.asarray(self.used, dtype=bool)
        for name, arr in (("n_cameras", n_cam), ("reprojection_px", reproj)):
            if arr.shape != pos.shape[:2]:
                raise InputError(
                    f"Triangulation: {name!r} must be {pos.shape[:2]}, got {arr.shape}"
                )
        if used.ndim != 3 or used.shape[1:] != pos.shape[:2]:
            raise InputError(
                f"Triangulation: 'used' must be (C, {pos.shape[0]}, {pos.shape[1]}), "
                f"got {used.shape}"
            )
        for name, arr in (("positions", pos), ("n_cameras", n_cam),
                          ("reprojection_px", reproj), ("used", used)):
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)

    @property
    def valid(self) -> np.ndarray:
        """``(F, J) bool``: joints with a position."""
        return ~np.isnan(self.positions[..., 0])

    def failures(self) -> dict[str, int]:
        """Why joints are missing: ``{"too_few_cameras": n, "degenerate_rays": m}``."""
        missing = ~self.valid
        few = missing & (self.n_cameras < 2)
        return {
            "too_few_cameras": int(few.sum()),
            "degenerate_rays": int((missing & ~few).sum()),
        }


def _check_inputs(points: np.ndarray, confidence: np.ndarray, n_cameras: int,
                  cutoff: float) -> None:
    if points.ndim != 4 or points.shape[3] != 2:
        raise InputError(f"triangulate: 'points' must be (C, F, J, 2) pixels, got {points.shape}")
    if confidence.shape != points.shape[:3]:
        raise InputError(
            f"triangulate: 'confidence' must be (C, F, J) = {points.shape[:3]}, "
            f"got {confidence.shape}"
        )
    if n_cameras != points.shape[0]:
        raise InputError(
            f"triangulate: {points.shape[0]} views of points but {n_cameras} cameras"
        )
    if not (0.0 <= cutoff <= 1.0):
        raise InputError(f"triangulate: 'cutoff' must be in [0, 1], got {cutoff!r}")


def triangulate_points(
    points: np.ndarray,
    confidence: np.ndarray,
    cameras: Sequence[Camera],
    *,
    cutoff: float = 0.5,
    undistort: bool = False,
) -> Triangulation:
    """Least-squares ray intersection per joint and frame (the paper's triangulation).

    Parameters
    ----------
    points : (C, F, J, 2) float, pixels
        2D joints per camera; NaN where missing.
    confidence : (C, F, J) float in [0, 1]
        Detector confidence; observations below ``cutoff`` are ignored.
    cameras : sequence of Camera, length C
        The cameras, in the order of the first axis of ``points``.
    cutoff : float
        Confidence below which a 2D joint is ignored (the paper: 0.5).
    undistort : bool
        Remove lens distortion from the pixels before casting rays (the paper's pipeline does
        not). The reprojection error uses the same camera model as the rays.

    Returns
    -------
    Triangulation
        Joints seen by fewer than two cameras or with parallel rays are NaN; no warning is
        raised for them (see :meth:`Triangulation.failures`).
    """
    pts = np.asarray(points, dtype=np.float64)
    conf = np.asarray(confidence, dtype=np.float64)
    cams = list(cameras)
    _check_inputs(pts, conf, len(cams), float(cutoff))
    n_frames, n_joints = pts.shape[1:3]
    used = (conf >= cutoff) & np.isfinite(pts).all(axis=-1) & np.isfinite(conf)

    normal = np.zeros((n_frames, n_joints, 3, 3))
    rhs = np.zeros((n_frames, n_joints, 3))
    eye = np.eye(3)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        for c, cam in enumerate(cams):
            origin, d = cam.rays(np.where(used[c][..., None], pts[c], 0.0), undistort=undistort)
            w = used[c].astype(np.float64)
            d = np.where(used[c][..., None], d, 0.0)
            normal += w[..., None, None] * eye - d[..., :, None] * d[..., None, :]
            rhs += w[..., None] * origin - d * (d @ origin)[..., None]
        n_cam = used.sum(axis=0)
        positions = np.full((n_frames, n_joints, 3), np.nan)
        enough = n_cam >= 2
        if enough.any():
            sub = normal[enough]
            eig_min = np.linalg.eigvalsh(sub)[:, 0]
            ok = eig_min > _DEGENERATE_RATIO * np.trace(sub, axis1=1, axis2=2)
            solved = np.full((sub.shape[0], 3), np.nan)
            if ok.any():
                solved[ok] = np.linalg.solve(sub[ok], rhs[enough][ok][..., None])[..., 0]
            positions[enough] = solved
        reproj = _reprojection(positions, pts, used, cams, distort=undistort)
    log.debug("triangulated %d of %d joints", int((~np.isnan(positions[..., 0])).sum()),
              n_frames * n_joints)
    return Triangulation(positions, n_cam, reproj, used)


def _reprojection(positions: np.ndarray, pts: np.ndarray, used: np.ndarray,
                  cams: Sequence[Camera], *, distort: bool) -> np.ndarray:
    """Mean pixel distance between the used observations and the projected 3D joints."""
    total = np.zeros(positions.shape[:2])
    count = np.zeros(positions.shape[:2])
    have = ~np.isnan(positions[..., 0])
    for c, cam in enumerate(cams):
        uv = cam.project(positions, distort=distort)
        err = np.linalg.norm(uv - pts[c], axis=-1)
        take = used[c] & have & np.isfinite(err)
        total += np.where(take, err, 0.0)
        count += take
    return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def _robust(points: np.ndarray, confidence: np.ndarray, cameras: Sequence[Camera],
            **options: Any) -> Triangulation:
    try:
        module = importlib.import_module("fvvgraph.detector.robust")
    except ModuleNotFoundError as exc:
        if exc.name != "fvvgraph.detector.robust":
            raise
        raise InputError(
            "triangulation method 'robust' is not available in this build; "
            "available methods: ['paper']"
        ) from None
    result: Triangulation = module.triangulate_robust(points, confidence, cameras, **options)
    return result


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
        ``fvvgraph.detector.robust.triangulate_robust``.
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
        tri = _robust(keypoints.points, keypoints.confidence, cams, **options)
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
