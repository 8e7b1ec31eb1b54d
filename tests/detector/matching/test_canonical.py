"""Canonical scores: within the fast paths' tolerance of them, the same bits in any batch."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from fvvgraph.detector.matching.align import yaw_align
from fvvgraph.detector.matching.canonical import (
    CanonicalScorer,
    canonical_atan2,
    canonical_transforms,
    centre_frames,
    frame_extent,
    score_tolerance,
)
from fvvgraph.detector.matching.distance import frame_distances, prepare_frames
from fvvgraph.detector.matching.engine.exact import ExactScorer
from fvvgraph.detector.matching.engine.features import frame_features
from fvvgraph.detector.matching.temporal import temporal_filter


def _case(seed: int, fa: int, fb: int, missing: float) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(fa, 22, 3)), rng.normal(size=(fb, 22, 3))
    for x in (a, b):
        x[rng.random(x.shape[:2]) < missing] = np.nan
    return a, b


def _scorer(a: np.ndarray, b: np.ndarray, alignment: str) -> CanonicalScorer:
    ca, va = prepare_frames(a, alignment)
    cb, vb = (ca, va) if b is a else prepare_frames(b, alignment)
    return CanonicalScorer(ca, va, cb, vb, floor=alignment == "floor", rescale=True)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), fa=st.integers(1, 120), fb=st.integers(1, 120),
       missing=st.sampled_from([0.0, 0.05, 0.6]), same=st.booleans(),
       alignment=st.sampled_from(["centroid", "floor"]), window=st.integers(0, 3))
def test_within_tolerance_of_the_direct_path(seed: int, fa: int, fb: int, missing: float,
                                             same: bool, alignment: str, window: int) -> None:
    a, b = _case(seed, fa, fb, missing)
    b = a if same else b
    if np.isnan(a).all() or np.isnan(b).all():
        return
    static = frame_distances(a, b, alignment=alignment)
    scorer = _scorer(a, b, alignment)
    rng = np.random.default_rng(seed)
    ii = rng.integers(0, static.shape[0], 300)
    jj = rng.integers(0, static.shape[1], 300)
    coords_a, coords_b = scorer.coords_a, scorer.coords_b
    tol = score_tolerance(frame_extent(coords_a), frame_extent(coords_b), 22,
                          bool(np.isnan(a).any() or np.isnan(b).any()))
    got = scorer.static(ii, jj)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(static[ii, jj]))
    assert np.nanmax(np.abs(got - static[ii, jj]), initial=0.0) <= tol
    filtered = temporal_filter(static, window)[ii, jj]
    got = scorer.filtered(ii, jj, window)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(filtered))
    assert np.nanmax(np.abs(got - filtered), initial=0.0) <= tol


def test_a_cell_gives_the_same_bits_in_any_batch() -> None:
    a, b = _case(3, 90, 70, 0.1)
    scorer = _scorer(a, b, "centroid")
    rng = np.random.default_rng(3)
    ii, jj = rng.integers(0, 90, 20_000), rng.integers(0, 70, 20_000)  # crosses chunks
    together = scorer.filtered(ii, jj, 2)
    order = rng.permutation(ii.size)
    shuffled = scorer.filtered(ii[order], jj[order], 2)
    np.testing.assert_array_equal(shuffled, together[order])
    alone = np.array([scorer.filtered(ii[k:k + 1], jj[k:k + 1], 2)[0] for k in range(50)])
    np.testing.assert_array_equal(alone, together[:50])


def test_exact_scorer_is_the_canonical_scorer_over_features() -> None:
    a, b = _case(5, 40, 30, 0.05)
    exact = ExactScorer(frame_features(a), frame_features(b), rescale=True)
    ii, jj = np.meshgrid(np.arange(3, 9), np.arange(10, 14), indexing="ij")
    np.testing.assert_array_equal(exact.block(3, 9, 10, 14),
                                  _scorer(a, b, "centroid").static(ii.ravel(), jj.ravel())
                                  .reshape(6, 4))


def test_centring_is_the_mean_of_present_joints_in_joint_order() -> None:
    a, _ = _case(9, 25, 1, 0.2)
    coords, valid = centre_frames(a, centre_height=True)
    for f in range(25):
        present = a[f][valid[:, f]]
        centre = np.zeros(3)
        for p in present:  # left to right, as documented
            centre = centre + p
        centre = centre / max(len(present), 1)
        np.testing.assert_array_equal(coords[:, valid[:, f], f].T, present - centre)
        assert (coords[:, ~valid[:, f], f] == 0).all()
    floor, _ = centre_frames(a, centre_height=False)
    np.testing.assert_array_equal(floor[1], np.where(valid, a[:, :, 1].T, 0.0))


def test_atan2_is_within_a_few_ulps_and_handles_every_octant() -> None:
    rng = np.random.default_rng(0)
    y = np.concatenate([rng.normal(size=50_000), rng.normal(size=1000) * 1e-200, [0.0, 0.0]])
    x = np.concatenate([rng.normal(size=50_000), rng.normal(size=1000), [0.0, -1.0]])
    got, want = canonical_atan2(y, x), np.arctan2(y, x)
    assert (np.abs(got - want) <= 4 * np.spacing(np.abs(want)) + 1e-300).all()
    assert canonical_atan2(np.array(0.0), np.array(0.0)) == 0.0
    assert canonical_atan2(np.array(1.0), np.array(0.0)) == pytest.approx(np.pi / 2, abs=0)


@pytest.mark.parametrize("alignment", ["centroid", "floor"])
def test_transforms_are_yaw_align(alignment: str) -> None:
    a, b = _case(1, 30, 40, 0.1)
    a[4] = np.nan  # a frame sharing no joint: NaN transform
    rng = np.random.default_rng(1)
    ii, jj = rng.integers(0, 30, 400), rng.integers(0, 40, 400)
    yaw, offset = canonical_transforms(a, b, ii, jj, floor=alignment == "floor")
    want_yaw, want_offset = yaw_align(a[ii], b[jj], translation=alignment)
    np.testing.assert_array_equal(np.isnan(yaw), np.isnan(want_yaw))
    assert_allclose(yaw, want_yaw, atol=1e-12)
    assert_allclose(offset, want_offset, atol=1e-12)


@pytest.mark.parametrize("alignment", ["centroid", "floor"])
def test_complete_frames_take_a_shortcut_to_the_same_bits(alignment: str) -> None:
    from fvvgraph.detector.matching.canonical import _transforms_general

    a, b = _case(2, 20, 25, 0.0)
    rng = np.random.default_rng(2)
    ii, jj = rng.integers(0, 20, 3000), rng.integers(0, 25, 3000)
    floor = alignment == "floor"
    yaw, offset = canonical_transforms(a, b, ii, jj, floor=floor)
    want_yaw, want_offset = _transforms_general(a, b, ii, jj, floor)
    np.testing.assert_array_equal(yaw, want_yaw)
    np.testing.assert_array_equal(offset, want_offset)
