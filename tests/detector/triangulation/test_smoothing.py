"""Gap filling (short interior gaps only, with a mask) and the zero-phase low-pass filter."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from fvvgraph.clip import Clip
from fvvgraph.detector.triangulation.smoothing import fill_gaps, lowpass, nan_runs, smooth_clip
from fvvgraph.errors import InputError
from fvvgraph.skeleton import SkeletonLayout


def _track(values: np.ndarray) -> np.ndarray:
    """``(F,)`` values -> ``(F, 1, 3)`` positions (the same track on every axis)."""
    return np.repeat(np.asarray(values, dtype=np.float64)[:, None, None], 3, axis=2)


def test_nan_runs():
    assert nan_runs(np.array([0, 1, 1, 0, 1], dtype=bool)) == [(1, 3), (4, 5)]
    assert nan_runs(np.zeros(3, dtype=bool)) == []


@pytest.mark.parametrize("method", ["linear", "cubic"], ids=["linear", "cubic"])
def test_only_interior_gaps_up_to_max_gap_are_filled(method):
    t = np.arange(30, dtype=np.float64)
    pos = _track(0.01 * t)
    missing = np.zeros(30, dtype=bool)
    missing[[0, 1]] = True  # start: never extrapolated
    missing[5:8] = True  # 3 frames: filled
    missing[12:17] = True  # 5 frames: too long
    missing[29] = True  # end: never extrapolated
    pos[missing] = np.nan
    out, filled = fill_gaps(pos, 3, method=method)
    assert_array_equal(filled[:, 0], np.isin(t, [5, 6, 7]))
    assert_allclose(out[5:8, 0], _track(0.01 * t[5:8])[:, 0], atol=1e-12)  # linear motion: exact
    assert np.isnan(out[missing & ~filled[:, 0], 0]).all()
    assert_array_equal(out[~missing], pos[~missing])
    assert np.isnan(pos[5:8]).all()  # the input is not modified


def test_cubic_fill_follows_a_cubic_exactly():
    t = np.arange(20, dtype=np.float64)
    pos = _track(1e-3 * (t ** 3 - 10 * t ** 2 + t))
    truth = pos.copy()
    pos[8:11] = np.nan
    out, _ = fill_gaps(pos, 4)
    assert_allclose(out, truth, atol=1e-9)
    lin, _ = fill_gaps(pos, 4, method="linear")
    assert np.abs(lin - truth).max() > 1e-3


def test_max_gap_zero_fills_nothing():
    pos = _track(np.arange(6.0))
    pos[2] = np.nan
    out, filled = fill_gaps(pos, 0)
    assert not filled.any() and np.isnan(out[2]).all()


@settings(max_examples=30, deadline=None)
@given(data=st.lists(st.one_of(st.none(), st.floats(-2, 2)), min_size=1, max_size=40),
       max_gap=st.integers(0, 6))
def test_known_values_never_change_and_long_gaps_stay_missing(data, max_gap):
    values = np.array([np.nan if v is None else v for v in data])
    pos = _track(values)
    out, filled = fill_gaps(pos, max_gap)
    known = np.isfinite(values)
    assert_array_equal(out[known], pos[known])
    assert not filled[known].any()
    for a, b in nan_runs(~known):
        inside = a > 0 and b < len(values) and b - a <= max_gap
        assert filled[a:b, 0].all() == inside
        assert np.isfinite(out[a:b]).all() == inside


@pytest.mark.parametrize(("fps", "cutoff"), [(29.97, 6.5), (60.0, 2.25)], ids=["ntsc", "60fps"])
def test_lowpass_halves_a_sine_at_its_fractional_cutoff(fps, cutoff):
    # Butterworth |H(fc)|² = 1/2 and the forward-backward pass squares |H|: amplitude 1/2 at fc.
    t = np.arange(int(40 * fps)) / fps
    pos = _track(np.sin(2 * np.pi * cutoff * t))
    out = lowpass(pos, fps, cutoff)
    middle = slice(len(t) // 4, 3 * len(t) // 4)
    assert_allclose(np.abs(out[middle, 0, 0]).max(), 0.5, rtol=0.03)


def test_lowpass_keeps_slow_motion_without_lag_and_removes_jitter():
    fps = 30.0
    t = np.arange(300) / fps
    slow = np.sin(2 * np.pi * 0.5 * t)
    jitter = 0.05 * np.sin(2 * np.pi * 12.0 * t)
    out = lowpass(_track(slow + jitter), fps, 4.0)[:, 0, 0]
    assert_allclose(out[30:-30], slow[30:-30], atol=2e-3)


def test_lowpass_filters_nan_free_stretches_separately():
    fps = 30.0
    pos = _track(np.concatenate([np.zeros(40), [np.nan] * 5, np.ones(40)]))
    out = lowpass(pos, fps, 3.0)
    assert np.isnan(out[40:45]).all()
    assert_allclose(out[:40], 0.0, atol=1e-12)  # no bleeding across the gap
    assert_allclose(out[45:], 1.0, atol=1e-12)


@pytest.mark.parametrize(("fps", "cutoff", "message"),
                         [(30.0, 15.0, r"in \(0, 15\) Hz"), (30.0, 0.0, r"in \(0, 15\) Hz"),
                          (0.0, 1.0, "'fps' must be a positive number")],
                         ids=["nyquist", "zero", "fps"])
def test_lowpass_refuses_impossible_cutoffs(fps, cutoff, message):
    with pytest.raises(InputError, match=message):
        lowpass(_track(np.zeros(10)), fps, cutoff)


def test_fill_gaps_refuses_bad_options():
    with pytest.raises(InputError, match=r"'method' must be one of \['cubic', 'linear'\]"):
        fill_gaps(_track(np.zeros(4)), 2, method="spline")
    with pytest.raises(InputError, match="'max_gap' must be an integer >= 0"):
        fill_gaps(_track(np.zeros(4)), -1)


def test_smooth_clip_marks_filled_joints_and_says_what_it_did():
    layout = SkeletonLayout("one", ("Root",), (-1,))
    pos = _track(np.linspace(0, 1, 50))
    pos[10:12] = np.nan
    conf = np.full((50, 1), 0.8)
    conf[9], conf[12] = 0.6, 1.0
    clip = Clip(pos, conf, 30.0, "take", layout, source="cap")
    out = smooth_clip(clip, max_gap=2, cutoff_hz=5.0)
    assert_array_equal(out.extras["filled"][:, 0], np.isin(np.arange(50), [10, 11]))
    assert np.isfinite(out.positions).all()
    assert_allclose(out.confidence[10:12, 0], [0.6 + 0.4 / 3, 0.6 + 0.8 / 3])
    assert "filled gaps <= 2 frames" in out.source and "low-pass 5 Hz" in out.source
