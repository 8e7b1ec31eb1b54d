"""The paper's triangulation: per joint, the point closest to the camera rays.

Each 2D joint seen with confidence at least ``cutoff`` (the paper: 0.5) is a ray from its camera's
centre ``o`` along the unit direction ``d``. The 3D joint is the point with the least summed
squared distance to its rays, the solution of the normal equations::

    sum_c (I - d_c d_c^T) x = sum_c (I - d_c d_c^T) o_c

A joint seen by fewer than two cameras, or whose rays are (numerically) parallel, is NaN.

The work is vectorised over cameras, frames and joints, a block of frames at a time (so the
``(cameras, points)`` work arrays stay in cache), blocks shared among threads: the six distinct
entries of each 3x3 normal matrix are sums over cameras, and the system is solved in closed form
(adjugate over determinant), in float64 throughout. The reprojection error is one matrix product
per block.
"""

from __future__ import annotations

import importlib
import logging
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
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
#: Points (joints x frames) per processing block: keeps the (C, points) work arrays in cache.
_BLOCK_POINTS = 1024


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
    workers: int | None = None,
    progress: Callable[[int], None] | None = None,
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
    workers : int, optional
        Threads working on blocks of frames (default: up to 2, the cores of a small machine).
        The result is the same, bit for bit, for any number.
    progress : callable, optional
        Called with the number of frames just finished.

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
    n_workers = min(2, os.cpu_count() or 1) if workers is None else int(workers)
    if n_workers < 1:
        raise InputError(f"triangulate: 'workers' must be >= 1, got {workers!r}")
    C, n_frames, n_joints = pts.shape[:3]
    rig = _PaperRig.from_cameras(cams, undistort=undistort)
    positions = np.full((n_frames, n_joints, 3), np.nan)
    reproj = np.full((n_frames, n_joints), np.nan)
    n_cam = np.zeros((n_frames, n_joints), dtype=np.int64)
    used = np.zeros((C, n_frames, n_joints), dtype=bool)
    block = max(1, _BLOCK_POINTS // max(n_joints, 1))

    def run(start: int) -> int:
        frames = slice(start, min(n_frames, start + block))
        X, err, count, ok = _paper_block(pts[:, frames], conf[:, frames], rig, float(cutoff))
        positions[frames], reproj[frames] = X, err
        n_cam[frames], used[:, frames] = count, ok
        return frames.stop - frames.start

    # Blocks write disjoint frame ranges and each block's arithmetic depends on its own frames
    # only, so the result is the same whatever the number of threads (numpy releases the GIL).
    with ThreadPoolExecutor(max_workers=n_workers) as pool:
        for done in pool.map(run, range(0, n_frames, block)):
            if progress is not None:
                progress(done)
    log.debug("triangulated %d of %d joints", int((~np.isnan(positions[..., 0])).sum()),
              n_frames * n_joints)
    return Triangulation(positions, n_cam, reproj, used)


@dataclass(frozen=True, eq=False)
class _PaperRig:
    """The cameras as stacked arrays: what casting rays and projecting points need."""

    cameras: list[Camera]
    to_ray: np.ndarray  # (C, 3, 3): R^T K^-1, pixel (u, v, 1) -> world ray (not unit)
    centers: np.ndarray  # (C, 3) metres
    project_rows: np.ndarray  # (3C, 4): row i * C + c is row i of camera c's K [R | t] or [R | t]
    K: np.ndarray  # (C, 3, 3)
    dist: np.ndarray  # (C, 5)
    undistort: bool

    @classmethod
    def from_cameras(cls, cams: Sequence[Camera], *, undistort: bool) -> _PaperRig:
        R = np.stack([cam.R for cam in cams])
        K = np.stack([cam.K for cam in cams])
        distorted = undistort and any(cam.has_distortion for cam in cams)
        Rt = np.concatenate([R, np.stack([cam.t for cam in cams])[:, :, None]], axis=2)
        # Camera.project ignores K's last row (always (0, 0, 1) for a pinhole), and so do we.
        K_pinhole = K.copy()
        K_pinhole[:, 2] = (0.0, 0.0, 1.0)
        rows = Rt if distorted else np.matmul(K_pinhole, Rt)
        return cls(
            cameras=list(cams), to_ray=np.matmul(R.transpose(0, 2, 1), np.linalg.inv(K)),
            centers=np.stack([cam.center for cam in cams]),
            project_rows=rows.transpose(1, 0, 2).reshape(-1, 4), K=K,
            dist=np.stack([cam.dist for cam in cams]), undistort=distorted,
        )


def _paper_block(pts: np.ndarray, conf: np.ndarray, rig: _PaperRig,
                 cutoff: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Triangulate one block of frames: ``pts (C, Fb, J, 2)`` -> positions, error, count, used."""
    C, Fb, J = pts.shape[:3]
    n = Fb * J
    pix = pts.reshape(C, n, 2)
    used = (conf.reshape(C, n) >= cutoff) & np.isfinite(pix).all(axis=-1)
    used &= np.isfinite(conf.reshape(C, n))
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        if rig.undistort:
            pix_ray = np.stack([cam.undistort_pixels(np.where(used[c][:, None], pix[c], 0.0))
                                if cam.has_distortion else pix[c]
                                for c, cam in enumerate(rig.cameras)])
        else:
            pix_ray = pix
        u = np.where(used, pix_ray[..., 0], 0.0)
        v = np.where(used, pix_ray[..., 1], 0.0)
        M = rig.to_ray
        # Unit rays d = r / |r|: the normal matrix sum (I - d d^T) is built from r and 1 / |r|^2,
        # which saves normalising every ray.
        r = [M[:, i, 0, None] * u + M[:, i, 1, None] * v + M[:, i, 2, None] for i in range(3)]
        inv2 = np.where(used, 1.0 / (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]), 0.0)
        q = [ri * inv2 for ri in r]
        count = used.sum(axis=0)
        w = used.astype(np.float64)
        a00 = count - np.einsum("cn,cn->n", q[0], r[0])
        a11 = count - np.einsum("cn,cn->n", q[1], r[1])
        a22 = count - np.einsum("cn,cn->n", q[2], r[2])
        a01 = -np.einsum("cn,cn->n", q[0], r[1])
        a02 = -np.einsum("cn,cn->n", q[0], r[2])
        a12 = -np.einsum("cn,cn->n", q[1], r[2])
        o = rig.centers
        r_dot_o = r[0] * o[:, 0, None] + r[1] * o[:, 1, None] + r[2] * o[:, 2, None]
        origin_sum = w.T @ o  # (n, 3)
        b = [origin_sum[:, i] - np.einsum("cn,cn->n", q[i], r_dot_o) for i in range(3)]
        X = _solve_normal(a00, a01, a02, a11, a12, a22, b, count >= 2)
        err = _reprojection(X, pix, used, rig)
    return (X.reshape(Fb, J, 3), err.reshape(Fb, J), count.reshape(Fb, J),
            used.reshape(C, Fb, J))


def _solve_normal(a00: np.ndarray, a01: np.ndarray, a02: np.ndarray, a11: np.ndarray,
                  a12: np.ndarray, a22: np.ndarray, b: list[np.ndarray],
                  enough: np.ndarray) -> np.ndarray:
    """Solve the symmetric 3x3 normal equations in closed form; NaN where degenerate.

    Degenerate means smallest eigenvalue below ``_DEGENERATE_RATIO`` times the trace. For a
    positive semi-definite matrix ``det / m2 <= eig_min <= 3 det / m2`` (``m2`` the sum of its
    principal 2x2 minors), which settles almost every point without an eigen-decomposition;
    the few whose bounds straddle the threshold (or sit within round-off of it) get one.
    """
    c00, c11, c22 = a11 * a22 - a12 * a12, a00 * a22 - a02 * a02, a00 * a11 - a01 * a01
    c01, c02, c12 = a02 * a12 - a01 * a22, a01 * a12 - a02 * a11, a01 * a02 - a00 * a12
    det = a00 * c00 + a01 * c01 + a02 * c02
    trace = a00 + a11 + a22
    m2 = c00 + c11 + c22
    slack = 64 * np.finfo(np.float64).eps
    det_tol = slack * trace ** 3
    bound = _DEGENERATE_RATIO * trace
    ok = enough & (det - det_tol > bound * m2 * (1 + slack))
    unsure = enough & ~ok & ~(3 * (det + det_tol) < bound * m2 * (1 - slack))
    if unsure.any():
        sub = np.stack([np.stack([a00, a01, a02], -1), np.stack([a01, a11, a12], -1),
                        np.stack([a02, a12, a22], -1)], axis=-2)[unsure]
        decided = np.isfinite(sub).all(axis=(1, 2))
        eig_ok = np.zeros(len(sub), dtype=bool)
        if decided.any():
            eig_ok[decided] = np.linalg.eigvalsh(sub[decided])[:, 0] > bound[unsure][decided]
        ok[unsure] = eig_ok
    safe = np.where(ok, det, 1.0)
    X = np.stack([
        (c00 * b[0] + c01 * b[1] + c02 * b[2]) / safe,
        (c01 * b[0] + c11 * b[1] + c12 * b[2]) / safe,
        (c02 * b[0] + c12 * b[1] + c22 * b[2]) / safe,
    ], axis=-1)
    X[~ok] = np.nan
    return X


def _reprojection(X: np.ndarray, pix: np.ndarray, used: np.ndarray, rig: _PaperRig) -> np.ndarray:
    """Mean pixel distance between the used observations ``pix (C, n, 2)`` and ``X (n, 3)``."""
    C, n = used.shape
    have = np.isfinite(X[:, 0])
    X1 = np.ones((4, n))
    X1[:3] = np.where(have, X.T, 0.0)
    # One (3C, 4) @ (4, n) product projects every point into every camera: rows are the
    # cameras' projection matrices (pixels) or, with distortion, [R | t] (camera coordinates).
    h = (rig.project_rows @ X1).reshape(3, C, n)
    z = h[2]
    x, y = h[0] / z, h[1] / z
    if rig.undistort:
        k1, k2, p1, p2, k3 = (rig.dist[:, i, None] for i in range(5))
        r2 = x * x + y * y
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        x, y = (x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
                y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y)
        K = rig.K
        x, y = (K[:, 0, 0, None] * x + K[:, 0, 1, None] * y + K[:, 0, 2, None],
                K[:, 1, 0, None] * x + K[:, 1, 1, None] * y + K[:, 1, 2, None])
    du, dv = x - pix[..., 0], y - pix[..., 1]
    err = np.sqrt(du * du + dv * dv)
    take = used & have & (z > 0) & np.isfinite(err)
    count = take.sum(axis=0)
    total = np.where(take, err, 0.0).sum(axis=0)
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
