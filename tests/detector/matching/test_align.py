"""Yaw-only Kabsch: sign convention, recovery of known transforms, missing joints."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from fvvgraph.detector.matching.align import apply_yaw, yaw_align, yaw_align_frames, yaw_matrix
from fvvgraph.errors import InputError


def test_positive_yaw_takes_x_towards_minus_z() -> None:
    # conventions.py: a yaw is counter-clockwise seen from above, taking +X towards -Z.
    moved = apply_yaw(np.array([[1.0, 0.0, 0.0]]), np.pi / 2, np.zeros(3))
    assert_allclose(moved, [[0.0, 0.0, -1.0]], atol=1e-15)
    assert_allclose(yaw_matrix(0.3) @ yaw_matrix(-0.3), np.eye(3), atol=1e-15)
    assert_allclose(np.linalg.det(yaw_matrix(1.1)), 1.0)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), yaw=st.floats(-3.1, 3.1),
       n_joints=st.integers(3, 30), translation=st.sampled_from(["centroid", "floor"]))
def test_recovers_a_known_transform(seed: int, yaw: float, n_joints: int,
                                    translation: str) -> None:
    rng = np.random.default_rng(seed)
    b = rng.normal(size=(n_joints, 3)) + rng.normal(size=3) * 5
    offset = rng.normal(size=3) * 3
    if translation == "floor":
        offset[1] = 0.0
    a = apply_yaw(b, yaw, offset)
    got_yaw, got_offset = yaw_align(a, b, translation=translation)
    assert_allclose(np.angle(np.exp(1j * (got_yaw - yaw))), 0.0, atol=1e-9)
    assert_allclose(got_offset, offset, atol=1e-9)
    assert_allclose(apply_yaw(b, got_yaw, got_offset), a, atol=1e-9)


def test_floor_keeps_height_and_centroid_moves_it(rng: np.random.Generator) -> None:
    b = rng.normal(size=(10, 3))
    a = apply_yaw(b, 0.7, np.array([1.0, 0.5, -2.0]))
    _, floor = yaw_align(a, b, translation="floor")
    _, centroid = yaw_align(a, b, translation="centroid")
    assert floor[1] == 0.0
    assert_allclose(centroid, [1.0, 0.5, -2.0], atol=1e-12)
    assert_allclose(floor[[0, 2]], centroid[[0, 2]], atol=1e-12)


def test_is_least_squares_over_yaw(rng: np.random.Generator) -> None:
    # With noise there is no exact answer: the closed form must beat every sampled yaw.
    b = rng.normal(size=(15, 3))
    a = apply_yaw(b, -1.2, np.array([0.3, 0.0, 0.1])) + rng.normal(size=(15, 3)) * 0.2
    yaw, offset = yaw_align(a, b)
    best = np.sum((a - apply_yaw(b, yaw, offset)) ** 2)
    for trial in np.linspace(-np.pi, np.pi, 721):
        moved = apply_yaw(b, trial, np.zeros(3))
        t = a.mean(axis=0) - moved.mean(axis=0)
        assert best <= np.sum((a - moved - t) ** 2) + 1e-12


def test_missing_joints_are_left_out(rng: np.random.Generator) -> None:
    b = rng.normal(size=(12, 3))
    a = apply_yaw(b, 0.4, np.array([2.0, 0.0, 1.0]))
    a_holes, b_holes = a.copy(), b.copy()
    a_holes[3] = np.nan
    b_holes[7, 1] = np.nan
    a_holes[5] += 100.0  # an outlier on a joint missing in b is never seen
    b_holes[5] = np.nan
    yaw, offset = yaw_align(a_holes, b_holes)
    assert_allclose(yaw, 0.4, atol=1e-12)
    assert_allclose(offset, [2.0, 0.0, 1.0], atol=1e-12)


def test_batched_and_broadcast(rng: np.random.Generator) -> None:
    b = rng.normal(size=(4, 8, 3))
    yaws = np.array([0.1, -0.5, 2.0, 3.0])
    offsets = rng.normal(size=(4, 3))
    a = apply_yaw(b, yaws, offsets)
    got_yaw, got_offset = yaw_align(a, b)
    assert got_yaw.shape == (4,) and got_offset.shape == (4, 3)
    assert_allclose(got_yaw, yaws, atol=1e-12)
    assert_allclose(got_offset, offsets, atol=1e-12)
    one_yaw, _ = yaw_align(a, b[0])  # b broadcast against every frame of a
    assert one_yaw.shape == (4,)


def test_weights_select_joints(rng: np.random.Generator) -> None:
    b = rng.normal(size=(6, 3))
    a = apply_yaw(b, 1.0, np.zeros(3))
    a[4:] = rng.normal(size=(2, 3))  # two bad joints, weighted out
    yaw, _ = yaw_align(a, b, weights=np.array([1, 1, 1, 1, 0, 0.0]))
    assert_allclose(yaw, 1.0, atol=1e-12)


def test_no_common_joint_is_nan() -> None:
    a = np.full((5, 3), np.nan)
    yaw, offset = yaw_align(a, np.zeros((5, 3)))
    assert np.isnan(yaw) and np.isnan(offset).all()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"translation": "full"}, "expected one of \\['centroid', 'floor'\\]"),
        ({"weights": np.array([1.0, -1.0, 1.0])}, "non-negative"),
    ],
    ids=["bad-translation", "negative-weight"],
)
def test_bad_options_raise(kwargs: dict, message: str) -> None:
    with pytest.raises(InputError, match=message):
        yaw_align(np.zeros((3, 3)), np.zeros((3, 3)), **kwargs)


def test_bad_shape_raises() -> None:
    with pytest.raises(InputError, match=r"\(\.\.\., J, 3\)"):
        yaw_align(np.zeros((3, 2)), np.zeros((3, 2)))


@pytest.mark.parametrize("translation", ["centroid", "floor"])
@pytest.mark.parametrize("n_pairs", [1, 9, 5000])
def test_frames_of_two_clips_give_the_same_bits(rng: np.random.Generator, translation: str,
                                               n_pairs: int) -> None:
    """yaw_align_frames centres each complete frame once; the general path (weights given,
    so that it cannot take the complete-frame shortcut either) must agree bit for bit."""
    a = rng.normal(size=(300, 22, 3)) + np.array([0.0, 1.0, 0.0])
    b = rng.normal(size=(200, 22, 3)) * 0.5
    b[rng.random(b.shape[:2]) < 0.002] = np.nan  # some frames go through the general path
    ii, jj = rng.integers(0, 300, n_pairs), rng.integers(0, 200, n_pairs)
    yaw, offset = yaw_align_frames(a, b, ii, jj, translation=translation)
    ref_yaw, ref_offset = yaw_align(a[ii], b[jj], translation=translation,
                                    weights=np.ones(22))
    np.testing.assert_array_equal(yaw, ref_yaw)
    np.testing.assert_array_equal(offset, ref_offset)
    np.testing.assert_array_equal(yaw_align(a[ii], b[jj], translation=translation)[0], ref_yaw)
