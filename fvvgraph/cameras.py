"""The camera model: calibrated OpenCV pinhole cameras with lens distortion, and their rays.

Everything that projects a point or casts a ray goes through this module: the calibration
readers, both triangulation methods, the virtual studio and the player. :class:`Camera` is one
camera; :class:`CameraSet` looks cameras up by name; :class:`CameraRig` stacks several as arrays
for vectorised work (``(C, ...)`` first). The distortion polynomial is written once
(:func:`distort_normalised`, inverted by :func:`undistort_normalised`).

Readers and writers of calibration files live in :mod:`fvvgraph.io.calibration`.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from fvvgraph.conventions import normalise_camera_name
from fvvgraph.errors import InputError, input_error

__all__ = [
    "Camera",
    "CameraRig",
    "CameraSet",
    "distort_normalised",
    "look_at",
    "matrix_to_rodrigues",
    "rodrigues_to_matrix",
    "undistort_normalised",
]

#: Fixed-point iterations of :func:`undistort_normalised` (as OpenCV's ``undistortPoints``).
UNDISTORT_ITERATIONS = 10


def _coefficients(dist: np.ndarray, ndim: int) -> list[np.ndarray]:
    """``dist (..., 5)`` as five arrays that broadcast against ``(..., *rest)`` of ``ndim`` dims."""
    d = np.asarray(dist, dtype=np.float64)
    shape = d.shape[:-1] + (1,) * (ndim - (d.ndim - 1))
    return [d[..., i].reshape(shape) for i in range(5)]


def distort_normalised(x: np.ndarray, y: np.ndarray,
                       dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Apply OpenCV's lens distortion to normalised image coordinates.

    Parameters
    ----------
    x, y : (..., N) float
        Ideal normalised coordinates ``X / Z``, ``Y / Z``.
    dist : (5,) or (C, 5) float
        ``(k1, k2, p1, p2, k3)``; with ``(C, 5)`` the leading axis of ``x`` and ``y`` is the
        camera.

    Returns
    -------
    xd, yd : float arrays shaped like ``x``.
    """
    k1, k2, p1, p2, k3 = _coefficients(dist, np.ndim(x))
    r2 = x * x + y * y
    radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    return (x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
            y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y)


def undistort_normalised(xd: np.ndarray, yd: np.ndarray, dist: np.ndarray,
                         iterations: int = UNDISTORT_ITERATIONS) -> tuple[np.ndarray, np.ndarray]:
    """Invert :func:`distort_normalised` by fixed-point iteration (as OpenCV).

    Same shapes as :func:`distort_normalised`; exact for zero distortion.
    """
    k1, k2, p1, p2, k3 = _coefficients(dist, np.ndim(xd))
    x, y = xd, yd
    for _ in range(iterations):
        r2 = x * x + y * y
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        dx = 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        dy = p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        x, y = (xd - dx) / radial, (yd - dy) / radial
    return x, y


def pinhole_inverse(K: np.ndarray) -> np.ndarray:
    """``K⁻¹`` of pinhole intrinsics ``(..., 3, 3)``, with its known zeros kept exactly zero.

    A pinhole's ``K`` is upper triangular with last row ``(0, 0, 1)``, and so is its inverse;
    the rays and projections here ignore ``K``'s last row, as OpenCV's ``projectPoints`` does.
    """
    Kinv = np.linalg.inv(np.asarray(K, dtype=np.float64))
    Kinv[..., 1, 0] = 0.0
    Kinv[..., 2, :] = (0.0, 0.0, 1.0)
    return Kinv


def rodrigues_to_matrix(rvec: np.ndarray) -> np.ndarray:
    """``(3,)`` axis-angle (radians) → ``(3, 3)`` rotation matrix (OpenCV's ``Rodrigues``)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(np.asarray(rvec, dtype=np.float64)).as_matrix()


def matrix_to_rodrigues(R: np.ndarray) -> np.ndarray:
    """``(3, 3)`` rotation matrix → ``(3,)`` axis-angle (radians)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(np.asarray(R, dtype=np.float64)).as_rotvec()


