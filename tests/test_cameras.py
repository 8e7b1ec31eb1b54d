"""The camera model: one distortion polynomial, one look-at, a stacked rig that agrees with its
cameras one by one."""

from __future__ import annotations

import numpy as np
import pytest

from fvvgraph.cameras import (
    Camera,
    CameraRig,
    distort_normalised,
    look_at,
    undistort_normalised,
)
from fvvgraph.errors import InputError


def _cameras(rng: np.random.Generator, n: int = 4) -> list[Camera]:
    cams = []
    for c in range(n):
        angle = 2 * np.pi * c / n
        centre = np.array([3 * np.sin(angle), 1.5, 3 * np.cos(angle)])
        R = look_at(centre, np.array([0.0, 1.0, 0.0]))
        K = np.array([[900.0 + 50 * c, 0.0, 640.0], [0.0, 910.0, 360.0], [0.0, 0.0, 1.0]])
        dist = rng.normal(0, 0.05, 5) if c % 2 else np.zeros(5)
        cams.append(Camera(f"cam{c}", K, R, -R @ centre, dist, (1280, 720)))
    return cams


def test_look_at_is_an_upright_opencv_camera() -> None:
    """x right, y down, z forward: seen from +Z, a point to the world's +X is to the image's
    right and a point above the target is higher in the image (smaller v)."""
    centre, target = np.array([0.0, 1.0, 5.0]), np.array([0.0, 1.0, 0.0])
    R = look_at(centre, target)
    np.testing.assert_allclose(R, np.diag([1.0, -1.0, -1.0]), atol=1e-15)
    assert np.isclose(np.linalg.det(R), 1.0)
    cam = Camera("c", np.array([[800.0, 0, 320], [0, 800, 240], [0, 0, 1]]), R, -R @ centre)
    offsets = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.0, 0.5, 0.0]])
    middle, right, above = cam.project(target + offsets)
    assert right[0] > middle[0] and np.isclose(right[1], middle[1])
    assert above[1] < middle[1] and np.isclose(above[0], middle[0])
    with pytest.raises(InputError, match="parallel to 'up'"):
        look_at(centre, centre - np.array([0.0, 1.0, 0.0]))


def test_undistortion_inverts_distortion() -> None:
    rng = np.random.default_rng(3)
    dist = np.array([-0.2, 0.05, 0.001, -0.002, 0.01])
    x, y = rng.uniform(-0.5, 0.5, (2, 200))
    xd, yd = distort_normalised(x, y, dist)
    xu, yu = undistort_normalised(xd, yd, dist, iterations=30)
    np.testing.assert_allclose(np.stack([xu, yu]), np.stack([x, y]), atol=1e-9)
    np.testing.assert_array_equal(distort_normalised(x, y, np.zeros(5)), (x, y))


def test_the_stacked_rig_agrees_with_each_camera() -> None:
    rng = np.random.default_rng(7)
    cams = _cameras(rng)
    rig = CameraRig.from_cameras(cams)
    points = rng.normal([0.0, 1.0, 0.0], 0.4, (50, 3))
    stacked = rig.project(points)
    for c, cam in enumerate(cams):
        np.testing.assert_allclose(stacked[c], cam.project(points), rtol=0, atol=1e-9)
    pixels = stacked
    undistorted = rig.undistort_pixels(pixels)
    for c, cam in enumerate(cams):
        np.testing.assert_allclose(undistorted[c], cam.undistort_pixels(pixels[c]), atol=1e-9)
    # the rays of the observed pixels pass through the points
    rays = rig.rays(pixels, undistort=True)
    to_point = points[None] - rig.centers[:, None]
    to_point /= np.linalg.norm(to_point, axis=-1, keepdims=True)
    np.testing.assert_allclose(rays, to_point, atol=1e-7)
