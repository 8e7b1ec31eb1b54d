"""Acceptance on the real walking takes: segmented, matched, built, pruned, walked."""

from __future__ import annotations

from pathlib import Path

import networkx as nx
import pytest

from fvvgraph.graph import (
    assert_graph_quality,
    build_graph,
    frame_budget,
    matchset_table,
    plan_walk,
    walk_frames,
)


@pytest.fixture(scope="module")
def real_graph(mocap_takes: list[Path]):
    from fvvgraph.detector.matching.matchpoints import find_match_points
    from fvvgraph.detector.segment import segment_take
    from fvvgraph.io.mocap import read_clip_file

    take = read_clip_file(mocap_takes[0]).slice(0, 2400, name="test")  # the first 80 s
    clips = segment_take(take)
    matches = find_match_points(clips, "default")
    return build_graph(matchset_table(matches), clips=clips), {c.name: c for c in clips}


def test_transitions_join_different_kinds(real_graph) -> None:
    graph, _ = real_graph
    assert nx.is_strongly_connected(graph.nx)
    # the take's cycle of actions is edges of the graph (transitions, or the take playing on
    # from one clip into the next): standing turns on the spot into a start, the start walks,
    # the walk stops, the stop stands; transitions also join different kinds
    steps = {(graph.nx.nodes[u]["labels"][0], graph.nx.nodes[v]["labels"][0])
             for u, v in graph.nx.edges}
    for pair in [("stand", "turn"), ("turn", "start"), ("start", "walk"), ("walk", "stop"),
                 ("stop", "stand")]:
        assert pair in steps
    kinds = {(graph.nx.nodes[u]["labels"][0], graph.nx.nodes[v]["labels"][0])
             for u, v, k in graph.nx.edges(data="kind") if k == "transition"}
    assert len({frozenset(p) for p in kinds if p[0] != p[1]}) >= 3
    assert_graph_quality(graph, min_kept=0.4, labels=["stand", "start", "walk", "stop", "turn"],
                         max_components=1)


def test_goal_walk_stand_walk_stop(real_graph) -> None:
    graph, clips = real_graph
    walk = plan_walk(graph, ["stand", "walk", "stop"], hold=15)
    labels = [graph.nx.nodes[n]["labels"][0] for n in walk.nodes]
    assert labels[0] == "stand" and labels[-1] == "stop"
    first_walk = labels.index("walk")
    run = 0
    for n, lab in zip(walk.nodes[first_walk:], labels[first_walk:], strict=False):
        if lab != "walk":
            break
        run += graph.node_frames(n)
    assert run >= 15
    frames = walk_frames(graph, walk, clips)
    # the character moves on: its hips travel through the world instead of snapping back
    hips = frames.positions[:, 0, [0, 2]]
    steps = ((hips[1:] - hips[:-1]) ** 2).sum(axis=1) ** 0.5
    assert steps.max() < 0.25  # no jump of more than 25 cm between displayed frames
    budget = frame_budget(graph, [walk])
    assert budget.used_frames < budget.captured_frames
    assert [t.take for t in budget.takes] == ["test"]  # segments merge back into their take
