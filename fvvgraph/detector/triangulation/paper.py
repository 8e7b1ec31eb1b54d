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

import logging
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from fvvgraph.cameras import Camera, CameraRig, distort_normalised
from fvvgraph.detector.triangulation.normal_equations import solve_normal_equations
from fvvgraph.detector.triangulation.result import Triangulation, check_inputs
from fvvgraph.errors import InputError

__all__ = ["triangulate_points"]

log = logging.getLogger(__name__)

#: Points (joints x frames) per processing block: keeps the (C, points) work arrays in cache.
_BLOCK_POINTS = 1024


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
    check_inputs(pts, conf, len(cams), float(cutoff))
    n_workers = min(2, os.cpu_count() or 1) if workers is None else int(workers)
    if n_workers < 1:
        raise InputError(f"triangulate: 'workers' must be >= 1, got {workers!r}")
    C, n_frames, n_joints = pts.shape[:3]
    rig = CameraRig.from_cameras(cams)
    distorted = bool(undistort and rig.has_distortion.any())
    # One (3C, 4) @ (4, n) product projects a block into every camera: the rows are each
    # camera's K [R | t] (pixels) or, with distortion, [R | t] (camera coordinates). K's last
    # row is taken as (0, 0, 1), as Camera.project does.
    Rt = np.concatenate([rig.R, rig.t[:, :, None]], axis=2)
    K_pinhole = rig.K.copy()
    K_pinhole[:, 2] = (0.0, 0.0, 1.0)
    rows = (Rt if distorted else np.matmul(K_pinhole, Rt)).transpose(1, 0, 2).reshape(-1, 4)
    positions = np.full((n_frames, n_joints, 3), np.nan)
    reproj = np.full((n_frames, n_joints), np.nan)
    n_cam = np.zeros((n_frames, n_joints), dtype=np.int64)
    used = np.zeros((C, n_frames, n_joints), dtype=bool)
    block = max(1, _BLOCK_POINTS // max(n_joints, 1))

    def run(start: int) -> int:
        frames = slice(start, min(n_frames, start + block))
        X, err, count, ok = _paper_block(pts[:, frames], conf[:, frames], rig, rows, distorted,
                                       float(cutoff))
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


def _paper_block(pts: np.ndarray, conf: np.ndarray, rig: CameraRig, rows: np.ndarray,
                 distorted: bool,
                 cutoff: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Triangulate one block of frames: ``pts (C, Fb, J, 2)`` -> positions, error, count, used.

    ``rows (3C, 4)`` projects into every camera; ``distorted``: undistort rays and distort the
    reprojection.
    """
    C, Fb, J = pts.shape[:3]
    n = Fb * J
    pix = pts.reshape(C, n, 2)
    used = (conf.reshape(C, n) >= cutoff) & np.isfinite(pix).all(axis=-1)
    used &= np.isfinite(conf.reshape(C, n))
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        pix_ray = rig.undistort_pixels(np.where(used[..., None], pix, 0.0)) if distorted else pix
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
        X, _ = solve_normal_equations(a00, a01, a02, a11, a12, a22, b, count >= 2)
        err = _reprojection(X, pix, used, rig, rows, distorted)
    return (X.reshape(Fb, J, 3), err.reshape(Fb, J), count.reshape(Fb, J),
            used.reshape(C, Fb, J))


def _reprojection(X: np.ndarray, pix: np.ndarray, used: np.ndarray, rig: CameraRig,
                  rows: np.ndarray, distorted: bool) -> np.ndarray:
    """Mean pixel distance between the used observations ``pix (C, n, 2)`` and ``X (n, 3)``."""
    C, n = used.shape
    have = np.isfinite(X[:, 0])
    X1 = np.ones((4, n))
    X1[:3] = np.where(have, X.T, 0.0)
    h = (rows @ X1).reshape(3, C, n)
    z = h[2]
    x, y = h[0] / z, h[1] / z
    if distorted:
        x, y = rig.to_pixels(*distort_normalised(x, y, rig.dist))
    du, dv = x - pix[..., 0], y - pix[..., 1]
    err = np.sqrt(du * du + dv * dv)
    take = used & have & (z > 0) & np.isfinite(err)
    count = take.sum(axis=0)
    total = np.where(take, err, 0.0).sum(axis=0)
    return np.where(count > 0, total / np.maximum(count, 1), np.nan)
