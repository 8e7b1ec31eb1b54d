"""Static scores: invariance, agreement with a one-pair-at-a-time reference, missing joints."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from fvvgraph.clip import Clip
from fvvgraph.detector.matching.align import apply_yaw
from fvvgraph.detector.matching.distance import frame_distances, per_joint_mm
from fvvgraph.detector.presets import get_preset
from fvvgraph.errors import InputError
from fvvgraph.skeleton import SkeletonLayout


def _reference_pair(p: np.ndarray, q: np.ndarray, floor: bool, rescale: bool = True) -> float:
    """One pair, independently: 2D Kabsch (SVD) in the floor plane, no yaw angle at all."""
    valid = ~(np.isnan(p).any(axis=1) | np.isnan(q).any(axis=1))
    if valid.sum() < 3:
        return float("nan")
    a, b = p[valid], q[valid]
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    a_xz, b_xz = (a - ca)[:, [0, 2]], (b - cb)[:, [0, 2]]
    u, _, vt = np.linalg.svd(b_xz.T @ a_xz)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rot = vt.T @ np.diag([1.0, d]) @ u.T  # rot @ b_xz_k ~ a_xz_k
    moved_xz = (b[:, [0, 2]] - cb[[0, 2]]) @ rot.T + ca[[0, 2]]
    moved_y = b[:, 1] if floor else b[:, 1] - cb[1] + ca[1]
    diff = np.column_stack([a[:, 0] - moved_xz[:, 0], a[:, 1] - moved_y, a[:, 2] - moved_xz[:, 1]])
    total = np.linalg.norm(diff, axis=1).sum()
    return float(total * p.shape[0] / valid.sum() if rescale else total)


def _reference(a: np.ndarray, b: np.ndarray, floor: bool = False,
               rescale: bool = True) -> np.ndarray:
    return np.array([[_reference_pair(p, q, floor, rescale) for q in b] for p in a])


def _with_holes(rng: np.random.Generator, x: np.ndarray, share: float) -> np.ndarray:
    x = x.copy()
    x[rng.random(x.shape[:2]) < share] = np.nan
    return x


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), fa=st.integers(1, 12), fb=st.integers(1, 12),
       joints=st.integers(3, 9), holes=st.sampled_from([0.0, 0.15, 0.5]),
       alignment=st.sampled_from(["centroid", "floor"]))
def test_equals_one_pair_at_a_time_reference(seed: int, fa: int, fb: int, joints: int,
                                             holes: float, alignment: str) -> None:
    rng = np.random.default_rng(seed)
    a = _with_holes(rng, rng.normal(size=(fa, joints, 3)) + np.array([3.0, 1.0, -2.0]), holes)
    b = _with_holes(rng, rng.normal(size=(fb, joints, 3)), holes)
    if np.isnan(a).all() or np.isnan(b).all():
        return
    # A tiny tile budget forces many tiles, mixing complete and incomplete ones.
    got = frame_distances(a, b, alignment=alignment, tile_bytes=2000)
    want = _reference(a, b, floor=alignment == "floor")
    assert_allclose(got, want, atol=1e-9, rtol=0)
    assert np.array_equal(np.isnan(got), np.isnan(want))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), yaw=st.floats(-np.pi, np.pi),
       dx=st.floats(-50, 50), dz=st.floats(-50, 50), alignment=st.sampled_from(["centroid",
                                                                                  "floor"]))
def test_yaw_rotated_floor_translated_copy_scores_zero(seed: int, yaw: float, dx: float,
                                                       dz: float, alignment: str) -> None:
    rng = np.random.default_rng(seed)
    clip = rng.normal(size=(15, 10, 3)) * 0.4 + [0.0, 1.0, 0.0]
    copy = apply_yaw(clip, yaw, np.array([dx, 0.0, dz]))
    scores = frame_distances(clip, copy, alignment=alignment)
    assert_allclose(np.diagonal(scores), 0.0, atol=1e-9)
    # Invariance: the whole matrix equals the clip against itself.
    assert_allclose(scores, frame_distances(clip, clip, alignment=alignment), atol=1e-9)


def test_floor_alignment_sees_height_centroid_does_not(rng: np.random.Generator) -> None:
    clip = rng.normal(size=(5, 8, 3))
    lifted = clip + np.array([0.0, 0.3, 0.0])
    assert_allclose(np.diagonal(frame_distances(clip, lifted, alignment="centroid")), 0,
                    atol=1e-12)
    assert_allclose(np.diagonal(frame_distances(clip, lifted, alignment="floor")), 8 * 0.3)


def test_self_comparison_is_exactly_symmetric(rng: np.random.Generator) -> None:
    clip = _with_holes(rng, rng.normal(size=(70, 12, 3)), 0.1)
    scores = frame_distances(clip, clip, tile_bytes=30_000)
    assert np.array_equal(scores, scores.T, equal_nan=True)
    assert_allclose(scores, frame_distances(clip, clip.copy(), tile_bytes=30_000), atol=1e-12)


def test_tiling_does_not_change_scores(rng: np.random.Generator) -> None:
    a, b = rng.normal(size=(40, 7, 3)), _with_holes(rng, rng.normal(size=(33, 7, 3)), 0.2)
    assert_allclose(frame_distances(a, b, tile_bytes=500), frame_distances(a, b), atol=1e-12)


def test_missing_joints_rescale_and_sum(rng: np.random.Generator) -> None:
    a = rng.normal(size=(1, 6, 3))
    b = a.copy()
    b[0, :, 0] += 0.1  # every joint 0.1 m away along x ... before alignment
    b[0, 5] = np.nan
    rescaled = frame_distances(a, b)[0, 0]
    summed = frame_distances(a, b, dataclasses.replace(get_preset("paper"),
                                                       missing_joints="sum"))[0, 0]
    assert_allclose(rescaled, summed * 6 / 5)
    assert_allclose(summed, _reference(a, b, rescale=False)[0, 0], atol=1e-12)


def test_fewer_than_three_common_joints_is_nan() -> None:
    a = np.zeros((1, 4, 3)) + np.arange(4)[None, :, None]
    b = a.copy()
    b[0, :2] = np.nan
    assert np.isnan(frame_distances(a, b)[0, 0])
    b[0, 1] = a[0, 1]
    assert np.isfinite(frame_distances(a, b)[0, 0])


def _clip(name: str, positions: np.ndarray, layout: SkeletonLayout | None = None) -> Clip:
    layout = layout or SkeletonLayout("test", tuple(f"j{k}" for k in range(positions.shape[1])),
                                      (-1, *range(positions.shape[1] - 1)))
    return Clip(positions, np.ones(positions.shape[:2]), 30.0, name, layout)


def test_clips_and_arrays_agree(rng: np.random.Generator) -> None:
    pos = rng.normal(size=(9, 5, 3))
    clip = _clip("walk_01", pos)
    assert_allclose(frame_distances(clip, clip), frame_distances(pos, pos.copy()), atol=1e-12)


@pytest.mark.parametrize(
    ("a", "b", "message"),
    [
        (np.full((4, 5, 3), np.nan), np.zeros((4, 5, 3)),
         "array 'a': every joint of every frame is missing"),
        (np.zeros((4, 5, 3)), np.zeros((0, 5, 3)), "array 'b': has no frames"),
        (np.zeros((4, 5, 3)), np.zeros((4, 6, 3)), "6 joints but array 'a' has 5"),
        (np.zeros((4, 5)), np.zeros((4, 5, 3)), r"must be \(F, J, 3\)"),
    ],
    ids=["all-nan", "empty", "joint-count", "shape"],
)
def test_bad_arrays_raise_one_line(a: np.ndarray, b: np.ndarray, message: str) -> None:
    with pytest.raises(InputError, match=message) as info:
        frame_distances(a, b)
    assert "\n" not in str(info.value)


def test_all_nan_clip_is_named() -> None:
    clip = _clip("walk_01", np.full((3, 4, 3), np.nan))
    message = r"^clip 'walk_01': every joint of every frame is missing$"
    with pytest.raises(InputError, match=message):
        frame_distances(clip, clip)


def test_different_layouts_raise(rng: np.random.Generator) -> None:
    pos = rng.normal(size=(3, 3, 3))
    other = SkeletonLayout("other", ("x", "y", "z"), (-1, 0, 1))
    with pytest.raises(InputError, match="layout 'other' differs"):
        frame_distances(_clip("a", pos), _clip("b", pos, other))


def test_bad_alignment_lists_choices(rng: np.random.Generator) -> None:
    with pytest.raises(InputError, match=r"\['centroid', 'floor'\]"):
        frame_distances(rng.normal(size=(2, 3, 3)), rng.normal(size=(2, 3, 3)), alignment="up")


def test_progress_counts_every_pair(rng: np.random.Generator) -> None:
    a = rng.normal(size=(30, 4, 3))
    seen: list[int] = []
    frame_distances(a, a, progress=seen.append, tile_bytes=3000)
    assert sum(seen) == 30 * 30 and len(seen) > 1


def test_per_joint_mm() -> None:
    assert_allclose(per_joint_mm(np.array([2.2, 0.0]), 22), [100.0, 0.0])


@pytest.mark.network
def test_real_walking_take(mocap_takes: list[Path]) -> None:
    """A real BVH take: agrees with the reference; walking repeats, so frames find close matches."""
    from fvvgraph.io.mocap import read_bvh

    clip = read_bvh(mocap_takes[0])
    part = clip.positions[::4]  # every 4th frame of 7184: 1796 frames at 7.5 fps
    scores = frame_distances(part, part)
    sample = np.arange(0, len(part), 97)
    assert_allclose(scores[np.ix_(sample, sample)], _reference(part[sample], part[sample]),
                    atol=1e-9)
    assert np.isfinite(scores).all()
    # Beyond one second, each frame's best match is far better than a typical pair (measured
    # ratio 0.21 on this take; unrelated poses would give about 1).
    n = len(part)
    apart = np.abs(np.subtract.outer(np.arange(n), np.arange(n))) > 8
    best = np.where(apart, scores, np.inf).min(axis=1)
    assert np.median(best) < 0.35 * np.median(scores)


def test_lazy_detector_exports() -> None:
    import subprocess
    import sys

    import fvvgraph.detector as detector
    from fvvgraph.detector import frame_distances as lazy_distances
    from fvvgraph.detector import temporal_filter as lazy_filter
    from fvvgraph.detector.matching.temporal import temporal_filter

    assert lazy_distances is frame_distances and lazy_filter is temporal_filter
    assert set(detector.__all__) <= set(dir(detector))
    for name in detector.__all__:
        assert getattr(detector, name) is not None
    code = ("import sys, fvvgraph.detector as d; d.frame_distances; d.find_match_points; "
            "print(sorted(m for m in ('matplotlib', 'moderngl', 'onnxruntime', 'pxr', 'dask') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
