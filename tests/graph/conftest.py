"""Fixtures for the motion graph tests: hand-made graphs, random match tables, synthetic clips."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from fvvgraph.clip import Clip, save_clip
from fvvgraph.graph.build import build_graph_arrays
from fvvgraph.graph.model import ClipInfo, MotionGraph
from fvvgraph.skeleton import SkeletonLayout

LAYOUT = SkeletonLayout("stick", ("Hips", "LHip", "RHip", "Head"), (-1, 0, 0, 0))
FPS = 30.0


def random_graph(seed: int, n_clips: int, max_frames: int, n_matches: int) -> MotionGraph:
    """Unpruned graph from random clips and match points (labels from a small pool)."""
    rng = np.random.default_rng(seed)
    pool = ("stand", "walk", "stop", "turn")
    frames = rng.integers(3, max_frames + 1, n_clips)
    clips = [ClipInfo(f"c{k}", int(f), FPS, (pool[int(rng.integers(len(pool)))],), joints=4)
             for k, f in enumerate(frames)]
    a = rng.integers(0, n_clips, n_matches)
    b = rng.integers(0, n_clips, n_matches)
    i = (rng.random(n_matches) * frames[a]).astype(int)
    j = (rng.random(n_matches) * frames[b]).astype(int)
    same = (a == b) & (i == j)
    j[same] = (j[same] + 1) % frames[b[same]]
    keep = ~((a == b) & (i == j))
    a, i, b, j = a[keep], i[keep], b[keep], j[keep]
    m = len(a)
    return build_graph_arrays(clips, a, i, b, j, rng.random(m) * 2, rng.uniform(-3, 3, m),
                              rng.normal(size=m), rng.normal(size=m))


@pytest.fixture
def three_clips() -> MotionGraph:
    """stand_01 (60), walk_01 (90), stop_01 (50) with four hand-placed match points."""
    clips = [ClipInfo("stand_01", 60, FPS, ("stand",), joints=4),
             ClipInfo("walk_01", 90, FPS, ("walk",), joints=4),
             ClipInfo("stop_01", 50, FPS, ("stop",), joints=4)]
    # (a, i, b, j): stand 40 ~ walk 10, walk 60 ~ stop 5, walk 20 ~ walk 70, stand 10 ~ stop 45
    return build_graph_arrays(clips, [0, 1, 1, 0], [40, 60, 20, 10], [1, 2, 1, 2],
                              [10, 5, 70, 45], [0.5, 0.6, 0.3, 0.7], [0.1, 0.2, 0.0, -0.3],
                              [0.1, 0.0, 0.0, 0.5], [0.0, 0.2, 0.0, 0.0])


def walking_clip(name: str, frames: int, *, yaw: float = 0.0, offset: tuple[float, float] = (0, 0),
                 phase: float = 0.0, speed: float = 1.0, labels: tuple[str, ...] = ()) -> Clip:
    """A stick figure walking along its +Z at ``speed`` m/s with a swaying head, then moved by
    ``T(p) = R_y(yaw) p + offset`` (so clips are exact floor-transformed copies)."""
    t = (np.arange(frames) + phase) / FPS
    root = np.stack([np.zeros_like(t), np.full_like(t, 0.9), speed * t], axis=1)
    sway = 0.05 * np.sin(2 * np.pi * t)
    side = np.array([0.1, 0.0, 0.0])
    head = np.stack([sway, np.full_like(t, 0.8), np.zeros_like(t)], axis=1)
    pos = np.stack([root, root + side, root - side, root + head], axis=1)
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    pos = pos @ rot.T + [offset[0], 0.0, offset[1]]
    return Clip(pos, np.ones(pos.shape[:2]), FPS, name, LAYOUT, labels=labels)


@pytest.fixture
def graph_factory() -> Callable[..., MotionGraph]:
    return random_graph


@pytest.fixture
def clip_files(tmp_path: Path) -> Callable[[list[Clip]], list[Path]]:
    """Save clips as .npz under tmp_path/clips and return their paths."""
    def save(clips: list[Clip]) -> list[Path]:
        return [save_clip(c, tmp_path / "clips" / f"{c.name}.npz") for c in clips]
    return save


@pytest.fixture
def make_walking_clip() -> Callable[..., Clip]:
    return walking_clip
