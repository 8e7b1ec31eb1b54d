"""Calibrated cameras (OpenCV pinhole model with distortion) and what they do to points.

Readers and writers of calibration files live in :mod:`fvvgraph.detector.calibration`.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from fvvgraph.conventions import normalise_camera_name
from fvvgraph.errors import InputError, input_error

__all__ = ["Camera", "CameraSet", "matrix_to_rodrigues", "rodrigues_to_matrix"]


def rodrigues_to_matrix(rvec: np.ndarray) -> np.ndarray:
    """``(3,)`` axis-angle (radians) → ``(3, 3)`` rotation matrix (OpenCV's ``Rodrigues``)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(np.asarray(rvec, dtype=np.float64)).as_matrix()


def matrix_to_rodrigues(R: np.ndarray) -> np.ndarray:
    """``(3, 3)`` rotation matrix → ``(3,)`` axis-angle (radians)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(np.asarray(R, dtype=np.float64)).as_rotvec()


@dataclass(frozen=True, eq=False)
class Camera:
    """One calibrated camera.

    Parameters
    ----------
    name : str
        Camera name as written in the calibration (matched with
        :func:`~fvvgraph.conventions.normalise_camera_name`).
    K : (3, 3) float
        Intrinsic matrix, pixels.
    R : (3, 3) float
        World→camera rotation.
    t : (3,) float, metres
        World→camera translation: ``x_cam = R @ x_world + t``.
    dist : (4,) or (5,) float
        OpenCV distortion ``(k1, k2, p1, p2[, k3])``; zeros for none.
    size : (width, height) int, pixels
        Image size.
    """

    name: str
    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    dist: np.ndarray = field(default_factory=lambda: np.zeros(5))
    size: tuple[int, int] = (0, 0)

    def __post_init__(self) -> None:
        where = f"camera '{self.name}'"
        K = np.asarray(self.K, dtype=np.float64)
        R = np.asarray(self.R, dtype=np.float64)
        t = np.asarray(self.t, dtype=np.float64).reshape(-1)
        dist = np.asarray(self.dist, dtype=np.float64).reshape(-1)
        if K.shape != (3, 3):
            raise input_error(
                where, f"must be 3x3, got {'x'.join(map(str, K.shape))}", field="'matrix'"
            )
        if R.shape != (3, 3):
            raise input_error(
                where, f"must be 3x3, got {'x'.join(map(str, R.shape))}", field="'rotation'"
            )
        if t.shape != (3,):
            raise input_error(where, f"must have 3 values, got {t.size}", field="'translation'")
        if dist.size not in (0, 4, 5, 8, 12, 14):
            raise input_error(
                where, f"must have 4 or 5 values, got {dist.size}", field="'distortions'"
            )
        if not (np.isfinite(K).all() and np.isfinite(R).all() and np.isfinite(t).all()):
            raise input_error(
                where, "contains non-finite values", field="'matrix/rotation/translation'"
            )
        if abs(np.linalg.det(R) - 1.0) > 1e-3:
            raise input_error(
                where, f"is not a rotation (det = {np.linalg.det(R):.4f})", field="'rotation'"
            )
        d5 = np.zeros(5)
        d5[: min(5, dist.size)] = dist[:5]
        for name, value in (("K", K), ("R", R), ("t", t), ("dist", d5)):
            value.flags.writeable = False
            object.__setattr__(self, name, value)
        object.__setattr__(self, "size", (int(self.size[0]), int(self.size[1])))

    @property
    def key(self) -> str:
        """The name used to match this camera with keypoint folders and videos."""
        return normalise_camera_name(self.name)

    @property
    def center(self) -> np.ndarray:
        """``(3,)`` camera centre in world coordinates, metres."""
        return -self.R.T @ self.t

    @property
    def projection(self) -> np.ndarray:
        """``(3, 4)`` projection matrix ``K [R | t]`` (ignores distortion)."""
        return self.K @ np.hstack([self.R, self.t[:, None]])

    @property
    def has_distortion(self) -> bool:
        """Whether any distortion coefficient is non-zero."""
        return bool(np.any(self.dist != 0))

    def project(self, points: np.ndarray, *, distort: bool = True) -> np.ndarray:
        """Project world points to pixels.

        Parameters
        ----------
        points : (..., 3) float, metres
        distort : bool
            Apply the lens distortion (as OpenCV's ``projectPoints``).

        Returns
        -------
        (..., 2) float, pixels. Points behind the camera come out NaN.
        """
        pts = np.asarray(points, dtype=np.float64)
        cam = pts @ self.R.T + self.t
        z = cam[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = cam[..., :2] / z[..., None]
        if distort and self.has_distortion:
            xy = self._distort_normalised(xy)
        uv = xy @ self.K[:2, :2].T + self.K[:2, 2]
        uv[z <= 0] = np.nan
        return uv

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """World points ``(..., 3)`` → camera coordinates ``(..., 3)``."""
        return np.asarray(points, dtype=np.float64) @ self.R.T + self.t

    def _distort_normalised(self, xy: np.ndarray) -> np.ndarray:
        k1, k2, p1, p2, k3 = self.dist
        x, y = xy[..., 0], xy[..., 1]
        r2 = x * x + y * y
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        return np.stack([xd, yd], axis=-1)

    def undistort_pixels(self, pixels: np.ndarray, iterations: int = 10) -> np.ndarray:
        """Remove lens distortion from pixel coordinates ``(..., 2)`` (iterative, as OpenCV).

        Returns ideal (undistorted) pixel coordinates under the same ``K``.
        """
        uv = np.asarray(pixels, dtype=np.float64)
        if not self.has_distortion:
            return uv.copy()
        Kinv = np.linalg.inv(self.K)
        xd = uv @ Kinv[:2, :2].T + Kinv[:2, 2]
        x = xd.copy()
        for _ in range(iterations):
            k1, k2, p1, p2, k3 = self.dist
            xx, yy = x[..., 0], x[..., 1]
            r2 = xx * xx + yy * yy
            radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
            dx = 2 * p1 * xx * yy + p2 * (r2 + 2 * xx * xx)
            dy = p1 * (r2 + 2 * yy * yy) + 2 * p2 * xx * yy
            x = np.stack([(xd[..., 0] - dx) / radial, (xd[..., 1] - dy) / radial], axis=-1)
        return x @ self.K[:2, :2].T + self.K[:2, 2]

    def rays(self, pixels: np.ndarray, *, undistort: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Back-project pixels ``(..., 2)`` to world rays.

        Returns
        -------
        origin : (3,) float, metres — the camera centre.
        directions : (..., 3) float — unit ray directions in world coordinates.
        """
        uv = self.undistort_pixels(pixels) if undistort else np.asarray(pixels, dtype=np.float64)
        Kinv = np.linalg.inv(self.K)
        homog = np.concatenate([uv, np.ones((*uv.shape[:-1], 1))], axis=-1)
        d_cam = homog @ Kinv.T
        d_world = d_cam @ self.R  # R.T @ d for each row
        d_world /= np.linalg.norm(d_world, axis=-1, keepdims=True)
        return self.center, d_world


class CameraSet(Mapping[str, Camera]):
    """Cameras of a rig, looked up by (normalised) name, in a fixed order.

    ``cams["cam1"]``, ``cams["cam_01"]`` and ``cams["CAM01"]`` find the same camera.
    """

    def __init__(self, cameras: Iterable[Camera], source: str = "calibration") -> None:
        self._cameras: list[Camera] = list(cameras)
        self.source = source
        self._by_key: dict[str, Camera] = {}
        for cam in self._cameras:
            if cam.key in self._by_key:
                raise InputError(
                    f"{source}: cameras '{self._by_key[cam.key].name}' and '{cam.name}' "
                    "have the same name once normalised"
                )
            self._by_key[cam.key] = cam
        if not self._cameras:
            raise InputError(f"{source}: no cameras found")

    def __getitem__(self, name: str) -> Camera:
        try:
            return self._by_key[normalise_camera_name(name)]
        except KeyError:
            raise InputError(
                f"{self.source}: no camera {name!r}; cameras are {self.names}"
            ) from None

    def __iter__(self) -> Iterator[str]:
        return iter(cam.name for cam in self._cameras)

    def __len__(self) -> int:
        return len(self._cameras)

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and normalise_camera_name(name) in self._by_key

    @property
    def names(self) -> list[str]:
        """Camera names, in calibration order."""
        return [cam.name for cam in self._cameras]

    def ordered(self, names: Sequence[str]) -> list[Camera]:
        """The cameras called ``names``, in that order (raises naming any that is missing)."""
        return [self[name] for name in names]
