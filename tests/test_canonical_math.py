"""Canonical arithmetic: accurate, and built only from correctly rounded operations."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from fvvgraph import canonical_math as cm


def test_cos_sin_within_an_ulp_of_numpy() -> None:
    x = np.random.default_rng(0).uniform(-60.0, 60.0, 100_000)
    cos, sin = cm.cos_sin(x)
    assert np.abs(cos - np.cos(x)).max() <= 2 * np.spacing(1.0)
    assert np.abs(sin - np.sin(x)).max() <= 2 * np.spacing(1.0)


def test_cos_sin_of_degrees_reduce_exactly() -> None:
    cos, sin = cm.cos_sin_degrees(np.array([0.0, 90.0, 180.0, -90.0, 450.0, 720.0]))
    assert cos.tolist() == [1.0, 0.0, -1.0, 0.0, 0.0, 1.0]
    assert sin.tolist() == [0.0, 1.0, 0.0, -1.0, 1.0, 0.0]
    d = np.random.default_rng(1).uniform(-1000.0, 1000.0, 10_000)
    cos, sin = cm.cos_sin_degrees(d)
    assert_allclose(cos, np.cos(np.radians(d)), atol=4e-15)
    assert_allclose(sin, np.sin(np.radians(d)), atol=4e-15)


def test_atan2_in_every_quadrant() -> None:
    rng = np.random.default_rng(2)
    y, x = rng.normal(size=20_000), rng.normal(size=20_000)
    got, want = cm.atan2(y, x), np.arctan2(y, x)
    assert (np.abs(got - want) <= 4 * np.spacing(np.abs(want))).all()
    assert cm.atan2(np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, -1.0])).tolist() == [
        0.0, np.pi / 2, np.pi]


def test_products_and_sums_in_their_documented_order() -> None:
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(50, 3, 3)), rng.normal(size=(50, 3, 3))
    got = cm.matmul3(a, b)
    want = (a[:, :, 0, None] * b[:, None, 0, :] + a[:, :, 1, None] * b[:, None, 1, :]) \
        + a[:, :, 2, None] * b[:, None, 2, :]
    np.testing.assert_array_equal(got, want)
    assert_allclose(got, a @ b, rtol=1e-13, atol=1e-15)
    rows = np.array([[1e16], [1.0], [-1e16]])
    assert cm.ordered_sum(rows).tolist() == [0.0]  # left to right: (1e16 + 1) - 1e16
    assert cm.norm3(np.array([3.0, 4.0, 12.0])) == 13.0
