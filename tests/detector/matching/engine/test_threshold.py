"""Quantiles from order statistics equal numpy.quantile bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fvvgraph.detector.matching.engine.threshold import (
    band_order_statistic,
    quantile_from_order_statistics,
    quantile_interval,
    quantile_ranks,
)


@settings(max_examples=200, deadline=None)
@given(values=st.lists(st.floats(0, 1e3, allow_nan=False), min_size=1, max_size=300),
       q=st.floats(0, 1))
def test_equals_numpy_quantile(values: list[float], q: float) -> None:
    x = np.array(values)
    ordered = np.sort(x)
    got = quantile_from_order_statistics(x.size, q, lambda k: ordered[k])
    assert got == float(np.quantile(x, q))


def test_no_values_give_nan() -> None:
    assert np.isnan(quantile_from_order_statistics(0, 0.5, lambda k: 0.0))
    assert quantile_ranks(5, 1.0) == (4, 4, 0.0)


def test_interval_holds_the_population_quantile(rng: np.random.Generator) -> None:
    population = rng.gamma(3.0, size=200_000)
    low, high = quantile_interval(rng.choice(population, 5_000), 0.05, z=6)
    assert low <= np.quantile(population, 0.05) <= high
    assert quantile_interval(np.empty(0), 0.1, z=6) == (-np.inf, np.inf)


@pytest.mark.parametrize("tol", [0.0, 0.3], ids=["exact", "tolerance"])
def test_band_lookup_uses_exact_values_near_the_rank(rng: np.random.Generator,
                                                     tol: float) -> None:
    exact = np.sort(rng.uniform(0, 100, 500))
    approx = exact + rng.uniform(-tol, tol, exact.size)
    order = np.argsort(approx)
    band, truth = approx[order], exact[order]
    asked: list[int] = []

    def lookup(idx: np.ndarray) -> np.ndarray:
        asked.append(idx.size)
        return truth[idx]

    for rank in (0, 37, 499):
        value = band_order_statistic(rank + 10, 10, band, tol, lookup)
        assert value == exact[rank]
    assert band_order_statistic(9, 10, band, tol, lookup) is None
    assert band_order_statistic(510, 10, band, tol, lookup) is None
    assert all(n < 50 for n in asked)
