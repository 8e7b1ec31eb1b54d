"""Virtual camera rigs: inward-facing cameras on a cylinder, as in a volumetric capture studio.

The paper's studio has ~50 calibrated 2048x2048 RGB cameras in a cylinder around the performer
(Section 4.1). :func:`cylinder_rig` builds such a rig: camera ``k`` of ``N`` stands at azimuth
``2 pi k / N`` on a circle of ``radius`` metres, at height ``heights[k % len(heights)]`` (so
consecutive cameras alternate between the rings), and looks at ``target`` on the cylinder's
axis. All cameras share one pinhole intrinsic with a square ``size``-pixel sensor and the given
horizontal = vertical field of view, and have no lens distortion.

A real rig comes from a calibration file instead (:func:`load_rig`).
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from fvvgraph.cameras import Camera, CameraSet, look_at
from fvvgraph.errors import InputError

__all__ = [
    "DEFAULT_FOV_DEG",
    "DEFAULT_HEIGHTS",
    "DEFAULT_RADIUS",
    "DEFAULT_SENSOR_PX",
    "DEFAULT_TARGET",
    "apparent_height_px",
    "cylinder_rig",
    "load_rig",
    "look_at",
]

#: Square sensor side, pixels (the paper's cameras record 2048x2048 images).
DEFAULT_SENSOR_PX = 2048
#: Field of view, degrees: a 2048 px sensor behind a ~12 mm lens on a 2/3" chip, the order of a
#: volumetric studio's; wide enough that a 1.72 m performer anywhere within 1.25 m of the centre
#: stays in every camera's frame at :data:`DEFAULT_RADIUS`.
DEFAULT_FOV_DEG = 50.0
#: Radius of the camera cylinder, metres.
DEFAULT_RADIUS = 4.0
#: Heights of the camera rings, metres.
DEFAULT_HEIGHTS = (0.5, 1.5, 2.5)
#: Point every camera of a cylinder rig looks at, metres (the middle of a standing body).
DEFAULT_TARGET = (0.0, 0.9, 0.0)


def cylinder_rig(
    n_cameras: int = 50,
    *,
    radius: float = DEFAULT_RADIUS,
    heights: Sequence[float] = DEFAULT_HEIGHTS,
    size: int = DEFAULT_SENSOR_PX,
    fov_deg: float = DEFAULT_FOV_DEG,
    target: Sequence[float] = DEFAULT_TARGET,
    prefix: str = "cam",
) -> CameraSet:
    """Inward-facing cameras on a cylinder around the origin.

    Parameters
    ----------
    n_cameras : int
        Number of cameras N (>= 2).
    radius : float, metres
        Distance of every camera from the vertical axis.
    heights : sequence of float, metres
        Ring heights; camera ``k`` is at ``heights[k % len(heights)]``.
    size : int, pixels
        Side of the square sensor.
    fov_deg : float, degrees
        Horizontal (= vertical) field of view, in (0, 180).
    target : (3,) float, metres
        The point every camera looks at.
    prefix : str
        Cameras are named ``<prefix>01`` … (zero-padded to two digits or more).

    Returns
    -------
    CameraSet of N :class:`~fvvgraph.cameras.Camera`, in azimuth order.
    """
    if int(n_cameras) != n_cameras or n_cameras < 2:
        raise InputError(f"cylinder_rig: 'n_cameras' must be an integer >= 2, got {n_cameras!r}")
    if not (radius > 0):
        raise InputError(f"cylinder_rig: 'radius' must be > 0 metres, got {radius!r}")
    if not (0 < fov_deg < 180):
        raise InputError(f"cylinder_rig: 'fov_deg' must be in (0, 180) degrees, got {fov_deg!r}")
    if int(size) != size or size < 16:
        raise InputError(f"cylinder_rig: 'size' must be an integer >= 16 pixels, got {size!r}")
    rings = [float(h) for h in heights]
    if not rings:
        raise InputError("cylinder_rig: 'heights' must name at least one ring height")
    focal = (size / 2.0) / np.tan(np.radians(fov_deg) / 2.0)
    # OpenCV's pixel centres: (0, 0) is the centre of the top-left pixel.
    K = np.array([[focal, 0.0, (size - 1) / 2.0], [0.0, focal, (size - 1) / 2.0], [0.0, 0.0, 1.0]])
    aim = np.asarray(target, dtype=np.float64)
    digits = max(2, len(str(int(n_cameras))))
    cameras = []
    for k in range(int(n_cameras)):
        azimuth = 2.0 * np.pi * k / n_cameras
        center = np.array(
            [radius * np.sin(azimuth), rings[k % len(rings)], radius * np.cos(azimuth)]
        )
        R = look_at(center, aim)
        cameras.append(
            Camera(
                name=f"{prefix}{k + 1:0{digits}d}",
                K=K,
                R=R,
                t=-R @ center,
                dist=np.zeros(5),
                size=(int(size), int(size)),
            )
        )
    return CameraSet(cameras, source=f"cylinder rig ({n_cameras} cameras)")


def load_rig(path: str | os.PathLike[str]) -> CameraSet:
    """A real rig from a calibration file (a format :mod:`fvvgraph.io.calibration` reads)."""
    from fvvgraph.io.calibration import read_calibration

    return read_calibration(path)


def apparent_height_px(
    cameras: Sequence[Camera] | CameraSet, points: np.ndarray, height_m: float
) -> np.ndarray:
    """Apparent height in pixels of a ``height_m`` tall performer centred on ``points``.

    The pinhole estimate ``f_y * height / depth``, with depth the camera-space z of the
    point — robust to the pose (a performer lying down or jumping keeps its scale).

    Parameters
    ----------
    cameras : C cameras
    points : (..., 3) float, metres
        Performer centres (e.g. the centroid of the body per frame).
    height_m : float, metres

    Returns
    -------
    (C, ...) float, pixels; NaN where the point is behind a camera.
    """
    cams = list(cameras.values()) if isinstance(cameras, CameraSet) else list(cameras)
    pts = np.asarray(points, dtype=np.float64)
    out = np.empty((len(cams), *pts.shape[:-1]))
    for c, cam in enumerate(cams):
        depth = cam.to_camera(pts)[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            out[c] = np.where(depth > 0, cam.K[1, 1] * height_m / depth, np.nan)
    return out
