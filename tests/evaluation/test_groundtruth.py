"""The temporal ground truth on hand-made mesh sequences."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from fvvgraph.detector.matching.align import apply_yaw, yaw_align
from fvvgraph.errors import InputError
from fvvgraph.evaluation.groundtruth import (
    SIMILAR_BELOW,
    binary_classification,
    ground_truth_distances,
    ground_truth_terms,
    normalise,
    vertex_velocities,
)


def _wobbly(rng: np.random.Generator, frames: int = 6, vertices: int = 40) -> np.ndarray:
    """An asymmetric point cloud that moves and deforms a little each frame, metres."""
    base = rng.normal(size=(vertices, 3)) * np.array([0.3, 0.8, 0.15])
    steps = rng.normal(scale=0.02, size=(frames, vertices, 3)).cumsum(axis=0)
    return base[None] + steps


def _direct(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The definition, one pair at a time, with the skeleton aligner of
    fvvgraph.detector.matching.align."""
    va, vb = vertex_velocities(a), vertex_velocities(b)
    out = np.empty((len(a), len(b)))
    for i in range(len(a)):
        for j in range(len(b)):
            yaw, offset = yaw_align(a[i], b[j])
            pos = np.linalg.norm(a[i] - apply_yaw(b[j], yaw, offset), axis=1).mean()
            vel = np.linalg.norm(va[i] - apply_yaw(vb[j], yaw, np.zeros(3)), axis=1).mean()
            out[i, j] = 0.5 * pos + 0.5 * vel
    return out


def test_identical_clips_score_zero_on_the_diagonal(rng):
    a = _wobbly(rng)
    d = ground_truth_distances(a, a.copy())
    assert_allclose(np.diag(d), 0.0, atol=1e-12)
    assert (d[~np.eye(len(a), dtype=bool)] > 0).all()


def test_matches_the_definition_pair_by_pair(rng):
    a, b = _wobbly(rng, 5), _wobbly(rng, 4)
    assert_allclose(ground_truth_distances(a, b), _direct(a, b), rtol=1e-10, atol=1e-12)


def test_tiles_do_not_change_the_result(rng):
    a, b = _wobbly(rng, 7), _wobbly(rng, 9)
    assert_allclose(
        ground_truth_distances(a, b, tile_bytes=1), ground_truth_distances(a, b), rtol=1e-12
    )


@settings(max_examples=25, deadline=None)
@given(
    yaw=st.floats(-np.pi, np.pi),
    dx=st.floats(-3, 3),
    dz=st.floats(-3, 3),
    seed=st.integers(0, 2**16),
)
def test_a_yaw_rotation_and_floor_shift_scores_zero(yaw, dx, dz, seed):
    a = _wobbly(np.random.default_rng(seed))
    b = apply_yaw(a, yaw, np.array([dx, 0.0, dz]))
    d = ground_truth_distances(a, b)
    assert_allclose(np.diag(d), 0.0, atol=1e-9)
    assert_allclose(d, ground_truth_distances(a, a), atol=1e-9)


@pytest.mark.parametrize(
    ("direction", "expected"),
    [(1.0, 0.0), (-1.0, 2.0), (0.0, 1.0)],
    ids=["same-way", "opposite-way", "standing-still"],
)
def test_velocity_term_sign_and_scale(rng, direction, expected):
    shape = _wobbly(rng, 1)[0]
    speed = 0.03  # metres per frame
    frames = np.arange(5)[:, None, None]
    a = shape[None] + frames * np.array([speed, 0.0, 0.0])
    b = shape[None] + frames * np.array([direction * speed, 0.0, 0.0])
    total = ground_truth_distances(a, b)
    d_pos, d_vel = ground_truth_terms(a, b)
    assert_allclose(d_pos[np.arange(5), np.arange(5)], 0.0, atol=1e-12)  # same shape, aligned
    assert_allclose(d_vel, expected * speed, atol=1e-12)
    assert_allclose(total, 0.5 * d_pos + 0.5 * d_vel)


def test_last_frame_repeats_the_previous_velocity():
    x = np.zeros((3, 2, 3))
    x[1, :, 0] = 1.0
    x[2, :, 0] = 3.0
    v = vertex_velocities(x)
    assert_allclose(v[:, 0, 0], [1.0, 2.0, 2.0])
    assert_allclose(vertex_velocities(x[:1]), 0.0)


def test_normalise_pair_and_global(rng):
    m = {("a", "a"): rng.random((3, 3)) * 2, ("a", "b"): rng.random((3, 4)) * 5}
    by_pair, scale = normalise(m)
    assert all(np.isclose(v.max(), 1.0) for v in by_pair.values())
    assert_allclose(by_pair[("a", "b")] * scale[("a", "b")], m[("a", "b")])
    overall, top = normalise(m, "global")
    peak = max(v.max() for v in m.values())
    assert set(top.values()) == {peak}
    assert_allclose(overall[("a", "a")], m[("a", "a")] / peak)
    with pytest.raises(InputError, match="'scope' must be one of"):
        normalise(m, "clip")


def test_binary_classification_uses_the_papers_threshold():
    gt = np.array([[0.0, 0.29, 0.3, 0.31]])
    assert SIMILAR_BELOW == 0.3
    assert binary_classification(gt).tolist() == [[True, True, False, False]]


@pytest.mark.parametrize(
    "bad",
    [np.zeros((3, 4)), np.zeros((0, 4, 3)), np.full((2, 3, 3), np.nan)],
    ids=["not-3d", "no-frames", "nan"],
)
def test_bad_meshes_raise(bad):
    with pytest.raises(InputError, match="ground truth"):
        ground_truth_distances(bad, np.zeros((2, 3, 3)))


def test_topologies_must_match():
    with pytest.raises(InputError, match="one topology"):
        ground_truth_distances(np.zeros((2, 3, 3)), np.zeros((2, 4, 3)))
