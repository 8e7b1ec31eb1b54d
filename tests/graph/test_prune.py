"""Pruning: strongly connected cores, the label-aware mode and the report."""

from __future__ import annotations

import networkx as nx
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fvvgraph.errors import InputError
from fvvgraph.graph.build import build_graph_arrays
from fvvgraph.graph.model import ClipInfo, MotionGraph
from fvvgraph.graph.prune import prune_graph
from fvvgraph.graph.walk import Planner

from .conftest import random_graph


def test_report_names_dead_ends_and_lead_ins(three_clips: MotionGraph) -> None:
    pruned = prune_graph(three_clips)
    r = pruned.prune_report
    assert nx.is_strongly_connected(pruned.nx)
    assert (r.frames_before, r.frames_after, r.captured_frames) == (200, 130, 200)
    cuts = {c.clip: [(x.start, x.stop, x.reason) for x in c.cuts] for c in r.clips}
    assert cuts["stand_01"] == [(0, 11, "lead-in"), (41, 60, "dead end")]
    assert cuts["stop_01"] == [(0, 6, "lead-in"), (46, 50, "dead end")]
    assert "stand_01: lost 30 of 60 frames: [0, 11) lead-in, [41, 60) dead end" in r.format()
    assert pruned.parameters["prune"] == {"mode": "largest", "labels": None}


def _two_islands() -> MotionGraph:
    """A long walk loop and, apart from it, a short stand <-> stop loop."""
    clips = [ClipInfo("walk_01", 100, 30.0, ("walk",)), ClipInfo("stand_01", 20, 30.0, ("stand",)),
             ClipInfo("stop_01", 20, 30.0, ("stop",))]
    return build_graph_arrays(clips, [0, 1, 1], [80, 15, 5], [0, 2, 2], [10, 5, 15],
                              [0.2, 0.3, 0.3], [0, 0, 0], [0, 0, 0], [0, 0, 0])


def test_label_mode_keeps_the_component_with_the_labels() -> None:
    g = _two_islands()
    largest = prune_graph(g)
    assert largest.labels == ("walk",)
    aware = prune_graph(g, "labels", labels=["stand", "stop"])
    assert aware.labels == ("stand", "stop")
    assert aware.prune_report.labels_lost == ()
    every = prune_graph(g, "labels")
    assert every.prune_report.labels_lost == ("walk",)  # no component holds all three


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"mode": "biggest"}, "prune mode must be one of \\['largest', 'labels'\\], got 'biggest'"),
    ({"mode": "labels", "labels": ["run"]}, "label 'run': no node of the graph has it"),
    ({"labels": ["walk"]}, "only applies to mode 'labels'"),
], ids=["unknown-mode", "unknown-label", "labels-without-mode"])
def test_bad_prune_options(kwargs: dict, message: str) -> None:
    with pytest.raises(InputError, match=message):
        prune_graph(_two_islands(), **kwargs)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n_clips=st.integers(1, 6), n_matches=st.integers(0, 40))
def test_pruned_graph_is_strongly_connected(seed: int, n_clips: int, n_matches: int) -> None:
    g = random_graph(seed, n_clips, 30, n_matches)
    pruned = prune_graph(g)
    assert nx.is_strongly_connected(pruned.nx)
    comps = list(nx.strongly_connected_components(g.nx))
    # the largest component one can play in: a cycle (a lone node needs an edge to itself)
    playable = [c for c in comps if len(c) > 1 or any(g.nx.has_edge(n, n) for n in c)]
    sizes = [sum(g.node_frames(n) for n in c) for c in (playable or comps)]
    assert pruned.n_frames == max(sizes)
    r = pruned.prune_report
    assert sum(c.kept for c in r.clips) == pruned.n_frames
    assert sum(c.lost for c in r.clips) == g.captured_frames - pruned.n_frames


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n_clips=st.integers(2, 6), n_matches=st.integers(1, 40))
def test_label_aware_every_kept_label_reachable_from_every_node(seed: int, n_clips: int,
                                                                n_matches: int) -> None:
    pruned = prune_graph(random_graph(seed, n_clips, 30, n_matches), "labels")
    assert nx.is_strongly_connected(pruned.nx)
    planner = Planner(pruned)
    for label in pruned.labels:
        has = planner.has_label(label)
        for node in pruned.nx.nodes:
            reach = nx.descendants(pruned.nx, node) | {node}
            assert any(has[planner.index[v]] for v in reach)
