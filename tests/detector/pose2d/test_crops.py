"""Crops and the affine maps between full images and model inputs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from fvvgraph.detector.pose2d.crops import Crop, crop_around_points, full_image_crop, warp_crop


@settings(max_examples=60, deadline=None)
@given(
    cx=st.floats(-500, 1500), cy=st.floats(-500, 2000), w=st.floats(10, 3000),
    h=st.floats(10, 3000), angle=st.floats(-np.pi, np.pi),
)
def test_maps_are_inverse(cx: float, cy: float, w: float, h: float, angle: float) -> None:
    crop = Crop((cx, cy), w, h, angle)
    pts = np.random.default_rng(1).uniform(-100, 500, (7, 2))
    back = crop.points_to_image(pts, (432, 368))
    fwd = crop.to_input((432, 368))
    assert_allclose(back @ fwd[:, :2].T + fwd[:, 2], pts, atol=1e-6)


def test_crop_centre_and_up_direction() -> None:
    # The crop centre lands on the input centre; the crop's up (rotated clockwise) is input up.
    crop = Crop((100.0, 200.0), 50.0, 50.0, np.pi / 2)
    M = crop.to_input((256, 256))
    assert_allclose(M[:, :2] @ [100.0, 200.0] + M[:, 2], [127.5, 127.5])
    up = M[:, :2] @ np.array([1.0, 0.0])  # rotated a quarter turn clockwise, "up" points +x
    assert_allclose(up / np.linalg.norm(up), [0.0, -1.0], atol=1e-12)


@pytest.mark.parametrize("size", [(1080, 1920), (1920, 1080), (432, 368)], ids=["portrait",
                                                                           "landscape", "exact"])
def test_full_image_crop_holds_the_image(size: tuple[int, int]) -> None:
    crop = full_image_crop(size, 432 / 368)
    assert crop.width / crop.height == pytest.approx(432 / 368)
    assert crop.width >= size[0] - 1e-9 and crop.height >= size[1] - 1e-9
    corners = np.array([[0, 0], [size[0] - 1, size[1] - 1]], dtype=float)
    inside = corners @ crop.to_input((432, 368))[:, :2].T + crop.to_input((432, 368))[:, 2]
    assert (inside >= -0.5 - 1e-9).all() and (inside <= [431.5, 367.5]).all()


def test_crop_around_points_needs_two_points() -> None:
    pts = np.array([[10.0, 10.0], [np.nan, np.nan], [30.0, 50.0]])
    assert crop_around_points(pts, np.array([1.0, 1.0, 0.0]), 1.0) is None
    crop = crop_around_points(pts, np.array([1.0, 1.0, 1.0]), 0.5, margin=0.0, min_size=1.0)
    assert crop is not None
    assert crop.center == (20.0, 30.0)
    assert (crop.width, crop.height) == pytest.approx((20.0, 40.0))


def _ramp(h: int, w: int) -> np.ndarray:
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    return np.stack([x, y, x + y], axis=-1)


@pytest.mark.parametrize("angle", [0.0, 0.3], ids=["axis-aligned", "rotated"])
def test_warp_samples_a_linear_image_exactly(angle: float) -> None:
    # Bilinear interpolation reproduces a linear image at any sub-pixel position.
    image = _ramp(120, 160)
    crop = Crop((80.3, 60.7), 40.0, 30.0, angle)
    out = warp_crop(image, crop, (20, 15))
    grid = np.stack(np.meshgrid(np.arange(20.0), np.arange(15.0)), axis=-1)
    src = crop.points_to_image(grid, (20, 15))
    assert_allclose(out[..., 0], src[..., 0], atol=1e-3)
    assert_allclose(out[..., 1], src[..., 1], atol=1e-3)


def test_warp_shrink_filters_and_keeps_geometry() -> None:
    # A strong shrink box-filters first; a linear image stays linear, so geometry is kept.
    image = _ramp(800, 600)
    crop = Crop((299.5, 399.5), 600.0, 800.0)
    out = warp_crop(image, crop, (60, 80))  # 10x smaller: filtered by 5, then bilinear
    grid = np.stack(np.meshgrid(np.arange(60.0), np.arange(80.0)), axis=-1)
    src = crop.points_to_image(grid, (60, 80))
    inner = (slice(2, -2), slice(2, -2))
    assert_allclose(out[..., 0][inner], src[..., 0][inner], atol=0.05)
    assert_allclose(out[..., 1][inner], src[..., 1][inner], atol=0.05)


def test_warp_outside_is_black_and_uint8_works() -> None:
    image = np.full((50, 50, 3), 200, dtype=np.uint8)
    out = warp_crop(image, Crop((0.0, 24.5), 50.0, 50.0), (50, 50))
    assert out.dtype == np.float32
    assert_allclose(out[:, :20], 0.0)
    assert_allclose(out[:, 30:], 200.0)
    assert_allclose(warp_crop(image, Crop((500.0, 500.0), 10.0, 10.0), (8, 8)), 0.0)


def test_small_people_get_a_minimum_crop() -> None:
    pts = np.array([[10.0, 10.0], [12.0, 14.0]])
    crop = crop_around_points(pts, np.ones(2), 2.0)
    assert crop is not None and (crop.width, crop.height) == (128.0, 64.0)
