"""ROC and AUC against direct computations."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from fvvgraph.errors import InputError
from fvvgraph.evaluation.roc import auc, pair_cells, roc_curve


def _direct_auc(scores: np.ndarray, positive: np.ndarray) -> float:
    """P(score of a similar cell < score of a dissimilar one), ties counting 1/2."""
    pos, neg = scores[positive], scores[~positive]
    less = (pos[:, None] < neg[None, :]).sum()
    ties = (pos[:, None] == neg[None, :]).sum()
    return float((less + 0.5 * ties) / (pos.size * neg.size))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 6), st.booleans()), min_size=2, max_size=60))
def test_auc_equals_the_direct_pairwise_count_with_ties(cells):
    scores = np.array([c[0] for c in cells], dtype=float)
    positive = np.array([c[1] for c in cells])
    if positive.all() or not positive.any():
        assert auc(scores, positive) is None
        assert roc_curve(scores, positive) is None
        return
    expected = _direct_auc(scores, positive)
    assert_allclose(auc(scores, positive), expected, rtol=1e-12)
    fpr, tpr, _ = roc_curve(scores, positive)
    assert_allclose(np.trapezoid(tpr, fpr), expected, rtol=1e-12)


@pytest.mark.parametrize(
    ("scores", "expected"),
    [
        ([0.1, 0.2, 0.8, 0.9], 1.0),
        ([0.9, 0.8, 0.2, 0.1], 0.0),
        ([0.5, 0.5, 0.5, 0.5], 0.5),
    ],
    ids=["separated", "reversed", "all-tied"],
)
def test_auc_extremes(scores, expected):
    assert auc(np.array(scores), np.array([True, True, False, False])) == pytest.approx(expected)


def test_roc_curve_runs_from_origin_to_one():
    fpr, tpr, thr = roc_curve(np.array([0.1, 0.4, 0.35, 0.8]), np.array([1, 1, 0, 0], bool))
    assert (fpr[0], tpr[0], fpr[-1], tpr[-1]) == (0.0, 0.0, 1.0, 1.0)
    assert np.all(np.diff(fpr) >= 0) and np.all(np.diff(tpr) >= 0)
    assert thr[0] == -np.inf
    assert_allclose(thr[1:], [0.1, 0.35, 0.4, 0.8])


def test_nan_scores_count_as_dissimilar_and_nan_truth_is_left_out():
    scores = np.array([np.nan, 0.2, 0.5, 0.1])
    truth = np.array([1.0, 0.0, np.nan, 1.0])
    # cells kept: (inf, pos), (0.2, neg), (0.1, pos): pos<neg for 0.1 only -> 1/2
    assert auc(scores, truth) == pytest.approx(0.5)


def test_blank_when_no_positive_or_negative():
    assert auc(np.arange(4.0), np.zeros(4, bool)) is None
    assert auc(np.arange(4.0), np.ones(4, bool)) is None


def test_pair_cells():
    self_cells = pair_cells(3, 3, True)
    assert self_cells.tolist() == [[False, True, True], [False, False, True], [False, False, False]]
    assert pair_cells(2, 3, False).all()
    with pytest.raises(InputError, match="square"):
        pair_cells(2, 3, True)


def test_shapes_must_agree():
    with pytest.raises(InputError, match="one shape"):
        auc(np.zeros(3), np.zeros(4, bool))
