"""Means of pair AUCs and the evaluation's parameters."""

from __future__ import annotations

import numpy as np
import pytest

from fvvgraph.errors import InputError
from fvvgraph.evaluation.config import EvaluationConfig
from fvvgraph.evaluation.measures import mean_auc, pair_aucs


def test_mean_auc_self_and_all_pairs_skip_blanks():
    aucs = {(0, 0): 0.9, (1, 1): 1.0, (0, 1): 0.6, (1, 2): None, (2, 2): None}
    assert mean_auc(aucs, self_only=True) == pytest.approx(0.95)
    assert mean_auc(aucs, self_only=False) == pytest.approx((0.9 + 1.0 + 0.6) / 3)
    assert mean_auc({(0, 0): None}, self_only=True) is None


def test_pair_aucs_use_the_upper_triangle_of_self_pairs():
    gt = np.array([[0.0, 0.1, 0.9], [0.1, 0.0, 0.2], [0.9, 0.2, 0.0]])
    # the detector ranks (0,1) and (1,2) [similar] below (0,2) [dissimilar]; the diagonal,
    # scored badly here, is not counted
    scores = np.array([[9.0, 1.0, 5.0], [1.0, 9.0, 2.0], [5.0, 2.0, 9.0]])
    assert pair_aucs({(0, 0): gt}, {(0, 0): scores})[(0, 0)] == pytest.approx(1.0)


@pytest.mark.parametrize(
    "kwargs",
    [{"presets": ("nope",)}, {"noise_px": -1.0}, {"normalisation": "clip"}, {"windows": (-1,)},
     {"secondary": "cape"}],
    ids=["preset", "noise", "normalisation", "window", "secondary"],
)
def test_bad_configuration_raises(kwargs):
    with pytest.raises(InputError):
        EvaluationConfig(**kwargs)


def test_noise_sweep_defaults_to_multiples_of_the_level():
    assert EvaluationConfig(noise_px=10.0).noise_sweep() == (0.0, 5.0, 10.0, 20.0, 40.0)
