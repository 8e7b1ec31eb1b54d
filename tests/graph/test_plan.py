"""The reconstruction plan on graphs small enough to solve by hand and by brute force."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import networkx as nx
import numpy as np
import pytest

from fvvgraph.errors import InfeasiblePlanError, InputError
from fvvgraph.graph.model import CONTINUATION, TRANSITION, ClipInfo, MotionGraph
from fvvgraph.graph.planning import parse_millimetres, parse_money, parse_seconds, plan

FPS = 30.0


def _edge(kind: str, mm: float | None = None) -> dict:
    return {"kind": kind, "cost": 0.0 if mm is None else mm * 22 / 1000,
            "cost_per_joint_mm": mm, "yaw": 0.0, "offset": (0.0, 0.0), "blend": 0}


def stand_walk_graph() -> MotionGraph:
    """stand (40 frames: S1 [0, 20), S2 [20, 40)), walk (60: W1, W2, W3 of 20 frames each).

    Continuations S1→S2, W1→W2→W3; transitions S2→W1, W1→S1, W3→S2 (10 mm per joint) and
    S1→W3 (35 mm). By hand, handles 0, any label minimum up to 40 frames:

    * response 2 s (60 frames): S1→S2→W1→S1 is the cheapest loop holding both labels, 60 frames
      (its worst response: from S1, 40 frames to walk);
    * response 1 s (30 frames): that loop fails (40 > 30); the only way out of S1 to walk
      within 30 frames is S1→W3, and W3 must get back (W3→S2): S1, S2, W1, W3 — 80 frames;
    * response 1 s without the 35 mm transition (max jump 30 mm): no plan.
    """
    clips = [ClipInfo("stand", 40, FPS, ("stand",), joints=22),
             ClipInfo("walk", 60, FPS, ("walk",), joints=22)]
    g = nx.DiGraph()
    for clip, label, cuts in (("stand", "stand", (0, 20, 40)), ("walk", "walk", (0, 20, 40, 60))):
        for k, (a, b) in enumerate(itertools.pairwise(cuts)):
            g.add_node(f"{clip}:{a}-{b}", clip=clip, start=a, stop=b, labels=(label,))
            if k:
                g.add_edge(f"{clip}:{cuts[k - 1]}-{a}", f"{clip}:{a}-{b}", **_edge(CONTINUATION))
    s1, s2 = "stand:0-20", "stand:20-40"
    w1, w3 = "walk:0-20", "walk:40-60"
    for u, v, mm in ((s2, w1, 10.0), (w1, s1, 10.0), (w3, s2, 10.0), (s1, w3, 35.0)):
        g.add_edge(u, v, **_edge(TRANSITION, mm))
    return MotionGraph(g, clips, {"build": {"max_jump_mm": 40.0}})


LABELS = ("stand", "walk")


@pytest.mark.parametrize(("response", "expected", "frames"), [
    (2.0, {"stand:0-20", "stand:20-40", "walk:0-20"}, 60),
    (1.0, {"stand:0-20", "stand:20-40", "walk:0-20", "walk:40-60"}, 80),
], ids=["response-2s", "response-1s"])
def test_the_optimum_found_by_hand(response: float, expected: set[str], frames: int) -> None:
    p = plan(stand_walk_graph(), LABELS, min_label=0.5, response=response, handles=0)
    assert set(p.nodes) == expected
    assert p.frames == frames and p.solver.status == "optimal" and p.solver.gap == 0.0
    assert p.solver.lower_bound_frames == frames
    assert nx.is_strongly_connected(p.graph.nx) and p.holds


def test_handles_are_paid_once_where_ranges_overlap() -> None:
    p = plan(stand_walk_graph(), LABELS, min_label=0.5, response=2.0, handles=5)
    # stand [0, 40) widened stays [0, 40); walk [0, 20) widened to [0, 25).
    assert p.frames == 65
    assert [(t.take, t.ranges) for t in p.budget.takes] == [("stand", ((0, 40),)),
                                                            ("walk", ((0, 25),))]


def test_label_minimum_needs_more_frames() -> None:
    # 36 frames of walk need two walk nodes; W1 and W2 alone leave W2 no way out: W1 and W3.
    p = plan(stand_walk_graph(), LABELS, min_label=1.2, response=2.0, handles=0)
    assert set(p.nodes) == {"stand:0-20", "stand:20-40", "walk:0-20", "walk:40-60"}
    assert p.frames == 80 and p.solver.status == "optimal"


def test_infeasible_label_minimum_says_the_most_a_plan_holds() -> None:
    with pytest.raises(InfeasiblePlanError, match=r"holds 1.5 s of it; the most .* 1\.33 s"):
        plan(stand_walk_graph(), LABELS, min_label=1.5, response=2.0, handles=0)


def test_infeasible_jump_names_the_transition_that_would_do() -> None:
    with pytest.raises(InfeasiblePlanError, match=r"response.*--max-jump 35mm"):
        plan(stand_walk_graph(), LABELS, min_label=0.5, response=1.0, max_jump_mm=30.0,
             handles=0)


def test_infeasible_response_says_the_fastest_possible() -> None:
    # Every node is 20 frames long: no plan responds faster than 20 frames = 0.67 s.
    with pytest.raises(InfeasiblePlanError, match=r"fastest response .* is 0\.67 s"):
        plan(stand_walk_graph(), LABELS, min_label=0.5, response=0.5, handles=0)


def test_infeasible_budget_says_what_the_cheapest_plan_costs() -> None:
    with pytest.raises(InfeasiblePlanError, match=r"budget: the cheapest plan .* costs £"):
        plan(stand_walk_graph(), LABELS, min_label=0.5, response=2.0, handles=0, budget=1.0)


def test_unknown_label_is_bad_input() -> None:
    with pytest.raises(InputError, match="label 'jump': no node of the graph carries it"):
        plan(stand_walk_graph(), ("stand", "jump"), handles=0)


def test_heuristic_is_feasible_and_bounded_by_the_milp() -> None:
    p = plan(stand_walk_graph(), LABELS, min_label=0.5, response=1.0, handles=0,
             method="heuristic")
    assert p.holds and p.frames >= 80
    assert p.solver.lower_bound_frames <= p.frames


# --- brute force on random small graphs -------------------------------------------------------

def _brute_force(graph: MotionGraph, labels, hold: int, response: int, max_jump: float):
    """The cheapest feasible node set by trying every subset (independent of the planner)."""
    nodes = list(graph.nx.nodes)
    length = {v: graph.node_frames(v) for v in nodes}
    best = None
    for r in range(1, len(nodes) + 1):
        for subset in itertools.combinations(nodes, r):
            sub = nx.DiGraph()
            sub.add_nodes_from(subset)
            sub.add_edges_from((u, v) for u, v, d in graph.nx.subgraph(subset).edges(data=True)
                               if d["kind"] == CONTINUATION or d["cost_per_joint_mm"] <= max_jump)
            if sub.number_of_edges() == 0 or not nx.is_strongly_connected(sub):
                continue
            ok = True
            for lab in labels:
                has = {v for v in subset if lab in graph.nx.nodes[v]["labels"]}
                if sum(length[v] for v in has) < hold or not has:
                    ok = False
                    break
                # frames from each node's start to the label, through the subset only
                dist = {v: 0 for v in has}
                for _ in range(len(subset)):
                    for u in subset:
                        if u in has:
                            continue
                        cand = [length[u] + dist[v] for v in sub.successors(u) if v in dist]
                        if cand:
                            dist[u] = min(min(cand), dist.get(u, math.inf))
                if any(dist.get(u, math.inf) > response for u in subset):
                    ok = False
                    break
            if ok:
                frames = sum(length[v] for v in subset)
                if best is None or frames < best:
                    best = frames
    return best


def random_small_graph(seed: int) -> MotionGraph:
    """Three clips of 2-4 nodes (8-30 frames each), labels stand/walk/stop, every node pair
    joined by a transition with probability 0.3 at a jump of 5-50 mm per joint."""
    rng = np.random.default_rng(seed)
    g = nx.DiGraph()
    clips = []
    for c, label in enumerate(("stand", "walk", "stop")):
        lengths = rng.integers(8, 31, int(rng.integers(2, 5)))
        cuts = np.concatenate([[0], np.cumsum(lengths)]).tolist()
        clips.append(ClipInfo(f"c{c}", int(cuts[-1]), FPS, (label,), joints=22))
        for k, (a, b) in enumerate(itertools.pairwise(cuts)):
            g.add_node(f"c{c}:{a}-{b}", clip=f"c{c}", start=a, stop=b, labels=(label,))
            if k:
                g.add_edge(f"c{c}:{cuts[k - 1]}-{a}", f"c{c}:{a}-{b}", **_edge(CONTINUATION))
    for u in list(g.nodes):
        for v in list(g.nodes):
            if u != v and not g.has_edge(u, v) and rng.random() < 0.3:
                g.add_edge(u, v, **_edge(TRANSITION, float(rng.uniform(5, 50))))
    return MotionGraph(g, clips, {})


@pytest.mark.parametrize("seed", range(10), ids=lambda s: f"seed{s}")
def test_matches_brute_force_on_random_graphs(seed: int) -> None:
    graph = random_small_graph(seed)
    labels = ("stand", "walk", "stop")
    expected = _brute_force(graph, labels, 20, 75, 40.0)
    kwargs = {"min_label": 20 / FPS, "response": 2.5, "max_jump_mm": 40.0, "handles": 0}
    if expected is None:
        with pytest.raises(InfeasiblePlanError):
            plan(graph, labels, **kwargs)
        return
    p = plan(graph, labels, **kwargs)
    assert p.frames == expected and p.solver.status == "optimal"


def test_the_random_graphs_are_mostly_feasible() -> None:
    """The brute-force comparison is worth something only if most cases have a plan."""
    found = [_brute_force(random_small_graph(s), ("stand", "walk", "stop"), 20, 75, 40.0)
             for s in range(10)]
    assert sum(x is not None for x in found) >= 6


# --- units -------------------------------------------------------------------------------------

@pytest.mark.parametrize(("text", "value"), [("2s", 2.0), ("500ms", 0.5), ("3", 3.0)])
def test_parse_seconds(text: str, value: float) -> None:
    assert parse_seconds(text, "--response") == value


def test_parse_units_and_errors() -> None:
    assert parse_millimetres("40mm", "--max-jump") == 40.0
    assert parse_millimetres("4cm", "--max-jump") == 40.0
    assert parse_money("£5,000", "--budget") == 5000.0
    assert parse_money("12k", "--budget") == 12000.0
    with pytest.raises(InputError, match="--response: expected a duration"):
        parse_seconds("soon", "--response")
    with pytest.raises(InputError, match="--budget: expected an amount"):
        parse_money("lots", "--budget")


# --- the command ---------------------------------------------------------------------------

@pytest.fixture
def graph_file(tmp_path: Path) -> Path:
    from fvvgraph.graph.io import write_graph

    return write_graph(stand_walk_graph(), tmp_path / "graph.json")


def test_command_writes_a_plan_other_commands_read(graph_file: Path, tmp_path: Path,
                                                   capsys) -> None:
    from fvvgraph.cli import main
    from fvvgraph.graph.planning import read_plan

    out = tmp_path / "plan"
    code = main(["plan", str(graph_file), "--labels", "stand", "walk", "--min-label", "0.5s",
                 "--response", "1s", "--handles", "0", "--no-clips", "--out", str(out)])
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == ["graph.json", "plan.json", "summary.txt",
                                                    "timeline.png"]
    doc, _ = read_plan(out)
    assert doc["frames"] == 80 and doc["solver"]["status"] == "optimal"
    assert all(c["holds"] for c in doc["checks"])
    capsys.readouterr()
    assert main(["budget", str(out)]) == 0
    assert "reconstruct 80 of 100 captured frames" in capsys.readouterr().out
    # The requirements plan.json lists hold under `fvvgraph quality` on the planned graph.
    reqs = [r for r in doc["quality"]["requirements"]]
    args = ["quality", str(out / "graph.json"), "--no-clips"]
    for r in reqs:
        args += ["--require", r]
    assert main(args) == 0
    assert main(["walk", str(out / "graph.json"), "--to", "stand", "walk", "--out",
                 str(tmp_path / "w.json")]) == 0


def test_command_infeasible_exits_2_and_writes_nothing(graph_file: Path, tmp_path: Path,
                                                      capsys) -> None:
    from fvvgraph.cli import main

    out = tmp_path / "plan"
    code = main(["plan", str(graph_file), "--labels", "stand", "walk", "--response", "0.5s",
                 "--min-label", "0.5s", "--no-clips", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "fastest response" in err and "--response 0.67s" in err
    assert not out.exists()


def test_on_set_library_reports_what_a_take_added(tmp_path: Path, capsys) -> None:
    from fvvgraph.cli import main
    from fvvgraph.graph.io import write_graph

    full = stand_walk_graph()
    only_stand = MotionGraph(full.nx.subgraph(["stand:0-20", "stand:20-40"]).copy(),
                             full.clips[:1], full.parameters)
    write_graph(only_stand, tmp_path / "g1.json")
    write_graph(full, tmp_path / "g2.json")
    lib = tmp_path / "lib"
    args = ["--labels", "stand", "walk", "--min-label", "0.5s", "--response", "2s",
            "--handles", "0", "--no-clips", "--library", str(lib)]
    assert main(["plan", str(tmp_path / "g1.json"), *args, "--out", str(tmp_path / "p1")]) == 2
    capsys.readouterr()
    assert main(["plan", str(tmp_path / "g2.json"), *args, "--out", str(tmp_path / "p2")]) == 0
    printed = capsys.readouterr().out
    assert "added: walk (60 frames)" in printed and "labels the graph gained: walk" in printed
    assert "the plan is feasible now" in printed
    runs = json.loads((lib / "plans.json").read_text())["runs"]
    assert [r["feasible"] for r in runs] == [False, True]
    doc = json.loads((tmp_path / "p2" / "plan.json").read_text())
    assert doc["library"]["runs"] == 2


def test_plan_json_refuses_a_wrong_field(graph_file: Path, tmp_path: Path) -> None:
    from fvvgraph.cli import main
    from fvvgraph.graph.planning import read_plan

    out = tmp_path / "plan"
    assert main(["plan", str(graph_file), "--labels", "stand", "walk", "--min-label", "0.5s",
                 "--response", "2s", "--no-clips", "--out", str(out)]) == 0
    doc = json.loads((out / "plan.json").read_text())
    doc["frames"] = -1
    (out / "plan.json").write_text(json.dumps(doc))
    with pytest.raises(InputError, match=r"plan\.json: 'frames'"):
        read_plan(out)


def test_same_inputs_same_bytes(graph_file: Path, tmp_path: Path) -> None:
    from fvvgraph.cli import main

    docs = []
    for k in range(2):
        out = tmp_path / f"plan{k}"
        assert main(["plan", str(graph_file), "--labels", "stand", "walk", "--min-label",
                     "0.5s", "--response", "1s", "--no-clips", "--out", str(out)]) == 0
        docs.append(b"".join((out / name).read_bytes()
                             for name in ("plan.json", "graph.json", "summary.txt")))
    assert docs[0] == docs[1]
