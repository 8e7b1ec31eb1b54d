"""Synthetic walking clips and a strict MatchSet comparison for the engine's tests."""

from __future__ import annotations

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.io.matchfile import MatchSet
from fvvgraph.skeleton import SkeletonLayout

LAYOUT = SkeletonLayout("test6", tuple(f"j{k}" for k in range(6)), (-1, 0, 1, 2, 0, 4))


def walk(rng: np.random.Generator, frames: int, name: str, *, missing: float = 0.0,
         yaw: float = 0.7, layout: SkeletonLayout = LAYOUT) -> Clip:
    """A noisy periodic 'walk', turned by ``yaw`` and moved; ``missing`` joints are NaN."""
    n = layout.n_joints
    base = rng.normal(size=(n, 3)) * 0.3 + [0.0, 1.0, 0.0]
    swing = rng.normal(size=(n, 3)) * 0.1
    t = 2 * np.pi * np.arange(frames) / rng.uniform(15, 30)
    pos = base + np.sin(t)[:, None, None] * swing + rng.normal(size=(frames, n, 3)) * 0.01
    c, s = np.cos(yaw), np.sin(yaw)
    pos = pos @ np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]]) + [3.0, 0.0, -2.0]
    if missing:
        pos[rng.random((frames, n)) < missing] = np.nan
    return Clip(pos, np.ones((frames, n)), 30.0, name, layout)


def assert_same_matchset(direct: MatchSet, fast: MatchSet) -> None:
    """Same clips, parameters, pairs (counts and best cells), match cells in the same order,
    transforms and scores: bit for bit (both decide and round on canonical scores)."""
    assert fast.clips == direct.clips
    # repr compares NaN (an unresolved quantile) with NaN as equal, unlike ==.
    assert repr(dict(fast.parameters)) == repr(dict(direct.parameters))
    assert fast.pairs == direct.pairs
    for key in ("a", "i", "b", "j", "score", "yaw", "offset_x", "offset_z"):
        np.testing.assert_array_equal(fast.matches[key], direct.matches[key], err_msg=key)
