"""Synthetic BODY_25 performers and a tiny motion graph over them, for player tests.

Two clips that look nothing alike, so a test can tell from the pixels which one is on show:
``walk_01`` walks along +Z with its arms down, ``cheer_01`` stands with both hands above its head.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fvvgraph.clip import Clip, save_clip
from fvvgraph.graph.build import build_graph_arrays
from fvvgraph.graph.model import ClipInfo, MotionGraph
from fvvgraph.graph.prune import prune_graph
from fvvgraph.skeleton import BODY_25

FPS = 30.0

_BASE = {
    "MidHip": (0.0, 1.0, 0.0), "Neck": (0.0, 1.5, 0.0), "Nose": (0.0, 1.65, 0.06),
    "RShoulder": (-0.2, 1.48, 0.0), "LShoulder": (0.2, 1.48, 0.0),
    "RHip": (-0.1, 1.0, 0.0), "LHip": (0.1, 1.0, 0.0),
    "RKnee": (-0.1, 0.55, 0.0), "LKnee": (0.1, 0.55, 0.0),
    "RAnkle": (-0.1, 0.1, 0.0), "LAnkle": (0.1, 0.1, 0.0),
    "REye": (-0.03, 1.7, 0.05), "LEye": (0.03, 1.7, 0.05),
    "REar": (-0.07, 1.68, 0.0), "LEar": (0.07, 1.68, 0.0),
    "LBigToe": (0.12, 0.02, 0.15), "LSmallToe": (0.16, 0.02, 0.13), "LHeel": (0.1, 0.02, -0.05),
    "RBigToe": (-0.12, 0.02, 0.15), "RSmallToe": (-0.16, 0.02, 0.13), "RHeel": (-0.1, 0.02, -0.05),
}
_ARMS_DOWN = {"RElbow": (-0.22, 1.2, 0.0), "RWrist": (-0.24, 0.95, 0.0),
              "LElbow": (0.22, 1.2, 0.0), "LWrist": (0.24, 0.95, 0.0)}
_ARMS_UP = {"RElbow": (-0.3, 1.75, 0.0), "RWrist": (-0.35, 2.0, 0.0),
            "LElbow": (0.3, 1.75, 0.0), "LWrist": (0.35, 2.0, 0.0)}


def pose(arms_up: bool = False) -> np.ndarray:
    """``(25, 3)`` BODY_25 pose, metres, facing +Z with its left side towards +X."""
    joints = {**_BASE, **(_ARMS_UP if arms_up else _ARMS_DOWN)}
    return np.array([joints[name] for name in BODY_25.joints], dtype=np.float64)


def walk_clip(frames: int = 60, speed: float = 1.0) -> Clip:
    """Walking along +Z at ``speed`` m/s, legs swinging; arms down."""
    t = np.arange(frames) / FPS
    positions = np.repeat(pose(False)[None], frames, axis=0)
    swing = 0.18 * np.sin(2 * np.pi * 1.0 * t)
    for name, sign in (("LKnee", 1), ("LAnkle", 2), ("RKnee", -1), ("RAnkle", -2)):
        positions[:, BODY_25.index(name), 2] += sign * swing / 2
    positions[:, :, 2] += speed * t[:, None]
    return Clip(positions, np.ones(positions.shape[:2]), FPS, "walk_01", BODY_25, ("walk",))


def cheer_clip(frames: int = 60) -> Clip:
    """Standing at the origin with both hands up, swaying a little."""
    t = np.arange(frames) / FPS
    positions = np.repeat(pose(True)[None], frames, axis=0)
    positions[:, :, 0] += 0.02 * np.sin(2 * np.pi * 0.5 * t)[:, None]
    return Clip(positions, np.ones(positions.shape[:2]), FPS, "cheer_01", BODY_25, ("cheer",))


def tiny_graph(blend_seconds: float = 0.2, folder: Path | None = None,
               ) -> tuple[MotionGraph, dict[str, Clip]]:
    """A pruned graph: walk loops on itself, walk ↔ cheer both ways, cheer loops on itself.

    With ``folder``, the clips are saved there as ``.npz`` and the graph records their paths.
    """
    walk, cheer = walk_clip(), cheer_clip()
    paths = {c.name: "" for c in (walk, cheer)}
    if folder is not None:
        for c in (walk, cheer):
            paths[c.name] = str(save_clip(c, folder / f"{c.name}.npz"))
    infos = [ClipInfo(c.name, c.n_frames, c.fps, c.labels, path=paths[c.name], joints=25,
                      layout="BODY_25") for c in (walk, cheer)]
    # T(b[j]) ≈ a[i]: walk's root moves +Z by 1/30 m a frame, cheer stays at the origin.
    a = [0, 0, 1]
    i = [50, 40, 50]
    b = [0, 1, 1]
    j = [10, 30, 5]
    oz = [40 / FPS, 40 / FPS, 0.0]
    graph = build_graph_arrays(infos, a, i, b, j, [0.5, 0.8, 0.3], [0.0, 0.0, 0.0], [0.0] * 3,
                               oz, blend_seconds=blend_seconds)
    return prune_graph(graph, "largest"), {walk.name: walk, cheer.name: cheer}


def read_video(path: Path) -> tuple[int, tuple[int, int], float]:
    """Decode an MP4 for real: ``(frames, (width, height), fps)``."""
    import av

    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        frames = sum(1 for _ in container.decode(stream))
        return frames, (stream.width, stream.height), float(stream.average_rate)
