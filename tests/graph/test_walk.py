"""Random and goal-directed walks."""

from __future__ import annotations

import itertools

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fvvgraph.errors import GraphError, InputError, NoPathError
from fvvgraph.graph.model import MotionGraph
from fvvgraph.graph.prune import prune_graph
from fvvgraph.graph.walk import Planner, Walk, check_walk, plan_walk, random_walk, walk_segments

from .conftest import random_graph


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), walk_seed=st.integers(0, 2**32 - 1),
       frames=st.integers(1, 400), p=st.sampled_from([None, 0.0, 0.3, 1.0]))
def test_random_walks_follow_edges_and_repeat_with_the_seed(seed: int, walk_seed: int,
                                                            frames: int, p: float | None) -> None:
    g = prune_graph(random_graph(seed, 4, 30, 30))
    walk = random_walk(g, frames, rng=walk_seed, p_transition=p)
    check_walk(g, walk)  # raises on a step that is not an edge
    for u, v in zip(walk.nodes[:-1], walk.nodes[1:], strict=True):
        assert g.nx.has_edge(u, v)
    assert sum(b - a for _, a, b in walk_segments(g, walk)) == frames
    assert random_walk(g, frames, rng=walk_seed, p_transition=p) == walk


def test_goal_walk_stand_walk_stop(three_clips: MotionGraph) -> None:
    g = prune_graph(three_clips)
    walk = plan_walk(g, ["stand", "walk", "stop"])
    labels = [g.nx.nodes[n]["labels"][0] for n in walk.nodes]
    assert labels[0] == "stand" and labels[-1] == "stop" and "walk" in labels
    check_walk(g, walk)
    held = plan_walk(g, ["stand", "walk", "stop"], hold=30)
    walk_frames = sum(g.node_frames(n) for n in held.nodes if "walk" in g.nx.nodes[n]["labels"])
    assert walk_frames >= 30


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), cost_weight=st.sampled_from([0.0, 1.0, 5.0]))
def test_single_label_plan_is_optimal(seed: int, cost_weight: float) -> None:
    g = prune_graph(random_graph(seed, 4, 25, 25))
    label = g.labels[0]
    planner = Planner(g, cost_weight=cost_weight, length_weight=1.0)
    start = next(iter(g.nx.nodes))
    path = planner.plan([label], start)
    def weight(u: str, v: str, d: dict) -> float:
        return cost_weight * d["cost"] + g.node_frames(v) / 30.0
    if label in g.nx.nodes[start]["labels"]:
        assert path == [start]
        return
    h = g.nx.copy()
    for n in planner.graph.nodes_with_label(label):
        h.add_edge(n, "GOAL", cost=0.0)
    best = nx.dijkstra_path_length(h, start, "GOAL",
                                   weight=lambda u, v, d: 0.0 if v == "GOAL" else weight(u, v, d))
    got = sum(weight(u, v, g.nx.edges[u, v]) for u, v in itertools.pairwise(path))
    assert got == pytest.approx(best)
    assert label in g.nx.nodes[path[-1]]["labels"]


def test_errors_name_the_node_and_label(three_clips: MotionGraph) -> None:
    with pytest.raises(InputError, match=r"label 'run': .* labels are \['stand', 'stop', 'walk'\]"):
        plan_walk(three_clips, "run")
    # unpruned: stop_01's last node leads nowhere
    with pytest.raises(NoPathError, match="no path from node 'stop_01:46-50' to label 'walk'"):
        plan_walk(three_clips, "walk", start="stop_01:46-50")
    with pytest.raises(GraphError, match="has no way out"):
        random_walk(three_clips, 500, rng=1, start="stop_01:46-50")
    with pytest.raises(GraphError, match="no node 'nowhere:0-1'"):
        plan_walk(three_clips, "walk", start="nowhere:0-1")
    with pytest.raises(GraphError, match="walk step 0: no edge from node 'stand_01:0-11'"):
        check_walk(three_clips, Walk(("stand_01:0-11", "walk_01:0-11")))
    with pytest.raises(InputError, match="'frames' must be a positive integer"):
        random_walk(three_clips, 0)


def test_walk_cut_to_frames(three_clips: MotionGraph) -> None:
    g = prune_graph(three_clips)
    walk = random_walk(g, 37, rng=np.random.default_rng(3))
    segs = walk_segments(g, walk)
    assert sum(b - a for _, a, b in segs) == 37
    assert walk.parameters["frames"] == 37
