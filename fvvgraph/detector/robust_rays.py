"""The rig as stacked arrays and the ray geometry of the robust triangulation.

Errors are measured along the ray: ``f * tan(angle)`` between the observed ray and the ray to the
point, which equals the undistorted pixel error at the image centre and stays within a few per cent
of it over a normal field of view — close enough to gate and score with, at a fraction of the cost
of a projection.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fvvgraph.detector.cameras import Camera

__all__ = ["Rig", "angular_error_sq", "dot_centers", "ray_errors_sq", "rays_from_pixels"]


@dataclass(frozen=True, eq=False)
class Rig:
    """A camera set as stacked arrays (the cameras-first order of the observations).

    Parameters
    ----------
    R : (C, 3, 3) float
        World→camera rotations.
    t : (C, 3) float, metres
        World→camera translations.
    K : (C, 3, 3) float
        Intrinsics, pixels.
    dist : (C, 5) float
        OpenCV distortion ``(k1, k2, p1, p2, k3)``.
    centers : (C, 3) float, metres
        Camera centres in the world.
    focal : (C,) float, pixels
        Geometric mean of ``fx`` and ``fy``: converts angles to pixels.
    image_size : (C,) float, pixels
        The larger image side (from ``Camera.size``, else twice the principal point).
    """

    R: np.ndarray
    t: np.ndarray
    K: np.ndarray
    dist: np.ndarray
    centers: np.ndarray
    focal: np.ndarray
    image_size: np.ndarray

    @classmethod
    def from_cameras(cls, cameras: Sequence[Camera]) -> Rig:
        """Stack ``cameras`` (in observation order)."""
        R = np.stack([cam.R for cam in cameras])
        K = np.stack([cam.K for cam in cameras])
        sizes = []
        for cam in cameras:
            side = max(cam.size) if max(cam.size) > 0 else 2.0 * max(cam.K[0, 2], cam.K[1, 2])
            sizes.append(float(side))
        return cls(
            R=R,
            t=np.stack([cam.t for cam in cameras]),
            K=K,
            dist=np.stack([cam.dist for cam in cameras]),
            centers=np.stack([cam.center for cam in cameras]),
            focal=np.sqrt(K[:, 0, 0] * K[:, 1, 1]),
            image_size=np.asarray(sizes),
        )

    @property
    def n_cameras(self) -> int:
        """Number of cameras C."""
        return int(self.R.shape[0])

    def project(self, points: np.ndarray, *, distort: bool = True) -> np.ndarray:
        """Project points into every camera with the full OpenCV model.

        Parameters
        ----------
        points : (N, 3) float, metres
        distort : bool
            Apply lens distortion.

        Returns
        -------
        (C, N, 2) float, pixels; NaN behind a camera.
        """
        cam = np.matmul(points, self.R.transpose(0, 2, 1)) + self.t[:, None, :]
        z = cam[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            x = cam[..., 0] / z
            y = cam[..., 1] / z
        if distort and np.any(self.dist != 0):
            k1, k2, p1, p2, k3 = (self.dist[:, i, None] for i in range(5))
            r2 = x * x + y * y
            radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
            xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
            yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
            x, y = xd, yd
        K = self.K
        u = K[:, 0, 0, None] * x + K[:, 0, 1, None] * y + K[:, 0, 2, None]
        v = K[:, 1, 1, None] * y + K[:, 1, 2, None]
        uv = np.stack([u, v], axis=-1)
        uv[~(z > 0)] = np.nan
        return uv


def rays_from_pixels(rig: Rig, cameras: Sequence[Camera], pixels: np.ndarray,
                     *, undistort: bool) -> np.ndarray:
    """Unit world ray directions of observed pixels.

    Parameters
    ----------
    rig : Rig
    cameras : sequence of Camera, length C
        The same cameras as ``rig`` (their iterative undistortion is used).
    pixels : (C, N, 2) float, pixels
        Observations; NaN where missing.
    undistort : bool
        Remove lens distortion first.

    Returns
    -------
    (C, N, 3) float: unit directions (NaN where the pixel is NaN).
    """
    if undistort and any(cam.has_distortion for cam in cameras):
        pixels = np.stack([
            cam.undistort_pixels(pixels[c]) if cam.has_distortion else pixels[c]
            for c, cam in enumerate(cameras)
        ])
    # A pinhole's K is upper triangular with last row (0, 0, 1), and so is its inverse:
    # ray = R^T K^-1 (u, v, 1), one (3, 3) matrix per camera applied component by component.
    Kinv = np.linalg.inv(rig.K)
    Kinv[:, 1, 0] = 0.0
    Kinv[:, 2] = (0.0, 0.0, 1.0)
    M = np.matmul(rig.R.transpose(0, 2, 1), Kinv)
    u, v = pixels[..., 0], pixels[..., 1]
    r = [M[:, i, 0, None] * u + M[:, i, 1, None] * v + M[:, i, 2, None] for i in range(3)]
    inv = 1.0 / np.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    return np.stack([r[0] * inv, r[1] * inv, r[2] * inv], axis=-1)


def angular_error_sq(points: np.ndarray, origins: np.ndarray, directions: np.ndarray,
                     focal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Squared ray error in pixels, ``(f * tan(angle))²``, and the distance to the camera.

    Parameters
    ----------
    points : (..., N, 3) float, metres
        Broadcast against the observations.
    origins : (C, 1 or N, 3) float, metres
        Camera centres.
    directions : (C, N, 3) float
        Unit observed rays.
    focal : (C, 1) float, pixels

    Returns
    -------
    err2 : (..., C, N) float, pixels²; ``inf`` for points behind the camera.
    distance : (..., C, N) float, metres.
    """
    v = points[..., None, :, :] - origins
    along = np.einsum("...cnx,cnx->...cn", v, directions)
    dist2 = np.einsum("...x,...x->...", v, v)
    perp2 = np.maximum(dist2 - along * along, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        err2 = focal * focal * perp2 / (along * along)
    err2 = np.where(along > 0, err2, np.inf)
    return err2, np.sqrt(dist2)


def dot_centers(directions: np.ndarray, centers: np.ndarray) -> np.ndarray:
    """``(C, N)``: each observation's ray ``directions (C, N, 3)`` dotted with its camera's centre
    ``centers (C, 3)`` (metres); a batched matrix product (einsum is slower here and holds the GIL).
    """
    return np.matmul(directions, centers[:, :, None])[..., 0]


def ray_errors_sq(points: np.ndarray, directions: np.ndarray, dir_dot_center: np.ndarray,
                  rig: Rig) -> tuple[np.ndarray, np.ndarray]:
    """:func:`angular_error_sq` of one point per observation column, about twice as fast.

    Parameters
    ----------
    points : (N, 3) float, metres
    directions : (C, N, 3) float
        Unit observed rays.
    dir_dot_center : (C, N) float, metres
        ``directions · rig.centers`` per observation (constant over iterations, so computed once).
    rig : Rig

    Returns
    -------
    err2 : (C, N) float, pixels²; ``inf`` behind the camera. distance : (C, N) float, metres.
    """
    # |X - o|² and d · (X - o) expanded, so that no (C, N, 3) difference is formed.
    along = (directions[..., 0] * points[:, 0] + directions[..., 1] * points[:, 1]
             + directions[..., 2] * points[:, 2] - dir_dot_center)
    o = rig.centers
    dist2 = np.maximum((points * points).sum(axis=1) - 2.0 * (o @ points.T)
                       + (o * o).sum(axis=1)[:, None], 0.0)
    perp2 = np.maximum(dist2 - along * along, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        err2 = (rig.focal ** 2)[:, None] * perp2 / (along * along)
    return np.where(along > 0, err2, np.inf), np.sqrt(dist2)
