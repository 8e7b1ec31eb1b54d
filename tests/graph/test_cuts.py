"""Thinning, node merging and the cut measured on the clips: synthetic clips with known cuts."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fvvgraph.detector.matching.thinning import thinning_keep
from fvvgraph.graph import build_graph_arrays
from fvvgraph.graph.cutpoints import merge_cuts
from fvvgraph.graph.cuts import match_jumps, measure_cuts
from fvvgraph.graph.model import ClipInfo
from fvvgraph.graph.walk import DwellPolicy, random_walk


def test_thinning_keeps_the_bottom_of_each_dip() -> None:
    # one dip along the diagonal (three minima a frame apart) and one far away, same pair
    a = np.array([0, 0, 0, 0, 1])
    b = np.array([1, 1, 1, 1, 1])
    i = np.array([10, 11, 12, 40, 5])
    j = np.array([20, 21, 22, 20, 30])
    score = np.array([0.3, 0.2, 0.25, 0.4, 0.1])
    keep = thinning_keep(a, i, b, j, score, 9)
    assert keep.tolist() == [False, True, False, True, True]
    assert thinning_keep(a, i, b, j, score, 0).all()
    # a clip with itself: (i, j) and (j, i) are the same frames
    assert thinning_keep(np.array([2, 2]), np.array([10, 31]), np.array([2, 2]),
                         np.array([30, 11]), np.array([0.2, 0.1]), 9).tolist() == [False, True]


def test_merged_cuts_leave_no_short_node() -> None:
    frames = np.array([100, 100])
    # cuts of clip 0 at 31, 34 and 95 (too near each other / the end); clip 1 at 51, 53, 71
    a, i = np.array([0, 0, 0, 0]), np.array([30, 33, 94, 60])
    b, j = np.array([1, 1, 1, 1]), np.array([50, 52, 70, 20])
    score = np.array([0.2, 0.1, 0.3, 0.4])
    keep = merge_cuts(frames, a, i, b, j, score, 9)
    assert keep.tolist() == [False, True, False, True]  # the cheaper of two close cuts wins
    clips = [ClipInfo("x", 100, 30.0, ("walk",)), ClipInfo("y", 100, 30.0, ("walk",))]
    g = build_graph_arrays(clips, a, i, b, j, score, np.zeros(4), np.zeros(4), np.zeros(4),
                           min_node_seconds=0.3)
    assert min(d["stop"] - d["start"] for _, d in g.nx.nodes(data=True)) >= 9
    assert g.parameters["build"]["matches_used"] == 2


def test_the_jump_is_what_the_cut_shows(make_walking_clip) -> None:
    # b is a walking a turned and moved, half a step ahead: the true transform lays b[j] on
    # a[j] exactly, so cutting a after frame i to b[j + 1] jumps by the motion of a frame pair
    yaw, off = 0.6, (1.5, -2.0)
    ca = make_walking_clip("a", 90, labels=("walk",))
    cb = make_walking_clip("b", 90, yaw=yaw, offset=off, labels=("walk",))
    c, s = np.cos(-yaw), np.sin(-yaw)
    # T = inverse of the move: R(-yaw) (p - offset)
    tx = -(c * off[0] + s * off[1])
    tz = -(-s * off[0] + c * off[1])
    infos = [ClipInfo("a", 90, 30.0, ("walk",), joints=4), ClipInfo("b", 90, 30.0, ("walk",),
                                                                      joints=4)]
    g = build_graph_arrays(infos, [0], [40], [1], [40], [0.0], [-yaw], [tx], [tz])
    table = measure_cuts(g, {"a": ca, "b": cb})
    assert len(table) == 2
    assert_allclose(table.jump_mm, 0.0, atol=1e-6)          # the right transform: no jump
    assert_allclose(table.velocity_jump, 0.0, atol=1e-6)
    jumps = match_jumps([ca.positions, cb.positions], [0], [40], [1], [45], [-yaw], [tx], [tz])
    # five frames apart at 1 m/s (the head sways too): about 167 mm on the root
    root = np.linalg.norm(ca.positions[41, 0] - ca.positions[46, 0]) * 1000
    assert jumps[0] == pytest.approx(root, rel=0.2)


def test_random_walks_dwell(graph_factory) -> None:
    from fvvgraph.graph import prune_graph

    g = prune_graph(graph_factory(3, 12, 200, 120))
    walk = random_walk(g, 1800, rng=1, policy=DwellPolicy(1.5))
    uniform = random_walk(g, 1800, rng=1, policy=DwellPolicy(0.0, float("inf")))

    def cuts(w):
        return sum(1 for u, v in zip(w.nodes[:-1], w.nodes[1:], strict=True)
                   if g.edge(u, v).is_transition)

    assert cuts(walk) < cuts(uniform)
    assert random_walk(g, 1800, rng=1).nodes == random_walk(g, 1800, rng=1).nodes


def test_a_cut_too_close_is_moved_and_measured_again(make_walking_clip) -> None:
    """Clip b is clip a moved on the floor: every diagonal cell of the pair is a perfect cut.
    A second match point 3 frames from a kept one is moved onto it (one end, or both) and its
    transform fitted again; measured again it still jumps 0."""
    from fvvgraph.graph import build_graph
    from fvvgraph.graph._matches import MatchTable

    yaw, off = 0.4, (1.0, 2.0)
    ca = make_walking_clip("a", 120, labels=("walk",))
    cb = make_walking_clip("b", 120, yaw=yaw, offset=off, labels=("walk",))
    c, s = np.cos(-yaw), np.sin(-yaw)
    tx, tz = -(c * off[0] + s * off[1]), -(-s * off[0] + c * off[1])
    infos = (ClipInfo("a", 120, 30.0, ("walk",), joints=4),
             ClipInfo("b", 120, 30.0, ("walk",), joints=4))
    # (30, 30) cheapest; (33, 33) is 3 frames off in both clips; (80, 40) pairs frames 40
    # apart in time, so b's root is 40 frames of walking (1.3 m) away: the cut check drops it
    table = MatchTable(infos, np.array([0, 0, 0]), np.array([30, 33, 80]), np.array([1, 1, 1]),
                       np.array([30, 33, 40]), np.array([0.1, 0.2, 0.3]), np.full(3, -yaw),
                       np.full(3, tx), np.full(3, tz), parameters={"alignment": "centroid"})
    g = build_graph(table, clips=[ca, cb], prune=None)
    lengths = [d["stop"] - d["start"] for _, d in g.nx.nodes(data=True)]
    assert min(lengths) >= 9
    moved = g.parameters["build"]
    assert (moved["matches"], moved["matches_passing"]) == (3, 2)
    assert moved["matches_used"] == 2 and moved["matches_moved"] == 1
    assert sorted(g.nx.nodes) == ["a:0-31", "a:31-120", "b:0-31", "b:31-120"]
    report = measure_cuts(g, {"a": ca, "b": cb})
    assert len(report) == 2
    assert_allclose(report.jump_mm, 0.0, atol=1e-6)


def test_goal_walks_keep_to_the_dwell_and_stay_cheapest(graph_factory) -> None:
    from fvvgraph.errors import NoPathError
    from fvvgraph.graph import plan_walk, prune_graph
    from fvvgraph.graph.walk import Planner

    g = prune_graph(graph_factory(5, 10, 150, 150))
    labels = list(g.labels)[:3]
    free = plan_walk(g, labels, policy=DwellPolicy(0.0))
    try:
        held = plan_walk(g, labels, policy=DwellPolicy(1.0))
    except NoPathError:
        pytest.skip("this random graph has no walk keeping a 1 s dwell")
    planner = Planner(g)

    def cost(nodes):
        return sum(planner.edge_w[k] for u, v in itertools.pairwise(nodes)
                   for k in range(planner.indptr[planner.index[u]],
                                  planner.indptr[planner.index[u] + 1])
                   if planner.nodes[planner.succ[k]] == v)

    assert cost(free.nodes) <= cost(held.nodes) + 1e-9
    # in the held walk, a chosen transition comes at least 30 frames after the last one
    since = None
    for u, v in zip(held.nodes[:-1], held.nodes[1:], strict=True):
        edge = g.edge(u, v)
        has_cont = any(g.edge(u, w).kind == "continuation" for w in g.nx.successors(u))
        if edge.is_transition and has_cont:
            assert since is None or since >= 30
            since = g.node_frames(v)
        elif since is not None:
            since += g.node_frames(v)


def test_the_controller_plays_a_planned_walk(make_walking_clip) -> None:
    from fvvgraph.graph import Controller, plan_walk

    names = {"stand_01": "stand", "walk_01": "walk", "stop_01": "stop"}
    clips = {n: make_walking_clip(n, 60, labels=(lab,)) for n, lab in names.items()}
    infos = [ClipInfo(n, 60, 30.0, (lab,), joints=4) for n, lab in names.items()]
    from fvvgraph.graph import prune_graph

    g = prune_graph(build_graph_arrays(infos, [0, 1, 2, 0, 1, 0], [10, 10, 10, 40, 40, 50],
                                       [0, 1, 2, 1, 2, 2], [50, 50, 50, 20, 20, 30],
                                       np.full(6, 0.2), np.full(6, 0.3), np.full(6, 0.5),
                                       np.zeros(6)))
    walk = plan_walk(g, ["stand", "walk", "stop"], hold=20, policy=DwellPolicy(0.0))
    ctl = Controller(g, clips, rng=0, walk=walk)
    total = sum(g.node_frames(n) for n in walk.nodes)
    seen = [ctl.step().node for _ in range(total)]
    assert list(dict.fromkeys(seen)) == list(dict.fromkeys(walk.nodes))
    assert ctl.script == ()


def test_a_take_the_cut_check_leaves_out_is_named_with_its_best_cut(make_walking_clip) -> None:
    """Take 'b' matches 'a' only 40 frames out of step (its root 1.3 m off): the cut check drops
    it, pruning leaves 'a' alone, and quality says which cut would have joined 'b'."""
    from fvvgraph.graph import build_graph, graph_quality
    from fvvgraph.graph._matches import MatchTable

    ca = make_walking_clip("a", 120, labels=("walk",))
    cb = make_walking_clip("b", 120, labels=("walk",)).with_(take="other")
    ca = ca.with_(take="main")
    infos = (ClipInfo("a", 120, 30.0, ("walk",), joints=4, take="main"),
             ClipInfo("b", 120, 30.0, ("walk",), joints=4, take="other"))
    # a with itself one period apart (a perfect loop), a with b out of step
    table = MatchTable(infos, np.array([0, 0, 0]), np.array([20, 30, 80]), np.array([0, 1, 1]),
                       np.array([50, 70, 35]), np.array([0.1, 0.2, 0.3]), np.zeros(3),
                       np.array([0.0, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0]))
    g = build_graph(table, clips=[ca, cb])
    assert {d["clip"] for _, d in g.nx.nodes(data=True)} == {"a"}
    (left,) = g.parameters["build"]["left_out"]
    assert left["kind"] == "take" and left["name"] == "other" and left["frames"] == 120
    jumps = match_jumps([ca.positions, cb.positions], [0, 0], [30, 80], [1, 1], [70, 35],
                        [0.0, 0.0], [0.0, 0.0], [0.0, 0.0])
    assert left["best"]["jump_mm"] == pytest.approx(jumps.min(), abs=0.01)
    report = graph_quality(g, clips={"a": ca, "b": cb})
    assert "take other (120 frames) is not in the graph" in report.format()


def test_measuring_moves_ahead_changes_no_decision() -> None:
    """merge_cuts_measured asks remeasure the same moves, and keeps the same cuts, whether or
    not it is told to prefetch (how much of what it asks was prefetched is a matter of speed,
    measured by the build on real matches, not here)."""
    from fvvgraph.graph.cutpoints import merge_cuts_measured

    gen = np.random.default_rng(3)
    frames = np.array([120, 90, 150, 60])
    m = 400
    a, b = gen.integers(0, 4, m), gen.integers(0, 4, m)
    i = np.minimum(gen.integers(0, 150, m), frames[a] - 1)
    j = np.minimum(gen.integers(0, 150, m), frames[b] - 1)
    jumps = gen.uniform(0.0, 50.0, m)

    def remeasure(k: int, i2: int, j2: int) -> tuple[float, float, float, float]:
        # A pure function of its arguments, as the build's is.
        value = (k * 7919 + i2 * 104729 + j2 * 1299709) % 1000 / 20.0
        return value, 0.1 * k, 0.0, 0.0

    asked: list[tuple[int, int, int]] = []
    fetched: set[tuple[int, int, int]] = set()

    def counted(k: int, i2: int, j2: int) -> tuple[float, float, float, float]:
        asked.append((k, i2, j2))
        return remeasure(k, i2, j2)

    plain = merge_cuts_measured(frames, a, i, b, j, jumps, 9, 40.0, counted)
    plain_asked = list(asked)
    asked.clear()
    ahead = merge_cuts_measured(frames, a, i, b, j, jumps, 9, 40.0, counted,
                                prefetch=lambda keys: fetched.update(keys))
    for x, y in zip(plain[:3], ahead[:3], strict=True):
        np.testing.assert_array_equal(x, y)
    assert plain[3] == ahead[3]
    assert asked == plain_asked and plain_asked
    assert fetched & set(asked)


def test_library_jumps_are_each_match_jumps_own(make_walking_clip) -> None:
    """The jumps of many match points at once over clips laid end to end are, bit for bit,
    those of one match_jumps call per point (past a clip's end too)."""
    from fvvgraph.graph.cuts import library_jumps

    clips = [make_walking_clip(f"c{s}", n, yaw=0.4 * s, phase=3.0 * s)
             for s, n in enumerate((40, 25, 60))]
    positions = [c.positions for c in clips]
    count = np.array([len(p) for p in positions])
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    gen = np.random.default_rng(1)
    a, b = gen.integers(0, 3, 200), gen.integers(0, 3, 200)
    i, j = gen.integers(0, count[a]), gen.integers(0, count[b])
    i[:5] = count[a[:5]] - 1  # the cut after the last frame
    yaw, ox, oz = gen.uniform(-3, 3, 200), gen.normal(size=200), gen.normal(size=200)
    together = library_jumps(np.concatenate(positions), start, count, a, i, b, j, yaw, ox, oz)
    one_by_one = [match_jumps(positions, [a[k]], [i[k]], [b[k]], [j[k]], [yaw[k]], [ox[k]],
                              [oz[k]])[0] for k in range(200)]
    np.testing.assert_array_equal(together, one_by_one)


def test_the_plan_s_jumps_are_measure_cuts_own(make_walking_clip) -> None:
    """cut_jumps (the planner's: no transition played) gives the bits of measure_cuts's
    jump_mm, the column the plan's verification reads, on cuts into the last frame too."""
    from fvvgraph.graph.cuts import cut_jumps

    clips = {n: make_walking_clip(n, f, yaw=0.3 * k, offset=(0.5 * k, -0.2 * k), phase=2.0 * k,
                                  labels=("walk",))
             for k, (n, f) in enumerate((("a", 90), ("b", 70), ("c", 50)))}
    infos = [ClipInfo(n, c.n_frames, 30.0, ("walk",), joints=c.n_joints)
             for n, c in clips.items()]
    a, i, b, j = [0, 0, 1, 2, 1], [40, 89, 20, 10, 69], [1, 2, 2, 0, 0], [45, 30, 49, 60, 5]
    g = build_graph_arrays(infos, a, i, b, j, [0.1] * 5, [0.2, -1.0, 2.5, 0.7, -2.9],
                           [0.1, 0.3, -0.4, 1.0, 0.0], [0.2, -0.5, 0.0, 0.3, 1.1])
    edges = [(u, v) for u, v, k in g.nx.edges(data="kind") if k == "transition"]
    # Some cut plays on past its source clip's last frame (its velocity carried on).
    assert any(g.nx.nodes[u]["stop"] == clips[g.nx.nodes[u]["clip"]].n_frames for u, _ in edges)
    np.testing.assert_array_equal(cut_jumps(g, clips, edges),
                                  measure_cuts(g, clips, edges).jump_mm)
