"""The AUC intervals: a moving-block bootstrap over seeds and frames."""

from __future__ import annotations

import numpy as np

from fvvgraph.evaluation.bootstrap import auc_intervals, block_resample


def test_blocks_are_runs_of_consecutive_frames() -> None:
    rng = np.random.default_rng(0)
    idx = block_resample(95, rng, block=10)
    assert idx.shape == (95,) and idx.min() >= 0 and idx.max() < 95
    runs = idx.reshape(-1)[: 90].reshape(9, 10)
    assert (np.diff(runs, axis=1) == 1).all()


def _pair(rng: np.random.Generator, n: int, separation: float) -> tuple[np.ndarray, np.ndarray]:
    gt = rng.random((n, n))
    scores = gt * separation + rng.random((n, n)) * (1 - separation)
    return scores, gt


def test_a_perfect_detector_has_a_point_interval_and_noise_straddles_one_half() -> None:
    rng = np.random.default_rng(1)
    perfect, gt = _pair(rng, 40, 1.0)
    noise, gt2 = _pair(rng, 40, 0.0)
    per_pair, means = auc_intervals([{(0, 1): perfect, (0, 2): noise}],
                                    {(0, 1): gt, (0, 2): gt2}, rng, replicates=100)
    assert per_pair[(0, 1)] == (1.0, 1.0)
    low, high = per_pair[(0, 2)]
    assert low < 0.5 < high and high - low < 0.2
    assert means["self_auc_mean"] is None  # no self pair
    assert means["all_pairs_auc_mean"] is not None


def test_the_interval_widens_with_the_seeds_spread() -> None:
    """Two seeds that disagree widen the interval beyond either seed's own."""
    rng = np.random.default_rng(2)
    good, gt = _pair(rng, 50, 0.9)
    bad = np.where(rng.random(gt.shape) < 0.5, good, rng.random(gt.shape))
    one, _ = auc_intervals([{(0, 1): good}], {(0, 1): gt}, np.random.default_rng(3), 100)
    two, _ = auc_intervals([{(0, 1): good}, {(0, 1): bad}], {(0, 1): gt},
                           np.random.default_rng(3), 100)
    assert two[(0, 1)][0] < one[(0, 1)][0]


def test_a_short_clip_s_interval_holds_its_own_estimate() -> None:
    """A 24-frame clip whose two ends share a pose the scores miss (a hard positive, like a
    quarter turn's return): drawn from two or three 10-frame blocks, the replicates mostly lose
    one end and crowd above the estimate, so the interval left it out; with at least five blocks
    to a clip every seed's interval holds it."""
    from fvvgraph.evaluation.bootstrap import MIN_BLOCKS, block_for
    from fvvgraph.evaluation.groundtruth import binary_classification
    from fvvgraph.evaluation.roc import auc, pair_cells

    assert block_for(24) == 24 // MIN_BLOCKS and block_for(500) == 10 and block_for(8) == 3
    n = 24
    i = np.arange(n)
    for seed in range(5):
        rng = np.random.default_rng(seed)
        gt = np.abs(i[:, None] - i[None, :]) / (n - 1.0)
        scores = gt + rng.normal(0.0, 0.05, gt.shape)
        scores = (scores + scores.T) / 2
        ends = (i[:, None] < 5) & (i[None, :] > n - 6)
        gt = np.where(ends | ends.T, 0.1, gt)
        cells = pair_cells(n, n, True)
        estimate = auc(scores[cells], binary_classification(gt[cells]))
        per_pair, _ = auc_intervals([{(0, 0): scores}], {(0, 0): gt},
                                    np.random.default_rng(100 + seed), 200)
        low, high = per_pair[(0, 0)]
        assert low <= estimate <= high
