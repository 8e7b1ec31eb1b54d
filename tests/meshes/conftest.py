"""A small graph over the real walking take and its reconstructed meshes (the virtual studio's).

Two clips cut from ``test.bvh`` (frames 1000-1090 and 2000-2090 of the take), four nodes, a
strongly connected cycle of transitions with blends, and the studio's reconstruction of every
frame the graph needs (with the skirt) at a coarse pitch, so the tests stay fast; the default
pitch is tested on its own in ``test_reconstruct.py``.
"""

from __future__ import annotations

from pathlib import Path

import networkx as nx
import numpy as np
import pytest

from fvvgraph.clip import Clip, save_clip
from fvvgraph.graph.model import CONTINUATION, TRANSITION, ClipInfo, MotionGraph, node_id

TAKE_START = {"walk_a": 1000, "walk_b": 2000}
LENGTH = 90
NODES = {"a0": ("walk_a", 0, 45), "a1": ("walk_a", 45, 90), "b0": ("walk_b", 0, 40),
         "b1": ("walk_b", 40, 90)}
#: Re-meshing pitch of the fixture's meshes, metres (about 3k triangles a frame).
TEST_PITCH = 0.045


@pytest.fixture(scope="session")
def take(mocap_takes: list[Path]) -> Clip:
    from fvvgraph.io.bvh import read_bvh

    return read_bvh(mocap_takes[0])


@pytest.fixture(scope="session")
def clips(take: Clip) -> dict[str, Clip]:
    return {name: take.slice(start, start + LENGTH, name=name, labels=("walk",))
            for name, start in TAKE_START.items()}


def _transition(clips: dict[str, Clip], u: str, v: str, blend: int) -> dict[str, object]:
    from fvvgraph.detector.matching.align import yaw_align

    cu, _, su = NODES[u]
    cv, sv, _ = NODES[v]
    src = clips[cu].positions[min(su, LENGTH - 1)]
    dst = clips[cv].positions[sv]
    yaw, offset = yaw_align(src, dst, translation="floor")
    cost = float(np.nansum(np.linalg.norm(src - dst, axis=-1)))
    return {"kind": TRANSITION, "cost": cost, "cost_per_joint_mm": 1000 * cost / src.shape[0],
            "yaw": float(yaw), "offset": (float(offset[0]), float(offset[2])), "blend": blend}


@pytest.fixture(scope="session")
def graph_files(clips: dict[str, Clip], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """graph.json (with its clips' .npz beside it)."""
    from fvvgraph.graph.io import write_graph

    folder = tmp_path_factory.mktemp("graph")
    paths = {n: save_clip(c, folder / f"{n}.npz") for n, c in clips.items()}
    g = nx.DiGraph()
    for clip, start, stop in NODES.values():
        g.add_node(node_id(clip, start, stop), clip=clip, start=start, stop=stop,
                   labels=("walk",))
    ids = {k: node_id(*v) for k, v in NODES.items()}
    still = {"kind": CONTINUATION, "cost": 0.0, "cost_per_joint_mm": 0.0, "yaw": 0.0,
             "offset": (0.0, 0.0), "blend": 0}
    g.add_edge(ids["a0"], ids["a1"], **still)
    g.add_edge(ids["b0"], ids["b1"], **still)
    for u, v, blend in (("a1", "b0", 8), ("b1", "a0", 6), ("a0", "b1", 4)):
        g.add_edge(ids[u], ids[v], **_transition(clips, u, v, blend))
    infos = [ClipInfo(name, LENGTH, 30.0, ("walk",), path=str(paths[name]), joints=22,
                      layout=clips[name].layout.name, take="test", take_start=start)
             for name, start in TAKE_START.items()]
    return write_graph(MotionGraph(g, infos), folder / "graph.json")


@pytest.fixture(scope="session")
def graph(graph_files: Path) -> MotionGraph:
    from fvvgraph.graph.io import read_graph

    return read_graph(graph_files)


@pytest.fixture(scope="session")
def meshes(take: Clip, graph: MotionGraph, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """MESHES/test/frame_NNNNNN.ply for every frame the graph needs, with the skirt."""
    from fvvgraph.graph.meshes import needed_take_frames
    from fvvgraph.studio.reconstruct import reconstruct_takes

    root = tmp_path_factory.mktemp("meshes")
    reconstruct_takes({"test": take}, needed_take_frames(graph), root, skirt=True,
                      pitch=TEST_PITCH)
    return root
