"""The block lower bound never exceeds a score of its block, and ignores yaw and floor moves."""

from __future__ import annotations

from types import ModuleType

import numpy as np
import pytest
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


def _filtered(a: np.ndarray, b: np.ndarray, alignment: str, window: int) -> np.ndarray:
    from fvvgraph.detector.matching.temporal import temporal_filter

    return temporal_filter(frame_distances(a, b, alignment=alignment), window)


def _full_windows(n_a: int, n_b: int, window: int) -> np.ndarray:
    """Cells whose temporal window lies inside the matrix (the only ones a pivot bounds)."""
    ia, ib = np.arange(n_a), np.arange(n_b)
    return (((ia >= window) & (ia < n_a - window))[:, None]
            & ((ib >= window) & (ib < n_b - window))[None, :])


def _moving_clips(seed: int, frames: tuple[int, int], speed: float,
                  yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """Two clips of 7 joints moving at ``speed`` from one pose, the second larger, turned by
    ``yaw`` and moved on the floor."""
    rng = np.random.default_rng(seed)
    base = rng.normal(size=(1, 7, 3))
    a = base + np.cumsum(rng.normal(size=(frames[0], 7, 3)) * speed, axis=0)
    b = base * 1.2 + np.cumsum(rng.normal(size=(frames[1], 7, 3)) * speed, axis=0)
    c, s = np.cos(yaw), np.sin(yaw)
    return a, b @ np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]]) + [4.0, 0.3, -2.0]


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), alignment=st.sampled_from(["centroid", "floor"]),
       window=st.integers(0, 3), frames=st.tuples(st.integers(1, 40), st.integers(1, 40)),
       speed=st.sampled_from([0.0, 0.01, 0.3, 3.0]), yaw=st.floats(-3.2, 3.2))
def test_pivot_bound_is_below_every_filtered_score(seed: int, alignment: str, window: int,
                                                   frames: tuple[int, int], speed: float,
                                                   yaw: float) -> None:
    """Still poses (radii 0), slow and wild motion, clips shorter than a window, any yaw and
    floor move: the pivot bound never exceeds a filtered score, and takes none where a window
    leaves the matrix."""
    from fvvgraph.detector.matching.engine.bounds import pivot_lower_bound

    a, b = _moving_clips(seed, frames, speed, yaw)
    fa, fb = frame_features(a, alignment), frame_features(b, alignment)
    bound = pivot_lower_bound(fa, fb, window)
    scores = _filtered(a, b, alignment, window)
    assert (bound <= scores).all()
    assert (bound[~_full_windows(*scores.shape, window)] == -np.inf).all()


