"""ExactScorer reproduces frame_distances and temporal_filter bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fvvgraph.detector.distance import frame_distances, tile_side
from fvvgraph.detector.engine.exact import ExactScorer
from fvvgraph.detector.engine.features import frame_features
from fvvgraph.detector.temporal import temporal_filter


def _case(seed: int, fa: int, fb: int, missing: float) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(fa, 22, 3)), rng.normal(size=(fb, 22, 3))
    for x in (a, b):
        x[rng.random(x.shape[:2]) < missing] = np.nan
    return a, b


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), fa=st.integers(1, 250), fb=st.integers(1, 250),
       missing=st.sampled_from([0.0, 0.05, 0.6]), same=st.booleans(),
       alignment=st.sampled_from(["centroid", "floor"]), window=st.integers(0, 3))
def test_bit_identical_cells(seed: int, fa: int, fb: int, missing: float, same: bool,
                             alignment: str, window: int) -> None:
    a, b = _case(seed, fa, fb, missing)
    if np.isnan(a).all() or np.isnan(b).all():
        return
    static = frame_distances(a, a if same else b, alignment=alignment) if not same else \
        frame_distances(a, a, alignment=alignment)
    feat_a = frame_features(a, alignment)
    feat_b = feat_a if same else frame_features(b, alignment)
    scorer = ExactScorer(feat_a, feat_b, rescale=True)
    rng = np.random.default_rng(seed)
    ii = rng.integers(0, static.shape[0], 300)
    jj = rng.integers(0, static.shape[1], 300)
    np.testing.assert_array_equal(scorer.static(ii, jj), static[ii, jj])
    filtered = temporal_filter(static, window)
    np.testing.assert_array_equal(scorer.filtered(ii, jj, window), filtered[ii, jj])


@pytest.mark.parametrize("frames", [1, 2, tile_side(22) + 1, 2 * tile_side(22) + 1],
                         ids=["one", "two", "side+1", "2side+1"])
def test_thin_tiles_and_blocks(frames: int) -> None:
    """Tiles of one row or column go through gemv in the direct path: scored whole here too."""
    a, b = _case(7, frames, 230, 0.0)
    static = frame_distances(a, b)
    scorer = ExactScorer(frame_features(a), frame_features(b), rescale=True)
    np.testing.assert_array_equal(scorer.block(0, frames, 0, 230), static)
    np.testing.assert_array_equal(scorer.block(frames - 1, frames, 100, 101),
                                  static[-1:, 100:101])


def test_cells_along_a_diagonal_are_scored_in_small_bands() -> None:
    a, b = _case(11, 300, 320, 0.0)
    static = frame_distances(a, b)
    scorer = ExactScorer(frame_features(a), frame_features(b), rescale=True)
    ii = np.arange(290)
    np.testing.assert_array_equal(scorer.static(ii, ii + 7), static[ii, ii + 7])
    np.testing.assert_array_equal(scorer.filtered(ii, ii + 7, 2),
                                  temporal_filter(static, 2)[ii, ii + 7])