def look_at(center: np.ndarray, target: np.ndarray, up: np.ndarray | None = None) -> np.ndarray:
    """World→camera rotation of an OpenCV camera at ``center`` looking at ``target``.

    Parameters
    ----------
    center, target : (3,) float, metres
    up : (3,) float, optional
        World up (default +Y); the camera's image y axis points along ``-up`` projected.

    Returns
    -------
    (3, 3) float64 rotation ``R`` with rows the camera's x (right), y (down), z (forward) axes.
    """
    c = np.asarray(center, dtype=np.float64)
    z = np.asarray(target, dtype=np.float64) - c
    norm = np.linalg.norm(z)
    if norm == 0:
        raise InputError("look_at: 'target' must differ from 'center'")
    z /= norm
    u = np.array([0.0, 1.0, 0.0]) if up is None else np.asarray(up, dtype=np.float64)
    # x = down x forward, y = forward x x: right, down, forward, a right-handed OpenCV frame
    x = np.cross(-u, z)
    if np.linalg.norm(x) < 1e-9:
        raise InputError("look_at: the viewing direction is parallel to 'up'")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z])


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
            x, y = cam[..., 0] / z, cam[..., 1] / z
        if distort and self.has_distortion:
            x, y = distort_normalised(x, y, self.dist)
        uv = np.stack([x, y], axis=-1) @ self.K[:2, :2].T + self.K[:2, 2]
        uv[z <= 0] = np.nan
        return uv

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """World points ``(..., 3)`` → camera coordinates ``(..., 3)``."""
        return np.asarray(points, dtype=np.float64) @ self.R.T + self.t

    def undistort_pixels(self, pixels: np.ndarray,
                         iterations: int = UNDISTORT_ITERATIONS) -> np.ndarray:
        """Remove lens distortion from pixel coordinates ``(..., 2)`` (iterative, as OpenCV).

        Returns ideal (undistorted) pixel coordinates under the same ``K``.
        """
        uv = np.asarray(pixels, dtype=np.float64)
        if not self.has_distortion:
            return uv.copy()
        Kinv = pinhole_inverse(self.K)
        xd = uv @ Kinv[:2, :2].T + Kinv[:2, 2]
        x, y = undistort_normalised(xd[..., 0], xd[..., 1], self.dist, iterations)
        return np.stack([x, y], axis=-1) @ self.K[:2, :2].T + self.K[:2, 2]

    def rays(self, pixels: np.ndarray, *, undistort: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Back-project pixels ``(..., 2)`` to world rays.

        Returns
        -------
        origin : (3,) float, metres — the camera centre.
        directions : (..., 3) float — unit ray directions in world coordinates.
        """
        uv = self.undistort_pixels(pixels) if undistort else np.asarray(pixels, dtype=np.float64)
        Kinv = pinhole_inverse(self.K)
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


@dataclass(frozen=True, eq=False)
class CameraRig:
    """Several cameras as stacked arrays, in the cameras-first order of their observations.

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
    to_ray : (C, 3, 3) float
        ``Rᵀ K⁻¹``: pixel ``(u, v, 1)`` → world ray direction (not unit).
    """

    R: np.ndarray
    t: np.ndarray
    K: np.ndarray
    dist: np.ndarray
    centers: np.ndarray
    focal: np.ndarray
    image_size: np.ndarray
    to_ray: np.ndarray

    @classmethod
    def from_cameras(cls, cameras: Sequence[Camera]) -> CameraRig:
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
            to_ray=np.matmul(R.transpose(0, 2, 1), pinhole_inverse(K)),
        )

    @property
    def n_cameras(self) -> int:
        """Number of cameras C."""
        return int(self.R.shape[0])

    @property
    def has_distortion(self) -> np.ndarray:
        """``(C,) bool``: cameras with a non-zero distortion coefficient."""
        return np.asarray(np.any(self.dist != 0, axis=1))

    def to_pixels(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Normalised coordinates ``(C, N)`` → pixels through each camera's ``K``."""
        K = self.K
        return (K[:, 0, 0, None] * x + K[:, 0, 1, None] * y + K[:, 0, 2, None],
                K[:, 1, 1, None] * y + K[:, 1, 2, None])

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
        if distort and self.has_distortion.any():
            x, y = distort_normalised(x, y, self.dist)
        u, v = self.to_pixels(x, y)
        uv = np.stack([u, v], axis=-1)
        uv[~(z > 0)] = np.nan
        return uv

    def undistort_pixels(self, pixels: np.ndarray) -> np.ndarray:
        """Remove each camera's lens distortion from ``pixels (C, N, 2)`` (cameras without
        distortion are returned unchanged, bit for bit)."""
        px = np.asarray(pixels, dtype=np.float64)
        distorted = self.has_distortion
        if not distorted.any():
            return px.copy()
        Kinv = pinhole_inverse(self.K)
        xd = (Kinv[:, 0, 0, None] * px[..., 0] + Kinv[:, 0, 1, None] * px[..., 1]
              + Kinv[:, 0, 2, None])
        yd = Kinv[:, 1, 1, None] * px[..., 1] + Kinv[:, 1, 2, None]
        x, y = undistort_normalised(xd, yd, self.dist)
        u, v = self.to_pixels(x, y)
        return np.where(distorted[:, None, None], np.stack([u, v], axis=-1), px)

    def ray_directions(self, pixels: np.ndarray) -> list[np.ndarray]:
        """World ray directions (not unit) of ideal pixels ``(C, N, 2)``, as three ``(C, N)``."""
        M = self.to_ray
        u, v = pixels[..., 0], pixels[..., 1]
        return [M[:, i, 0, None] * u + M[:, i, 1, None] * v + M[:, i, 2, None] for i in range(3)]

    def rays(self, pixels: np.ndarray, *, undistort: bool) -> np.ndarray:
        """Unit world ray directions of observed pixels.

        Parameters
        ----------
        pixels : (C, N, 2) float, pixels
            Observations; NaN where missing.
        undistort : bool
            Remove lens distortion first.

        Returns
        -------
        (C, N, 3) float: unit directions (NaN where the pixel is NaN).
        """
        if undistort:
            pixels = self.undistort_pixels(pixels)
        r = self.ray_directions(pixels)
        inv = 1.0 / np.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
        return np.stack([r[0] * inv, r[1] * inv, r[2] * inv], axis=-1)
