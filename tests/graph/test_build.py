"""Building the graph: cut points, transition semantics, transforms, errors."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fvvgraph.errors import InputError
from fvvgraph.graph.build import build_graph_arrays
from fvvgraph.graph.model import ClipInfo, MotionGraph
from fvvgraph.graph.roots import RootTransform


def test_clips_split_at_i_plus_one_and_j_plus_one(three_clips: MotionGraph) -> None:
    nodes = list(three_clips.nx.nodes)
    assert nodes == ["stand_01:0-11", "stand_01:11-41", "stand_01:41-60", "walk_01:0-11",
                     "walk_01:11-21", "walk_01:21-61", "walk_01:61-71", "walk_01:71-90",
                     "stop_01:0-6", "stop_01:6-46", "stop_01:46-50"]
    g = three_clips.nx
    # match stand 40 ~ walk 10: play stand up to 40, then walk 11 (and walk up to 10, then stand 41)
    assert g.edges["stand_01:11-41", "walk_01:11-21"]["kind"] == "transition"
    assert g.edges["walk_01:0-11", "stand_01:41-60"]["kind"] == "transition"
    # self match walk 20 ~ walk 70: a forward jump and a backward loop
    assert g.has_edge("walk_01:11-21", "walk_01:71-90")
    assert g.has_edge("walk_01:61-71", "walk_01:21-61")
    assert g.edges["walk_01:0-11", "walk_01:11-21"] == {
        "kind": "continuation", "cost": 0.0, "cost_per_joint_mm": 0.0, "yaw": 0.0,
        "offset": (0.0, 0.0), "blend": 0}
    assert three_clips.n_transitions == 8


def test_reverse_edge_carries_the_inverse_transform(three_clips: MotionGraph) -> None:
    fwd = three_clips.edge("stand_01:0-11", "stop_01:46-50")
    rev = three_clips.edge("stop_01:6-46", "stand_01:11-41")
    assert fwd.cost == rev.cost == 0.7
    t = RootTransform(fwd.yaw, *fwd.offset).compose(RootTransform(rev.yaw, *rev.offset))
    assert_allclose(t.as_tuple(), (0, 0, 0), atol=1e-12)
    assert fwd.cost_per_joint_mm == pytest.approx(0.7 / 4 * 1000)


def test_cheapest_match_wins_and_max_cost_filters() -> None:
    clips = [ClipInfo("a", 20, 30.0), ClipInfo("b", 20, 30.0)]
    g = build_graph_arrays(clips, [0, 0], [5, 5], [1, 1], [8, 8], [0.9, 0.4], [0.0, 0.1],
                           [0, 0], [0, 0])
    assert g.edge("a:0-6", "b:9-20").cost == 0.4
    assert g.edge("a:0-6", "b:9-20").yaw == 0.1
    g2 = build_graph_arrays(clips, [0, 0], [5, 5], [1, 1], [8, 8], [0.9, 0.4], [0.0, 0.1],
                            [0, 0], [0, 0], max_cost=0.3)
    assert g2.n_transitions == 0
    assert g2.parameters["build"]["matches_used"] == 0


def test_blend_is_capped_by_the_frames_left() -> None:
    clips = [ClipInfo("a", 20, 30.0), ClipInfo("b", 20, 30.0)]
    g = build_graph_arrays(clips, [0, 0], [17, 3], [1, 1], [4, 4], [0.1, 0.1], [0, 0], [0, 0],
                           [0, 0], blend_seconds=0.2)
    assert g.edge("a:4-18", "b:5-20").blend == 2  # frames 18, 19 are left after the cut
    assert g.edge("a:0-4", "b:5-20").blend == 6


def test_last_frame_matches_only_lead_out() -> None:
    clips = [ClipInfo("a", 10, 30.0), ClipInfo("b", 10, 30.0)]
    g = build_graph_arrays(clips, [0], [9], [1], [3], [0.1], [0], [0], [0])
    assert list(g.nx.edges) == [("a:0-10", "b:4-10"), ("b:0-4", "b:4-10")]


def test_take_neighbours_continue() -> None:
    clips = [ClipInfo("t_stand_01", 10, 30.0, take="t", take_start=0),
             ClipInfo("t_walk_01", 10, 30.0, take="t", take_start=10),
             ClipInfo("u_walk_01", 10, 30.0, take="u", take_start=20)]
    g = build_graph_arrays(clips, [], [], [], [], [], [], [], [])
    assert list(g.nx.edges(data="kind")) == [("t_stand_01:0-10", "t_walk_01:0-10",
                                              "continuation")]


@pytest.mark.parametrize(("change", "message"), [
    ({"a": [3]}, "'matches.a'[0] refers to clip 3, but there are 2 clips"),
    ({"i": [12]}, "'matches.i'[0]: frame 12 is outside clip 'a' (frames 0..9)"),
    ({"j": [-1]}, "'matches.j'[0]: frame -1 is outside clip 'b'"),
    ({"b": [0], "j": [2]}, "clip 'a' matched with itself at the same frame 2"),
    ({"score": [float("nan")]}, "'matches.score'[0] must be a finite number"),
    ({"yaw": [0.1, 0.2]}, "'matches.yaw' has 2 entries, expected 1"),
    ({"i": [1.5]}, "'matches.i' must hold integers"),
], ids=["missing-clip", "frame-out-of-range", "negative-frame", "self-same-frame", "nan-score",
        "column-length", "non-integer"])
def test_bad_matches_raise_naming_the_field(change: dict, message: str) -> None:
    cols = {"a": [0], "i": [2], "b": [1], "j": [3], "score": [0.1], "yaw": [0.0],
            "offset_x": [0.0], "offset_z": [0.0], **change}
    clips = [ClipInfo("a", 10, 30.0), ClipInfo("b", 10, 30.0)]
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace(")", r"\)")
                       .replace("[", r"\[").replace("]", r"\]").replace(".", r"\.")):
        build_graph_arrays(clips, *cols.values(), source="m.json")


def test_node_ids_are_deterministic(graph_factory) -> None:
    g1, g2 = graph_factory(5, 4, 30, 40), graph_factory(5, 4, 30, 40)
    assert list(g1.nx.edges(data=True)) == list(g2.nx.edges(data=True))
    frames = sum(g1.node_frames(n) for n in g1.nx.nodes)
    assert frames == g1.captured_frames  # nodes tile every clip exactly
    starts = np.array([d["start"] for _, d in g1.nx.nodes(data=True)])
    assert (starts >= 0).all()
