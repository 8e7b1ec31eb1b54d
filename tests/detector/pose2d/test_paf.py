"""Heatmap + part-affinity-field decoding on analytically drawn maps."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from fvvgraph.detector.pose2d.paf import COCO_18_LIMBS, decode_paf, find_peaks

H, W = 46, 54


def _skeleton(x0: float, y0: float, s: float) -> np.ndarray:
    """A standing COCO-18 person (cells), ``s`` cells tall from head to ankle."""
    rel = {
        0: (0.0, 0.0), 1: (0.0, 0.12), 2: (-0.12, 0.13), 3: (-0.15, 0.3), 4: (-0.16, 0.45),
        5: (0.12, 0.13), 6: (0.15, 0.3), 7: (0.16, 0.45), 8: (-0.07, 0.5), 9: (-0.08, 0.75),
        10: (-0.08, 1.0), 11: (0.07, 0.5), 12: (0.08, 0.75), 13: (0.08, 1.0), 14: (-0.03, -0.03),
        15: (0.03, -0.03), 16: (-0.06, -0.01), 17: (0.06, -0.01),
    }
    return np.array([(x0 + s * dx, y0 + s * dy) for dx, dy in (rel[k] for k in range(18))])


def _draw(people: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    yy, xx = np.mgrid[0:H, 0:W].astype(float)
    heat = np.zeros((H, W, 18))
    fields = np.zeros((H, W, 2 * len(COCO_18_LIMBS)))
    for kp in people:
        for k in range(18):
            g = np.exp(-((xx - kp[k, 0]) ** 2 + (yy - kp[k, 1]) ** 2) / (2 * 0.8**2))
            heat[..., k] = np.maximum(heat[..., k], g)
        for a, b, f in COCO_18_LIMBS:
            d = kp[b] - kp[a]
            length = np.linalg.norm(d)
            u = d / length
            rel_x, rel_y = xx - kp[a, 0], yy - kp[a, 1]
            along = rel_x * u[0] + rel_y * u[1]
            across = np.abs(-rel_x * u[1] + rel_y * u[0])
            on = (along >= -0.5) & (along <= length + 0.5) & (across <= 1.0)
            fields[on, 2 * f] = u[0]
            fields[on, 2 * f + 1] = u[1]
    return heat, fields


def test_two_people_are_separated() -> None:
    a, b = _skeleton(14.0, 6.0, 34.0), _skeleton(40.0, 10.0, 28.0)
    heat, fields = _draw([a, b])
    people = decode_paf(heat, fields, stride=8.0)
    assert len(people) == 2
    got = sorted(range(2), key=lambda n: np.nanmean(people.points[n, :, 0]))
    for n, truth in zip(got, (a, b), strict=True):
        assert_allclose(people.points[n], truth * 8.0 + 3.5, atol=8 * 0.3)
        assert (people.confidence[n] > 0.5).all()


def test_nothing_in_empty_maps() -> None:
    people = decode_paf(np.zeros((H, W, 18)), np.zeros((H, W, 38)))
    assert len(people) == 0
    assert people.points.shape == (0, 18, 2)


def test_weak_fields_do_not_join_parts() -> None:
    # Heatmaps without any limb field: parts cannot be assembled into people.
    heat, _ = _draw([_skeleton(20.0, 6.0, 30.0)])
    assert len(decode_paf(heat, np.zeros((H, W, 38)))) == 0


@settings(max_examples=40, deadline=None)
@given(x=st.floats(3.0, W - 4.0), y=st.floats(3.0, H - 4.0))
def test_peak_is_found_below_one_cell(x: float, y: float) -> None:
    yy, xx = np.mgrid[0:H, 0:W].astype(float)
    g = np.exp(-((xx - x) ** 2 + (yy - y) ** 2) / (2 * 1.5**2))
    (peaks,) = find_peaks(g[..., None], 0.1)
    assert len(peaks) == 1
    assert_allclose(peaks[0, :2], [x, y], atol=0.15)


@pytest.mark.parametrize("threshold", [0.3, 0.9], ids=["low", "high"])
def test_peak_threshold(threshold: float) -> None:
    h = np.zeros((10, 10, 1))
    h[4, 4, 0] = 0.5
    (peaks,) = find_peaks(h, threshold)
    assert len(peaks) == (1 if threshold < 0.5 else 0)