def test_pivot_bound_on_the_real_takes(mocap_takes: list[object],
                                       c_kernels: ModuleType) -> None:
    """Below every filtered score of two real takes, in numpy and in the compiled kernel, and
    strong where it is meant to work: it rules out most cells at 40 mm per joint."""
    from fvvgraph.detector.matching.engine.bounds import (
        PIVOT,
        PIVOT_SLOPE,
        pivot_features,
        pivot_lower_bound,
    )
    from fvvgraph.detector.matching.engine.screen import SCREEN_CHUNK
    from fvvgraph.io.mocap import read_bvh

    a, b = (read_bvh(path).positions for path in mocap_takes[:2])  # type: ignore[arg-type]
    a, b = a[1000:1400], b[500:850]
    fa, fb = frame_features(a), frame_features(b)
    scores = _filtered(a, b, "centroid", 2)
    bound = pivot_lower_bound(fa, fb, 2)
    assert (bound <= scores).all()
    cut = 0.040 * a.shape[1]
    full = _full_windows(*scores.shape, 2)
    assert (bound[full] > cut).mean() > 0.5
    # The kernel on an offset block of the matrix (pivots not aligned to the block's corner),
    # its ring columns one cell beyond.
    pa, pb = pivot_features(fa, 2), pivot_features(fb, 2)
    gi0, gi1, gj0, gj1 = 13, 390, 5, 347
    n_cols = gj1 - gj0 + 2
    n_blocks = -(-n_cols // SCREEN_CHUNK)
    rows = (gi1 - 1) // PIVOT + 2 - gi0 // PIVOT
    best = np.full((rows, n_cols), np.nan, np.float32)
    block_min = np.full((rows, n_blocks), np.nan, np.float32)
    c_kernels.pivot_bound(pa.grid, pa.usable, pb.grid, pb.usable, pb.radii, gi0,
                          gj0, gj1, PIVOT, PIVOT_SLOPE, gj0 - 1, best, block_min)
    assert (best[:, 0] == np.inf).all() and (best[:, -1] == np.inf).all()
    padded = np.full((rows, n_blocks * SCREEN_CHUNK), np.inf, np.float32)
    padded[:, :n_cols] = best
    assert (block_min == padded.reshape(rows, n_blocks, -1).min(axis=2)).all()
    # A cell's bound: the better of its two row pivots' best less its frame's distances.
    gi = np.arange(gi0, gi1)
    a = gi // PIVOT - gi0 // PIVOT
    ra = pa.radii.astype(np.float64)
    cols = best[:, 1:-1].astype(np.float64)
    with np.errstate(invalid="ignore"):
        kernel = np.maximum(cols[a] - ra[0, gi, None], cols[a + 1] - ra[1, gi, None])
    part = scores[gi0:gi1, gj0:gj1]
    assert (kernel <= part).all()
    reference = bound[gi0:gi1, gj0:gj1]
    finite = np.isfinite(reference)
    assert (np.isfinite(kernel) == finite).all()
    np.testing.assert_allclose(kernel[finite], reference[finite], rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("window", [0, 2])
def test_pivot_radii_are_the_window_distances_to_the_pivots(window: int) -> None:
    """Each frame's distance to the pivots below and above it, as the module defines it (the
    norm of the difference of their window means), rounded up; inf where a window leaves the
    clip."""
    from fvvgraph.detector.matching.engine.bounds import PIVOT, PIVOT_SLOPE, pivot_features

    x = np.random.default_rng(5).normal(size=(37, 5, 3))
    f = frame_features(x)
    radii = pivot_features(f, window).radii
    r, y = f.radius, f.height

    def d(i: int, p: int) -> float:
        taps = np.arange(-window, window + 1)
        dr = np.abs(r[:, i + taps].mean(axis=1) - r[:, p + taps].mean(axis=1))
        dy = np.abs(y[:, i + taps].mean(axis=1) - y[:, p + taps].mean(axis=1))
        return float(np.maximum(np.maximum(dr, dy), (dr + dy) * PIVOT_SLOPE).sum())

    n = f.n_frames
    for i in range(n):
        for side in (0, 1):
            p = (i // PIVOT + side) * PIVOT
            if min(i, p) < window or max(i, p) >= n - window:
                assert radii[side, i] == np.inf
                continue
            want = d(i, p)
            assert want <= radii[side, i] <= want * (1 + 1e-5) + 1e-9


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), alignment=st.sampled_from(["centroid", "floor"]),
       window=st.sampled_from([0, 1, 2, 4]),
       frames=st.tuples(st.integers(1, 40), st.integers(1, 40)),
       speed=st.sampled_from([0.0, 0.01, 0.3, 3.0]), yaw=st.floats(-3.2, 3.2))
def test_window_bound_is_below_every_filtered_score(seed: int, alignment: str, window: int,
                                                    frames: tuple[int, int], speed: float,
                                                    yaw: float) -> None:
    """The bound of the window means never exceeds a filtered score by more than the screen's
    margin (its float32 means round within it; the engine's cutoff carries twice that), and is
    0 (none taken) where a window leaves the matrix."""
    from fvvgraph.detector.matching.engine.bounds import window_lower_bound
    from fvvgraph.detector.matching.engine.screen import screen_tolerance

    a, b = _moving_clips(seed, frames, speed, yaw)
    fa, fb = frame_features(a, alignment), frame_features(b, alignment)
    bound = window_lower_bound(fa, fb, window)
    scores = _filtered(a, b, alignment, window)
    assert (bound <= scores + screen_tolerance(fa.extent(), fb.extent(), fa.n_joints)).all()
    assert (bound[~_full_windows(*scores.shape, window)] == 0).all()


@pytest.mark.parametrize(("rows", "cols"), [((1000, 1400), (500, 850)), ((0, 300), (3700, 3945))])
def test_window_bound_kernel_keeps_every_cell_that_may_matter(
        mocap_takes: list[object], rows: tuple[int, int], cols: tuple[int, int],
        c_kernels: ModuleType) -> None:
    """The compiled kernel on a tile's ring of two real takes (the second block at both takes'
    ends, where windows leave the clips): every cell whose filtered score is at most the
    cutoff is kept with a bound at most its score, the others are PRUNED, the blocks marked
    are those holding a kept cell, need holds every window tap of a kept cell, and the
    count is theirs; it rules out most cells."""
    from fvvgraph.detector.matching.engine.bounds import (
        PIVOT,
        PIVOT_SLOPE,
        pivot_features,
        pivot_lower_bound,
        window_lower_bound,
        window_means,
    )
    from fvvgraph.detector.matching.engine.screen import PRUNED, SCREEN_CHUNK
    from fvvgraph.io.mocap import read_bvh

    a, b = (read_bvh(path).positions for path in mocap_takes[:2])  # type: ignore[arg-type]
    a, b = a[rows[0]:rows[1]], b[cols[0]:cols[1]]
    fa, fb = frame_features(a), frame_features(b)
    window = 2
    scores = _filtered(a, b, "centroid", window).astype(np.float32)
    # 40 mm per joint, or higher where few cells of the block lie below that.
    cut = np.float32(max(0.040 * a.shape[1], np.quantile(scores, 0.02)))
    kernels = c_kernels
    # A tile of the whole block, its ring one cell beyond (PRUNED inside the matrix, inf
    # outside, as the engine fills it).
    n_a, n_b = fa.n_frames, fb.n_frames
    ring = np.full((n_a + 2, n_b + 2), PRUNED, np.float32)
    ring[[0, -1]] = ring[:, [0, -1]] = np.inf
    pa, pb = pivot_features(fa, window), pivot_features(fb, window)
    n_blocks = -(-ring.shape[1] // SCREEN_CHUNK)
    best = np.empty(((n_a - 1) // PIVOT + 2, ring.shape[1]), np.float32)
    block_min = np.empty((best.shape[0], n_blocks), np.float32)
    kernels.pivot_bound(pa.grid, pa.usable, pb.grid, pb.usable, pb.radii, 0, 0, n_b, PIVOT,
                        PIVOT_SLOPE, -1, best, block_min)
    pivot = pivot_lower_bound(fa, fb, window)
    need = np.zeros((n_a, -(-n_b // SCREEN_CHUNK)), bool)
    blocks = np.ones((ring.shape[0], n_blocks), bool)
    ma, mb = window_means(fa, window), window_means(fb, window)
    kept = kernels.window_bound(ring, cut, pa.radii, best, block_min, 0, PIVOT, ma.by_frame,
                                ma.weight, fa.radius32, fa.height32, mb.means, mb.weight,
                                fb.radius32, fb.height32, 0, 0, -1, -1, window, False,
                                False, 0, 0, need, blocks)
    inner = ring[1:-1, 1:-1]
    assert (ring[0] == np.inf).all() and (ring[-1] == np.inf).all()
    assert (ring[:, 0] == np.inf).all() and (ring[:, -1] == np.inf).all()
    may_matter = scores <= cut
    assert may_matter.any() and (inner[may_matter] <= scores[may_matter]).all()
    is_kept = inner <= cut
    assert (inner[~is_kept] == PRUNED).all() and kept == is_kept.sum()
    # The kernel's bound of a kept cell is the better of the pivot's and the window's.
    full = _full_windows(n_a, n_b, window)
    reference = np.maximum(pivot, window_lower_bound(fa, fb, window))
    both = is_kept & full
    np.testing.assert_allclose(inner[both], reference[both], rtol=1e-5, atol=1e-5)
    edge = is_kept & ~full  # the pivots take no bound there: the kernel's is at least 0
    assert (inner[edge] >= np.maximum(pivot[edge], 0) * (1 - 1e-5)).all()
    # Most cells ruled out: 18 and 21% kept here, of which 2% lie below the cutoff.
    assert is_kept.mean() < 0.25
    padded = np.zeros((ring.shape[0], blocks.shape[1] * SCREEN_CHUNK), bool)
    padded[1:-1, 1:n_b + 1] = is_kept
    assert (blocks == padded.reshape(ring.shape[0], -1, SCREEN_CHUNK).any(axis=2)).all()
    taps = np.zeros((n_a, need.shape[1] * SCREEN_CHUNK), bool)
    ii, jj = np.nonzero(is_kept)
    for s in range(-window, window + 1):
        ok = (ii + s >= 0) & (ii + s < n_a) & (jj + s >= 0) & (jj + s < n_b)
        taps[ii[ok] + s, jj[ok] + s] = True
    covered = taps.reshape(n_a, -1, SCREEN_CHUNK).any(axis=2)
    assert (need >= covered).all()


def test_window_bound_kernel_keeps_no_trivial_match(mocap_takes: list[object],
                                                    c_kernels: ModuleType,
                                                    ) -> None:
    """A take against itself: the cells that are neither candidates (j - i > self_exclusion)
    nor a candidate's neighbour stay PRUNED, the ring's cells outside the matrix inf, and every
    other cell whose filtered score is at most the cutoff is kept."""
    from fvvgraph.detector.matching.engine.bounds import (
        PIVOT,
        PIVOT_SLOPE,
        pivot_features,
        window_means,
    )
    from fvvgraph.detector.matching.engine.screen import PRUNED, SCREEN_CHUNK
    from fvvgraph.io.mocap import read_bvh

    a = read_bvh(mocap_takes[0]).positions[:300]  # type: ignore[arg-type]
    f = frame_features(a)
    window, exclusion, n = 2, 10, f.n_frames
    scores = _filtered(a, a, "centroid", window).astype(np.float32)
    cut = np.float32(0.040 * a.shape[1])
    ring = np.full((n + 2, n + 2), PRUNED, np.float32)
    ring[[0, -1]] = ring[:, [0, -1]] = np.inf
    p, m = pivot_features(f, window), window_means(f, window)
    kernels = c_kernels
    n_blocks = -(-ring.shape[1] // SCREEN_CHUNK)
    best = np.empty(((n - 1) // PIVOT + 2, ring.shape[1]), np.float32)
    block_min = np.empty((best.shape[0], n_blocks), np.float32)
    kernels.pivot_bound(p.grid, p.usable, p.grid, p.usable, p.radii, 0, 0, n, PIVOT,
                        PIVOT_SLOPE, -1, best, block_min)
    need = np.zeros((n, -(-n // SCREEN_CHUNK)), bool)
    blocks = np.ones((ring.shape[0], n_blocks), bool)
    kernels.window_bound(ring, cut, p.radii, best, block_min, 0, PIVOT, m.by_frame, m.weight,
                         f.radius32, f.height32, m.means, m.weight, f.radius32, f.height32, 0,
                         0, -1, -1, window, True, False, 0, exclusion, need, blocks)
    assert (ring[[0, -1]] == np.inf).all() and (ring[:, [0, -1]] == np.inf).all()
    inner = ring[1:-1, 1:-1]
    ii, jj = np.indices(inner.shape)
    matters = jj - ii >= exclusion - 1  # candidates and their neighbours
    assert (inner[~matters] == PRUNED).all()
    # Frames a few apart, which the bounds could not have ruled out: most are below the cut.
    assert (scores[np.abs(jj - ii) <= exclusion - 2] <= cut).mean() > 0.5
    want = matters & (scores <= cut)
    assert want.any() and (inner[want] <= scores[want]).all()
