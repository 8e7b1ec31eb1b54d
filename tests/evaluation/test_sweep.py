"""The camera sweep's subsets and its reading of where the AUC stops changing."""

from __future__ import annotations

import numpy as np
import pytest

from fvvgraph.evaluation.sweep import ring_order, stable_from, sweep_picks
from fvvgraph.studio.rig import cylinder_rig


def test_ring_order_follows_the_azimuth() -> None:
    cams = list(cylinder_rig(10).values())
    order = ring_order(cams)
    centres = np.array([cams[i].center for i in order])
    azimuth = np.unwrap(np.arctan2(centres[:, 0], centres[:, 2]))
    assert np.all(np.diff(azimuth) > 0)
    assert sorted(order.tolist()) == list(range(10))


def test_subsets_spread_evenly_or_over_one_half() -> None:
    ring = np.arange(50)
    even = sweep_picks(ring, 8, "even")
    assert len(set(even.tolist())) == 8
    assert np.ptp(np.diff(even)) <= 1  # gaps differ by at most one camera
    side = sweep_picks(ring, 8, "one side")
    assert side.max() < 25 and len(set(side.tolist())) == 8
    assert sweep_picks(ring, 50, "one side") is None  # the half holds 25
    assert sweep_picks(ring, 50, "even").tolist() == list(range(50))
    with pytest.raises(ValueError, match="spread"):
        sweep_picks(ring, 4, "two sides")


def test_stable_from_is_the_count_after_the_last_departure() -> None:
    rows = [{"cameras": n, "auc": a} for n, a in
            ((4, 0.90), (8, 0.957), (16, 0.97), (24, 0.962), (50, 0.965))]
    assert stable_from(rows, "auc") == 8
    # a count that departs again resets it: 16 is off by more than 0.01
    rows[2]["auc"] = 0.99
    assert stable_from(rows, "auc") == 24
    assert stable_from([{"cameras": 4, "auc": None}], "auc") is None
