"""Content CI for a motion graph: ``assert_graph_quality`` in your own pytest suite.

Point ``GRAPH`` at the graph.json your pipeline builds (``fvvgraph build matches.json --out
graph.json``) and run ``pytest examples/graph_quality_test.py``; a failing requirement fails the
test with a readable report of every figure. Without a graph.json this example builds a small
stand-in graph so it runs anywhere (``python examples/graph_quality_test.py`` works too).
"""

from __future__ import annotations

import os
from pathlib import Path

from fvvgraph.graph import (
    ClipInfo,
    MotionGraph,
    assert_graph_quality,
    build_graph_arrays,
    prune_graph,
    read_graph,
)

GRAPH = Path(os.environ.get("FVVGRAPH_GRAPH", "graph.json"))


def load_graph() -> MotionGraph:
    if GRAPH.exists():
        return read_graph(GRAPH)
    # stand-in: stand / walk / stop takes joined by four match points (a, i, b, j)
    clips = [ClipInfo("stand_01", 60, 30.0, ("stand",), joints=25),
             ClipInfo("walk_01", 90, 30.0, ("walk",), joints=25),
             ClipInfo("stop_01", 60, 30.0, ("stop",), joints=25)]
    return prune_graph(build_graph_arrays(
        clips, a=[0, 1, 0, 1], i=[40, 70, 10, 15], b=[1, 2, 2, 1], j=[10, 20, 50, 60],
        score=[0.4, 0.6, 0.5, 0.3], yaw=[0.0, 0.1, -0.2, 0.0], offset_x=[0.0, 0.2, 0.0, 0.0],
        offset_z=[0.0, 0.0, 0.3, 0.0]))


def test_graph_quality() -> None:
    assert_graph_quality(
        load_graph(),
        min_kept=0.5,                              # at least half the captured frames are used
        labels=["stand", "walk", "stop"],          # every label reachable from every node
        max_response_frames={"walk": 90, "stop": 120},  # frames until a request is served
        max_components=1,
        require=["cost[p95]<=1.0"],                # the same syntax as `fvvgraph quality --require`
    )


if __name__ == "__main__":
    test_graph_quality()
    print("graph quality requirements hold")
