"""Real clips and a small motion graph over them for the exporter tests.

The clips are cut from the real walking take ``test.bvh`` (22 joints, 30 fps) and from the Pose2Sim
balancing trial triangulated by fvvgraph (BODY_25B, noisy bone lengths, missing joints). The graph
is assembled by hand (yaw/offset from the package's yaw-only Kabsch) so the tests do not depend on
the graph builder's thresholds; it has a cut, blends shorter and longer than their target node,
and a transition into a clip's first frame.
"""

from __future__ import annotations

from pathlib import Path

import networkx as nx
import numpy as np
import pytest

from fvvgraph.clip import Clip
from fvvgraph.graph.model import CONTINUATION, TRANSITION, ClipInfo, MotionGraph, node_id
from fvvgraph.graph.walk import Walk

TAKE_START = {"walk_a": 1000, "walk_b": 2000}
LENGTH = {"walk_a": 150, "walk_b": 120}


@pytest.fixture(scope="session")
def take(mocap_takes: list[Path]) -> Clip:
    from fvvgraph.io.bvh import read_bvh

    return read_bvh(mocap_takes[0])


@pytest.fixture(scope="session")
def graph_clips(take: Clip) -> dict[str, Clip]:
    return {name: take.slice(start, start + LENGTH[name], name=name, labels=("walk",))
            for name, start in TAKE_START.items()}


@pytest.fixture(scope="session")
def triangulated(pose2sim_demo: Path) -> Clip:
    """The balancing trial triangulated (BODY_25B; bone lengths vary, ~10 % joints missing)."""
    from fvvgraph.detector.triangulation.triangulate import triangulate_keypoints
    from fvvgraph.io.capture import open_capture

    capture = open_capture(pose2sim_demo)
    keypoints = capture.read_take(capture.take_names[0], layout="BODY_25B")
    clip, _ = triangulate_keypoints(keypoints, capture.cameras)
    return clip


def _edge(clips: dict[str, Clip], u: tuple[str, int, int], v: tuple[str, int, int],
          blend: int) -> dict[str, object]:
    from fvvgraph.detector.matching.align import yaw_align

    src = clips[u[0]].positions[u[2] - 1]
    dst = clips[v[0]].positions[max(v[1] - 1, 0)]
    yaw, offset = yaw_align(src, dst, translation="floor")
    cost = float(np.nansum(np.linalg.norm(src - dst, axis=-1)))
    return {"kind": TRANSITION, "cost": cost, "cost_per_joint_mm": 1000 * cost / src.shape[0],
            "yaw": float(yaw), "offset": (float(offset[0]), float(offset[2])), "blend": blend}


NODES = {"a0": ("walk_a", 0, 60), "a1": ("walk_a", 60, 150), "b0": ("walk_b", 0, 40),
         "b1": ("walk_b", 40, 120)}


@pytest.fixture(scope="session")
def graph(graph_clips: dict[str, Clip]) -> MotionGraph:
    g = nx.DiGraph()
    for clip, start, stop in NODES.values():
        g.add_node(node_id(clip, start, stop), clip=clip, start=start, stop=stop, labels=("walk",))
    ids = {k: node_id(*v) for k, v in NODES.items()}
    continuation = {"kind": CONTINUATION, "cost": 0.0, "cost_per_joint_mm": 0.0, "yaw": 0.0,
                    "offset": (0.0, 0.0), "blend": 0}
    g.add_edge(ids["a0"], ids["a1"], **continuation)
    g.add_edge(ids["b0"], ids["b1"], **continuation)
    for u, v, blend in (("a0", "b1", 6), ("b1", "a0", 0), ("a1", "b0", 50), ("b1", "a1", 4)):
        g.add_edge(ids[u], ids[v], **_edge(graph_clips, NODES[u], NODES[v], blend))
    infos = [ClipInfo(name, LENGTH[name], 30.0, ("walk",), joints=22, layout="test", take="test",
                      take_start=TAKE_START[name]) for name in TAKE_START]
    return MotionGraph(g, infos)


@pytest.fixture(scope="session")
def walk() -> Walk:
    """a0 → b1 (blend 6) → a0 (cut) → a1 → b0 (blend 50 > 40 frames: runs into b1) → b1."""
    return Walk(tuple(node_id(*NODES[k]) for k in ("a0", "b1", "a0", "a1", "b0", "b1")))
