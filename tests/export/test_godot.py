"""Godot 4 AnimationNodeStateMachine resources: structure, states, transitions, metadata."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from fvvgraph.errors import GraphError, InputError
from fvvgraph.export.godot import godot_state_machine, write_godot_state_machine
from fvvgraph.graph.model import MotionGraph


def _parse(text: str) -> tuple[dict[str, str], list[tuple[str, dict[str, str], dict[str, str]]]]:
    """``(header attributes, [(section kind, section attributes, properties)])``."""
    sections: list[tuple[str, dict[str, str], dict[str, str]]] = []
    header: dict[str, str] = {}
    for line in text.splitlines():
        if not line.strip():
            continue
        m = re.fullmatch(r"\[(\w+)(.*)\]", line)
        if m:
            attrs = dict(re.findall(r'(\w+)=("[^"]*"|\S+)', m.group(2)))
            if m.group(1) == "gd_resource":
                header = attrs
            else:
                sections.append((m.group(1), attrs, {}))
            continue
        key, value = line.split(" = ", 1)
        sections[-1][2][key] = value
    return header, sections


def test_state_machine_structure(graph: MotionGraph, tmp_path: Path) -> None:
    path = write_godot_state_machine(tmp_path / "graph.tres", graph)
    header, sections = _parse(path.read_text())
    assert header["type"] == '"AnimationNodeStateMachine"' and header["format"] == "3"
    subs = {a["id"].strip('"'): (a["type"].strip('"'), props) for kind, a, props in sections
            if kind == "sub_resource"}
    assert int(header["load_steps"]) == len(subs) + 1
    (resource,) = [props for kind, _, props in sections if kind == "resource"]
    states = {k.split("/")[1]: v for k, v in resource.items()
              if k.startswith("states/") and k.endswith("/node")}
    assert len(states) == graph.nx.number_of_nodes()
    assert all(re.fullmatch(r"[A-Za-z0-9_\-]+", s) for s in states)
    for ref in re.findall(r'SubResource\("([^"]+)"\)', "\n".join(resource.values())):
        assert ref in subs
    meta = json.loads(resource["metadata/fvvgraph"])
    assert (meta["format"], meta["version"]) == ("fvvgraph.godot", 1)
    by_state = {n["state"]: n for n in meta["nodes"]}
    for state, ref in states.items():
        kind, props = subs[re.search(r'"(.+)"', ref).group(1)]  # type: ignore[union-attr]
        node = by_state[state]
        assert kind == "AnimationNodeAnimation"
        assert props["animation"] == f'&"{node["clip"]}"'
        assert float(props["start_offset"]) == pytest.approx(node["start"] / 30.0)
        assert float(props["timeline_length"]) == pytest.approx(
            (node["stop"] - node["start"]) / 30.0)
        assert props["use_custom_timeline"] == "true" and props["stretch_time_scale"] == "false"
    triples = re.findall(r'"([^"]+)", "([^"]+)", SubResource\("([^"]+)"\)',
                         resource["transitions"])
    assert len(triples) == graph.nx.number_of_edges() + 1
    assert triples[0][0] == "Start"
    state_of = {n["id"]: n["state"] for n in meta["nodes"]}
    node_of = {v: k for k, v in state_of.items()}
    for src, dst, ref in triples[1:]:
        edge = graph.edge(node_of[src], node_of[dst])
        kind, props = subs[ref]
        assert kind == "AnimationNodeStateMachineTransition"
        assert float(props["xfade_time"]) == pytest.approx(edge.blend / 30.0)
        assert props["switch_mode"] == "2"
        assert props["advance_mode"] == ("1" if edge.is_transition else "2")
        assert (props["priority"] == "0") == (not edge.is_transition)


def test_library_prefix_and_start(graph: MotionGraph) -> None:
    text = godot_state_machine(graph, library="fvv", start="walk_b:0-40")
    assert 'animation = &"fvv/walk_a"' in text
    assert 'transitions = ["Start", "walk_b_0-40"' in text
    with pytest.raises(GraphError, match="no node 'nope'"):
        godot_state_machine(graph, start="nope")


def test_bad_suffix(graph: MotionGraph, tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"expected a \.tres file"):
        write_godot_state_machine(tmp_path / "graph.tscn", graph)
