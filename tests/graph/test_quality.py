"""Graph quality figures, the requirement syntax and assert_graph_quality."""

from __future__ import annotations

import networkx as nx
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fvvgraph.errors import InputError
from fvvgraph.graph.model import MotionGraph
from fvvgraph.graph.prune import prune_graph
from fvvgraph.graph.quality import (
    assert_graph_quality,
    check_requirements,
    graph_quality,
    parse_requirement,
)

from .conftest import random_graph


def test_figures_of_the_hand_graph(three_clips: MotionGraph) -> None:
    g = prune_graph(three_clips)
    q = graph_quality(g)
    assert (q.kept_frames, q.captured_frames, q.components, q.transitions) == (130, 200, 1, 4)
    assert q.kept == pytest.approx(0.65)
    # stop is held by stop_01:6-46 only; from walk_01:61-71 (10 frames) via stand and walk …
    stop = q.label("stop")
    assert stop.frames == 40 and stop.reachable_share == 1.0
    # worst: request at the first frame of stand_01:11-41 (30 frames) -> walk_01:11-21 (10)
    # -> walk_01:21-61 (40) -> stop: 30 + 10 + 40 = 80 frames until stop's first frame
    assert stop.response_worst == 80
    assert q.longest_stretch == 120  # stop_01:6-46 -> stand_01:11-41 -> walk 11-21 -> 21-61
    assert q.cost_quantiles["max"] == 0.7 and q.cost_quantiles["min"] == 0.3
    assert "labels (response in frames, worst / mean):" in q.format()
    d = q.to_dict()
    assert d["labels"][1]["label"] == "stop"


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_response_matches_brute_force(seed: int) -> None:
    g = prune_graph(random_graph(seed, 4, 20, 20))
    q = graph_quality(g)
    for lq in q.labels:
        has = {n for n, labs in g.nx.nodes(data="labels") if lq.label in labs}
        # entering a labelled node costs nothing more; any other node costs its frames
        h = nx.DiGraph()
        h.add_weighted_edges_from((u, v, 0 if v in has else g.node_frames(v))
                                  for u, v in g.nx.edges)
        worst = 0
        for n in g.nx.nodes:
            if n in has:
                continue
            dist = nx.single_source_dijkstra_path_length(h, n)
            worst = max(worst, g.node_frames(n) + min(dist[t] for t in has if t in dist))
        assert lq.response_worst == worst


@pytest.mark.parametrize(("text", "metric", "label", "op", "value"), [
    ("kept>=0.5", "kept", None, ">=", 0.5),
    ("response[walk]<=90", "response", "walk", "<=", 90.0),
    (" cost[p95] < 1.5 ", "cost", "p95", "<", 1.5),
    ("components==1", "components", None, "==", 1.0),
    ("reachable=walk, stop", "reachable", None, "=", ("walk", "stop")),
], ids=["kept", "response", "cost-spaces", "components", "reachable"])
def test_parse_requirement(text: str, metric: str, label: str | None, op: str,
                           value: object) -> None:
    r = parse_requirement(text)
    assert (r.metric, r.label, r.op, r.value) == (metric, label, op, value)


@pytest.mark.parametrize(("text", "message"), [
    ("kept", "expected METRIC\\[LABEL\\]OP VALUE"),
    ("speed>=1", "unknown metric 'speed'; metrics are"),
    ("kept[walk]>=1", "takes no \\[label\\]"),
    ("kept>=lots", "value 'lots' is not a number"),
    ("reachable<=walk", "'reachable' takes '='"),
    ("cost[p50]<=1", "cost takes \\[min"),
], ids=["no-op", "unknown-metric", "label-on-plain", "not-a-number", "reachable-op", "cost-key"])
def test_malformed_requirements(text: str, message: str) -> None:
    with pytest.raises(InputError, match=message):
        parse_requirement(text)


def test_assert_graph_quality_reports_what_failed(three_clips: MotionGraph) -> None:
    g = prune_graph(three_clips)
    report = assert_graph_quality(g, min_kept=0.6, labels=["walk", "stop"],
                                  max_response_frames={"stop": 80}, max_components=1)
    assert report.kept_frames == 130
    with pytest.raises(AssertionError) as info:
        assert_graph_quality(g, min_kept=0.9, max_response_frames=50, max_cost=0.5)
    text = str(info.value)
    assert "kept>=0.9: kept is 0.65" in text
    assert "response<=50: response[stop] is 80" in text
    assert "cost[max]<=0.5: cost[max] is 0.7" in text
    assert "labels (response in frames" in text  # the readable report follows
    unpruned = graph_quality(three_clips)
    fails = check_requirements(unpruned, ["reachable=walk", "components<=1"])
    assert fails[0].startswith("reachable=walk: label 'walk' is reachable from only")
    assert fails[1] == "components<=1: components is 7"
    with pytest.raises(InputError, match="label 'run'"):
        check_requirements(unpruned, ["response[run]<=3"])
