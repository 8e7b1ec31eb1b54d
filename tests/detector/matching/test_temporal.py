"""The temporal filter against a direct loop, borders and NaN cells included."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from fvvgraph.detector.matching.temporal import temporal_filter
from fvvgraph.errors import InputError


def _direct(d: np.ndarray, t: int) -> np.ndarray:
    rows, cols = d.shape
    out = np.full(d.shape, np.nan)
    for i in range(rows):
        for j in range(cols):
            cells = [d[i + s, j + s] for s in range(-t, t + 1)
                     if 0 <= i + s < rows and 0 <= j + s < cols and not np.isnan(d[i + s, j + s])]
            if cells:
                out[i, j] = sum(cells) / len(cells)
    return out


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), rows=st.integers(1, 14), cols=st.integers(1, 14),
       window=st.integers(0, 6), nan_share=st.sampled_from([0.0, 0.2, 0.7, 1.0]))
def test_equals_direct_loop(seed: int, rows: int, cols: int, window: int,
                            nan_share: float) -> None:
    rng = np.random.default_rng(seed)
    d = rng.uniform(0, 3, size=(rows, cols))
    d[rng.random(d.shape) < nan_share] = np.nan
    got = temporal_filter(d, window)
    want = _direct(d, window)
    assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    assert np.array_equal(np.isnan(got), np.isnan(want))


def test_paper_window_on_a_known_matrix() -> None:
    d = np.arange(25.0).reshape(5, 5)
    out = temporal_filter(d, 2)
    assert out[2, 2] == np.mean([0, 6, 12, 18, 24])
    assert out[0, 0] == np.mean([0, 6, 12])  # border: only the cells that exist
    assert out[0, 4] == 4.0  # a corner cell has no diagonal neighbours


def test_window_zero_is_a_copy() -> None:
    d = np.array([[1.0, np.nan], [3.0, 4.0]])
    out = temporal_filter(d, 0)
    assert out is not d
    assert np.array_equal(out, d, equal_nan=True)
    out[0, 0] = 9.0
    assert d[0, 0] == 1.0


def test_symmetric_input_stays_exactly_symmetric(rng: np.random.Generator) -> None:
    d = rng.uniform(size=(30, 30))
    d = d + d.T
    d[3, 7] = d[7, 3] = np.nan
    out = temporal_filter(d, 3)
    assert np.array_equal(out, out.T, equal_nan=True)


@pytest.mark.parametrize("window", [-1, 1.5, True], ids=["negative", "fraction", "bool"])
def test_bad_window_raises(window: object) -> None:
    with pytest.raises(InputError, match="'window' must be an integer >= 0"):
        temporal_filter(np.zeros((3, 3)), window)  # type: ignore[arg-type]


def test_bad_matrix_raises() -> None:
    with pytest.raises(InputError, match=r"\(Fa, Fb\) matrix"):
        temporal_filter(np.zeros(3), 2)
