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
