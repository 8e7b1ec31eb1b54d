"""graph.json and walk.json: round trips, schema validation, clear errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from fvvgraph.errors import FormatVersionError, GraphError, InputError
from fvvgraph.graph.io import load_schema, read_graph, read_walk, write_graph, write_walk
from fvvgraph.graph.model import MotionGraph
from fvvgraph.graph.prune import prune_graph
from fvvgraph.graph.walk import Walk, random_walk


def test_round_trip_is_byte_identical(three_clips: MotionGraph, tmp_path: Path) -> None:
    g = prune_graph(three_clips)
    first = write_graph(g, tmp_path / "graph.json")
    back = read_graph(first)
    second = write_graph(back, tmp_path / "again.json")
    assert first.read_bytes() == second.read_bytes()
    assert list(back.nx.nodes(data=True)) == list(g.nx.nodes(data=True))
    assert list(back.nx.edges(data=True)) == list(g.nx.edges(data=True))
    assert back.prune_report == g.prune_report
    assert back.clips == g.clips and back.parameters == g.parameters


def test_clip_paths_are_relative_to_the_graph(three_clips: MotionGraph, tmp_path: Path) -> None:
    from dataclasses import replace

    clips = [replace(c, path=str(tmp_path / "clips" / f"{c.name}.npz")) for c in three_clips.clips]
    g = MotionGraph(three_clips.nx, clips, three_clips.parameters)
    path = write_graph(g, tmp_path / "out" / "graph.json")
    doc = json.loads(path.read_text())
    assert doc["clips"][0]["path"] == "../clips/stand_01.npz"
    assert read_graph(path).clips[0].path == str(tmp_path / "clips" / "stand_01.npz")


def _edit(path: Path, change) -> None:
    doc = json.loads(path.read_text())
    change(doc)
    path.write_text(json.dumps(doc))


@pytest.mark.parametrize(("change", "error", "message"), [
    (lambda d: d.update(version=2), FormatVersionError, "'version': this fvvgraph reads version 1"),
    (lambda d: d.update(format="fvvgraph.walk"), FormatVersionError, "expected 'fvvgraph.graph'"),
    (lambda d: d["edges"][0].update(kind="jump"), InputError, r"'edges\[0\].kind': 'jump' is not"),
    (lambda d: d["nodes"][0].update(clip="run_01"), InputError,
     r"'nodes\[0\]' \('stand_01:11-41'\): refers to clip 'run_01'"),
    (lambda d: d["nodes"][0].update(stop=99), InputError, "outside clip 'stand_01'"),
    (lambda d: d["edges"][0].update(target="nowhere"), InputError,
     "'target' refers to node 'nowhere'"),
    (lambda d: d.pop("clips"), InputError, "'clips' is a required property"),
], ids=["version", "format", "edge-kind", "missing-clip", "frames-out-of-range", "missing-node",
        "missing-field"])
def test_bad_graph_files(three_clips: MotionGraph, tmp_path: Path, change, error: type,
                         message: str) -> None:
    path = write_graph(prune_graph(three_clips), tmp_path / "graph.json")
    _edit(path, change)
    with pytest.raises(error, match=message):
        read_graph(path)


def test_walk_round_trip(three_clips: MotionGraph, tmp_path: Path) -> None:
    g = prune_graph(three_clips)
    gp = write_graph(g, tmp_path / "graph.json")
    walk = random_walk(g, 100, rng=3)
    wp = write_walk(walk, tmp_path / "walks" / "walk.json", g, graph_path=gp)
    doc = json.loads(wp.read_text())
    assert doc["graph"] == "../graph.json" and doc["frames"] == 100
    assert doc["steps"][0]["edge"] is None and doc["steps"][1]["edge"]["kind"]
    back = read_walk(wp, g)
    assert back.nodes == walk.nodes and back.frames == 100
    write_walk(back, tmp_path / "walks" / "again.json", g, graph_path=gp)
    assert (tmp_path / "walks" / "again.json").read_bytes() == wp.read_bytes()
    with pytest.raises(GraphError, match="no edge from node"):
        write_walk(Walk((walk.nodes[0], walk.nodes[0])) if not g.nx.has_edge(
            walk.nodes[0], walk.nodes[0]) else Walk(("x:0-1",)), tmp_path / "bad.json", g)
    assert not (tmp_path / "bad.json").exists()


def test_schemas_ship_with_the_package() -> None:
    for kind in ("graph", "walk"):
        schema = load_schema(kind)
        assert schema["properties"]["format"]["const"] == f"fvvgraph.{kind}"
    with pytest.raises(InputError, match="schema kind"):
        load_schema("matches")


_ITEM_CHANGES = {
    "node-extra-field": lambda d: d["nodes"][-1].update(colour="red"),
    "node-id-empty": lambda d: d["nodes"][-1].update(id=""),
    "node-start-negative": lambda d: d["nodes"][-1].update(start=-1),
    "node-stop-text": lambda d: d["nodes"][-1].update(stop="9"),
    "node-stop-true": lambda d: d["nodes"][-1].update(stop=True),
    "node-labels-number": lambda d: d["nodes"][-1].update(labels=[3]),
    "node-not-object": lambda d: d["nodes"].append([1, 2]),
    "edge-missing-yaw": lambda d: d["edges"][-1].pop("yaw"),
    "edge-cost-negative": lambda d: d["edges"][-1].update(cost=-0.5),
    "edge-cost-null": lambda d: d["edges"][-1].update(cost=None),
    "edge-per-joint-text": lambda d: d["edges"][-1].update(cost_per_joint_mm="4"),
    "edge-offset-short": lambda d: d["edges"][-1].update(offset=[0.0]),
    "edge-offset-text": lambda d: d["edges"][-1].update(offset=[0.0, "x"]),
    "edge-blend-float": lambda d: d["edges"][-1].update(blend=2.5),
    "edge-kind-number": lambda d: d["edges"][-1].update(kind=1),
}


@pytest.mark.parametrize("change", _ITEM_CHANGES.values(), ids=_ITEM_CHANGES.keys())
def test_a_bad_node_or_edge_is_named_as_the_schema_names_it(three_clips: MotionGraph,
                                                             tmp_path: Path, change) -> None:
    """Nodes and edges are checked structurally (fast) and, where that check refuses one, by
    the schema: the error (InputError, exit status 2) is the schema's own, at the item's index."""
    import jsonschema

    path = write_graph(prune_graph(three_clips), tmp_path / "graph.json")
    _edit(path, change)
    doc = json.loads(path.read_text())
    error = jsonschema.exceptions.best_match(
        jsonschema.Draft202012Validator(load_schema("graph")).iter_errors(doc))
    assert error is not None
    where = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in error.absolute_path)
    with pytest.raises(InputError) as raised:
        read_graph(path)
    assert str(raised.value) == f"{path}: '{where.lstrip('.')}': {error.message}"


def test_what_the_schema_allows_the_fast_check_allows(three_clips: MotionGraph,
                                                      tmp_path: Path) -> None:
    """Values the structural check does not take itself (an integral float) are left to the
    schema, which accepts them as before; NaN, which JSON does not have, is refused."""
    path = write_graph(prune_graph(three_clips), tmp_path / "graph.json")
    _edit(path, lambda d: (d["edges"][-1].update(blend=2.0)))
    read_graph(path)
    _edit(path, lambda d: (d["edges"][-1].update(cost=float("nan"))))
    with pytest.raises(InputError, match=r"graph.json: not valid JSON \(NaN is not JSON"):
        read_graph(path)
