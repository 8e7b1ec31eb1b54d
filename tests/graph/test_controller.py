"""The interactive controller the player drives."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fvvgraph.errors import InputError
from fvvgraph.graph.build import build_graph_arrays
from fvvgraph.graph.controller import Controller
from fvvgraph.graph.frames import walk_frames
from fvvgraph.graph.model import ClipInfo, MotionGraph
from fvvgraph.graph.prune import prune_graph


@pytest.fixture
def loop_graph(make_walking_clip):
    """stand <-> walk <-> stop, each clip also looping on itself."""
    names = {"stand_01": "stand", "walk_01": "walk", "stop_01": "stop"}
    clips = {n: make_walking_clip(n, 60, labels=(lab,)) for n, lab in names.items()}
    infos = [ClipInfo(n, 60, 30.0, (lab,), joints=4) for n, lab in names.items()]
    a = [0, 1, 2, 0, 1, 0]
    i = [10, 10, 10, 40, 40, 50]
    b = [0, 1, 2, 1, 2, 2]
    j = [50, 50, 50, 20, 20, 30]
    g = prune_graph(build_graph_arrays(infos, a, i, b, j, np.full(6, 0.2), np.full(6, 0.3),
                                       np.full(6, 0.5), np.zeros(6)))
    return g, clips


def test_request_reaches_and_holds_the_label(loop_graph) -> None:
    g, clips = loop_graph
    ctl = Controller(g, clips, rng=4, start="stand_01:11-41")
    first = ctl.step()
    assert first.node == "stand_01:11-41" and first.frame == 11 and not first.reached
    ctl.request("stop")
    states = list(ctl.frames(400))
    reached = [s.reached for s in states]
    k = reached.index(True)
    assert k <= 120
    assert all(reached[k:])  # once there it stays in 'stop'
    assert all(s.requested == "stop" for s in states)
    ctl.request(None)
    assert ctl.requested is None


def test_controller_frames_match_walk_frames(loop_graph) -> None:
    g, clips = loop_graph
    ctl = Controller(g, clips, rng=11)
    states = list(ctl.frames(300))
    walk = ctl.walk()
    frames = walk_frames(g, walk, clips)
    assert len(frames) == 300
    assert_allclose(np.stack([s.positions_world for s in states]), frames.positions)
    assert_allclose([s.blend_weight for s in states], frames.blend_weight)
    for s in states:
        if s.next_transition is not None:
            assert s.next_transition.source == s.node and s.next_transition.target == s.next_node
            assert g.nx.has_edge(s.node, s.next_node)


def test_same_seed_same_frames_and_toggle(loop_graph) -> None:
    g, clips = loop_graph
    runs = []
    for _ in range(2):
        ctl = Controller(g, clips, rng=5)
        out = [ctl.step().node for _ in range(120)]
        ctl.request("walk")
        out += [ctl.step().node for _ in range(120)]
        runs.append(out)
    assert runs[0] == runs[1]
    ctl = Controller(g, clips, rng=5, random=False, start="walk_01:11-21")
    assert ctl.toggle_random() is True and ctl.toggle_random() is False
    nodes = [ctl.step().node for _ in range(200)]  # non-random idle: continue, else cheapest
    assert nodes[0] == "walk_01:11-21" and len(set(nodes)) > 1


def test_bad_requests(loop_graph) -> None:
    g, clips = loop_graph
    ctl = Controller(g, clips, rng=0)
    before = ctl.plan
    with pytest.raises(InputError, match=r"label 'run'.*\['stand', 'stop', 'walk'\]"):
        ctl.request("run")
    assert ctl.plan == before and ctl.requested is None
    with pytest.raises(InputError, match="p_transition"):
        Controller(g, clips, p_transition=2.0)


def test_controller_blends_after_a_cut(loop_graph) -> None:
    g, clips = loop_graph
    ctl = Controller(g, clips, rng=2)
    states = list(ctl.frames(400))
    cuts = [k for k in range(1, 400) if states[k - 1].next_transition is not None
            and states[k - 1].frames_to_next == 0]
    assert cuts
    k = cuts[0]
    assert states[k].blend_weight == pytest.approx(9 / 10)  # 0.3 s at 30 fps
    assert states[k].blend_positions_world is not None
    assert isinstance(g, MotionGraph)
