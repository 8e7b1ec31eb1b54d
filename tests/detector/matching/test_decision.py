"""The decision rule: fast values decide only where they are clear; canonical ones settle."""

from __future__ import annotations

import numpy as np

from fvvgraph.detector.matching.decision import (
    border_minima,
    minimum_tests,
    round_scores,
    settle_best,
    settle_matches,
)


class _StaticTaps:
    """A scorer over a given static matrix (the canonical scorer's ``taps`` contract)."""

    def __init__(self, static: np.ndarray) -> None:
        self.static = static
        self.shape = static.shape

    def taps(self, ii: np.ndarray, jj: np.ndarray, shifts: np.ndarray) -> np.ndarray:
        sh = np.asarray(shifts)
        sh = np.broadcast_to(sh[:, None], (sh.size, ii.size)) if sh.ndim == 1 else sh
        out = np.full(ii.size, np.nan)
        for k in range(ii.size):
            vals = [self.static[ii[k] + s, jj[k] + s] for s in sh[:, k]
                    if 0 <= ii[k] + s < self.shape[0] and 0 <= jj[k] + s < self.shape[1]]
            if vals:
                out[k] = np.mean(vals)
        return out


def test_rounding_settles_values_near_a_boundary() -> None:
    fast = np.array([0.123465, 0.200004, 0.3])  # the first sits on a boundary
    canonical = np.array([0.1234650001, 0.200004, 0.3])
    asked: list[np.ndarray] = []

    def exact(idx: np.ndarray) -> np.ndarray:
        asked.append(idx)
        return canonical[idx]

    got = round_scores(fast, 1e-9, None, exact)
    assert got.tolist() == [0.12347, 0.2, 0.3]
    assert [a.tolist() for a in asked] == [[0]]
    # A settled value is canonical already: never asked again.
    asked.clear()
    round_scores(fast, 1e-9, np.array([True, False, False]), exact)
    assert asked == []


def test_best_breaks_ties_by_cell_order_on_canonical_values() -> None:
    cells = np.array([40, 7, 12, 90])
    fast = np.array([1.0, 1.0 + 1e-12, 1.0 - 1e-12, 2.0])  # within 2 tol: all three unsure
    canonical = {40: 1.0, 7: 1.0, 12: 1.0 + 1e-15, 90: 2.0}
    found = settle_best(cells, fast, 1e-9, lambda c: np.array([canonical[k] for k in c]))
    assert found == (7, 1.0)


def test_threshold_and_minimum_ties_are_settled_canonically() -> None:
    shape = (3, 3)
    # Cell 4 (the centre) is within tol of the cut and tied with its right neighbour 5.
    values = np.array([1.0, 1.0])
    cells = np.array([4, 0])
    neighbours = np.full((2, 8), np.inf)
    neighbours[0, 4] = 1.0 + 1e-12  # bit 4 is (0, +1): cell 5
    not_min, ties = minimum_tests(values, neighbours, 1e-9)
    assert not not_min.any() and ties.tolist() == [1 << 4, 0]
    canonical = {4: 1.0, 5: 1.0 - 1e-15, 0: 1.0}
    kept, _, settled = settle_matches(shape, cells, values, ties, 1.0 + 1e-10, 1e-9, True,
                                      lambda c: np.array([canonical[k] for k in c]))
    assert kept.tolist() == [0]  # 4 loses to 5, canonically lower
    assert settled.tolist() == [True]


def test_a_cell_on_the_edge_must_be_a_minimum_with_its_own_taps() -> None:
    static = np.full((6, 6), 5.0)
    static[0, 2] = 1.0  # a dip on the top edge
    static[1, 3] = 3.0
    static[2, 4] = 0.0  # the window of (1, 3) reaches a lower cell
    scorer = _StaticTaps(static)
    # With window 1: (0, 2) averages taps 0, +1 = (1.0 + 3.0) / 2 = 2.0; its neighbour (1, 3)
    # over the same taps averages (3.0 + 0.0) / 2 = 1.5: lower, so (0, 2) is no minimum.
    cell = np.array([0 * 6 + 2])
    assert border_minima(scorer, cell, 1).tolist() == [False]  # type: ignore[arg-type]
    static[2, 4] = 5.0
    assert border_minima(scorer, cell, 1).tolist() == [True]  # type: ignore[arg-type]
    inner = np.array([3 * 6 + 3])  # a whole window: not tested here
    assert border_minima(scorer, inner, 1).tolist() == [True]  # type: ignore[arg-type]
