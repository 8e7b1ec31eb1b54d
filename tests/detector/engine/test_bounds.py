"""The block lower bound never exceeds a score of its block, and ignores yaw and floor moves."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fvvgraph.detector.matching.distance import frame_distances
from fvvgraph.detector.matching.engine.bounds import block_lower_bound
from fvvgraph.detector.matching.engine.features import frame_features


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), alignment=st.sampled_from(["centroid", "floor"]),
       scale=st.floats(0.2, 4.0), yaw=st.floats(-3.2, 3.2))
def test_bound_is_below_every_score(seed: int, alignment: str, scale: float,
                                    yaw: float) -> None:
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(30, 8, 3))
    b = rng.normal(size=(25, 8, 3)) * [1.0, scale, 1.0]
    c, s = np.cos(yaw), np.sin(yaw)
    moved = b @ np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]]) + [5.0, 0.0, -1.0]
    fa, fb, fm = (frame_features(x, alignment) for x in (a, b, moved))
    scores = frame_distances(a, b, alignment=alignment)
    for r0, r1, c0, c1 in ((0, 30, 0, 25), (3, 9, 10, 12), (29, 30, 0, 1)):
        bound = block_lower_bound(fa, r0, r1, fb, c0, c1)
        assert 0 <= bound <= scores[r0:r1, c0:c1].min()
        np.testing.assert_allclose(block_lower_bound(fa, r0, r1, fm, c0, c1), bound,
                                   rtol=1e-9, atol=1e-12)


def test_bound_is_tight_for_distinct_poses() -> None:
    rng = np.random.default_rng(3)
    a = rng.normal(size=(8, 3)) * 0.3 + rng.normal(size=(20, 8, 3)) * 0.005
    b = a * [3.0, 1.0, 3.0]
    fa, fb = frame_features(a), frame_features(b)
    scores = frame_distances(a, b)
    assert block_lower_bound(fa, 0, 20, fb, 0, 20) > 0.5 * scores.min()
    assert block_lower_bound(fa, 0, 0, fb, 0, 20) == 0.0
