"""The ray geometry of the robust triangulation (the rig itself is
:class:`~fvvgraph.cameras.CameraRig`).

Errors are measured along the ray: ``f * tan(angle)`` between the observed ray and the ray to the
point, which equals the undistorted pixel error at the image centre and stays within a few per cent
of it over a normal field of view — close enough to gate and score with, at a fraction of the cost
of a projection.
"""

from __future__ import annotations

import numpy as np

from fvvgraph.cameras import CameraRig

__all__ = ["angular_error_sq", "dot_centers", "ray_errors_sq"]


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
                  rig: CameraRig) -> tuple[np.ndarray, np.ndarray]:
    """:func:`angular_error_sq` of one point per observation column, about twice as fast.

    Parameters
    ----------
    points : (N, 3) float, metres
    directions : (C, N, 3) float
        Unit observed rays.
    dir_dot_center : (C, N) float, metres
        ``directions · rig.centers`` per observation (constant over iterations, so computed once).
    rig : CameraRig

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
