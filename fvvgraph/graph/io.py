"""graph.json and walk.json: versioned node-link JSON, validated against the shipped JSON Schemas.

``write_graph`` → ``read_graph`` → ``write_graph`` gives the same bytes: nodes are written in clip
then frame order, edges in node order, floats as Python's shortest round-tripping repr, and clip
paths relative to the graph file. Schemas: ``fvvgraph/graph/schema/{graph,walk}.schema.json``
(:func:`load_schema`).
"""

from __future__ import annotations

import json
import os
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import networkx as nx

from fvvgraph._io import (
    check_format,
    checked_int,
    checked_number,
    read_json,
    relative_posix,
    write_json,
)
from fvvgraph.errors import GraphError, InputError
from fvvgraph.graph.model import CONTINUATION, ClipInfo, MotionGraph
from fvvgraph.graph.prune import PruneReport
from fvvgraph.graph.walk import Walk, check_walk, walk_segments

__all__ = ["GRAPH_FORMAT", "WALK_FORMAT", "graph_document", "load_schema", "read_graph",
           "read_walk", "validate_document", "write_graph", "write_walk"]

GRAPH_FORMAT = "fvvgraph.graph"
WALK_FORMAT = "fvvgraph.walk"
_UNITS = {
    "frames": "half-open [start, stop) at the clip's fps",
    "cost": "metres, summed over joints (the match score)",
    "cost_per_joint_mm": "millimetres per joint",
    "yaw": "radians about +Y (counter-clockwise seen from above)",
    "offset": "metres (x, z) on the floor; Y up",
    "blend": "frames of cross-fade after a cut",
}


@cache
def load_schema(kind: str) -> dict[str, Any]:
    """The JSON Schema of ``'graph'``, ``'walk'`` or ``'plan'`` files."""
    if kind not in ("graph", "walk", "plan"):
        raise InputError(f"schema kind must be 'graph', 'walk' or 'plan', got {kind!r}")
    text = resources.files("fvvgraph.graph").joinpath(f"schema/{kind}.schema.json").read_text(
        encoding="utf-8")
    schema: dict[str, Any] = json.loads(text)
    return schema


def validate_document(document: Any, kind: str, source: str | os.PathLike[str]) -> None:
    """Raise :class:`InputError` naming the first field of ``document`` its schema refuses.

    A graph's nodes and edges (hundreds of thousands in an hour of footage, where the general
    validator, item by item, would be most of reading the file) are checked by a structural test
    of each item that accepts only what the schema accepts; an item it does not accept, and the
    rest of the document, go to the schema itself, so errors are the schema's, word for word.
    """
    if kind == "graph" and isinstance(document, dict) and all(
            isinstance(document.get(key), list) for key in _ITEMS):
        _schema_errors({**document, **{key: [] for key in _ITEMS}}, kind, source)
        for key, fits in _ITEMS.items():
            for k, item in enumerate(document[key]):
                if not fits(item):
                    # The schema's own message, for this item alone, at its index.
                    alone = {**document, **{other: [] for other in _ITEMS}, key: [item]}
                    _schema_errors(alone, kind, source, index=(key, k))
        return
    _schema_errors(document, kind, source)


def _schema_errors(document: Any, kind: str, source: str | os.PathLike[str],
                   index: tuple[str, int] | None = None) -> None:
    import jsonschema

    validator = jsonschema.Draft202012Validator(load_schema(kind))
    error = jsonschema.exceptions.best_match(validator.iter_errors(document))
    if error is not None:
        path = list(error.absolute_path)
        if index is not None and path[:2] == [index[0], 0]:
            path[1] = index[1]
        where = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in path)
        raise InputError(f"{source}: '{where.lstrip('.') or '(top level)'}': {error.message}")


def _number(x: Any) -> bool:
    return type(x) is float or type(x) is int


def _strings(x: Any) -> bool:
    return type(x) is list and all(type(v) is str for v in x)


_NODE_KEYS = frozenset(("id", "clip", "start", "stop", "labels"))
_EDGE_KEYS = frozenset(("source", "target", "kind", "cost", "cost_per_joint_mm", "yaw",
                        "offset", "blend"))


def _node_fits(n: Any) -> bool:
    """Whether a node is one the graph schema accepts (False: ask the schema)."""
    return (type(n) is dict and n.keys() == _NODE_KEYS and type(n["id"]) is str and n["id"] != ""
            and type(n["clip"]) is str and type(n["start"]) is int and n["start"] >= 0
            and type(n["stop"]) is int and n["stop"] >= 1 and _strings(n["labels"]))


def _edge_fits(e: Any) -> bool:
    """Whether an edge is one the graph schema accepts (False: ask the schema)."""
    if not (type(e) is dict and e.keys() == _EDGE_KEYS):
        return False
    per_joint, offset = e["cost_per_joint_mm"], e["offset"]
    return (type(e["source"]) is str and type(e["target"]) is str
            and e["kind"] in ("continuation", "transition") and type(e["kind"]) is str
            and _number(e["cost"]) and e["cost"] >= 0
            and (per_joint is None or (_number(per_joint) and per_joint >= 0))
            and _number(e["yaw"]) and type(offset) is list and len(offset) == 2
            and _number(offset[0]) and _number(offset[1])
            and type(e["blend"]) is int and e["blend"] >= 0)


_ITEMS = {"nodes": _node_fits, "edges": _edge_fits}


def _generator() -> str:
    from fvvgraph import __version__

    return f"fvvgraph {__version__}"


def graph_document(graph: MotionGraph, folder: str | os.PathLike[str] = ".") -> dict[str, Any]:
    """The JSON document of ``graph`` with clip paths relative to ``folder``."""
    base = Path(folder).resolve()
    clip_order = {c.name: k for k, c in enumerate(graph.clips)}
    nodes = sorted(graph.nx.nodes(data=True),
                   key=lambda nd: (clip_order[nd[1]["clip"]], nd[1]["start"], nd[1]["stop"], nd[0]))
    order = {n: k for k, (n, _) in enumerate(nodes)}
    edges = sorted(graph.nx.edges(data=True), key=lambda e: (order[e[0]], order[e[1]]))
    report = graph.prune_report
    return {
        "format": GRAPH_FORMAT, "version": 1, "generator": _generator(), "units": dict(_UNITS),
        "clips": [{"name": c.name, "path": relative_posix(c.path, base) if c.path else "",
                   "frames": c.frames,
                   "fps": c.fps, "labels": list(c.labels), "joints": c.joints, "layout": c.layout,
                   "take": c.take, "take_start": c.take_start,
                   **({"units": c.units, "units_note": c.units_note} if c.units else {})}
                  for c in graph.clips],
        "parameters": graph.parameters,
        "prune_report": report.to_dict() if report is not None else None,
        "nodes": [{"id": n, "clip": d["clip"], "start": int(d["start"]), "stop": int(d["stop"]),
                   "labels": list(d["labels"])} for n, d in nodes],
        "edges": [{"source": u, "target": v, "kind": d["kind"], "cost": float(d["cost"]),
                   "cost_per_joint_mm": d["cost_per_joint_mm"], "yaw": float(d["yaw"]),
                   "offset": [float(d["offset"][0]), float(d["offset"][1])],
                   "blend": int(d["blend"])} for u, v, d in edges],
    }


def write_graph(graph: MotionGraph, path: str | os.PathLike[str]) -> Path:
    """Write ``graph`` to ``path`` (graph.json) atomically and return the path."""
    p = Path(path)
    return write_json(p, graph_document(graph, p.parent))


def _check_numbers(doc: dict[str, Any], source: str) -> None:
    """What the schema cannot say: counts and frames fit in 64 bits, numbers are finite."""
    for k, c in enumerate(doc["clips"]):
        for key in ("frames", "joints", "take_start"):
            checked_int(c[key], source, f"'clips[{k}].{key}'")
        checked_number(c["fps"], source, f"'clips[{k}].fps'", positive=True)
    for k, e in enumerate(doc["edges"]):
        checked_int(e["blend"], source, f"'edges[{k}].blend'")
        for key in ("cost", "cost_per_joint_mm", "yaw"):
            if e[key] is not None:
                checked_number(e[key], source, f"'edges[{k}].{key}'")
        for x in e["offset"]:
            checked_number(x, source, f"'edges[{k}].offset'")


def _check_graph(doc: dict[str, Any], source: str) -> None:
    _check_numbers(doc, source)
    clips = {c["name"]: c for c in doc["clips"]}
    if len(clips) != len(doc["clips"]):
        raise InputError(f"{source}: 'clips': names must be unique")
    seen: dict[str, dict[str, Any]] = {}
    for k, node in enumerate(doc["nodes"]):
        where = f"{source}: 'nodes[{k}]' ({node['id']!r})"
        if node["id"] in seen:
            raise InputError(f"{where}: id is repeated")
        clip = clips.get(node["clip"])
        if clip is None:
            raise InputError(f"{where}: refers to clip {node['clip']!r}, which 'clips' lacks")
        if not 0 <= node["start"] < node["stop"] <= clip["frames"]:
            raise InputError(f"{where}: frames [{node['start']}, {node['stop']}) are outside clip "
                             f"'{clip['name']}' (0..{clip['frames']})")
        seen[node["id"]] = node
    for k, edge in enumerate(doc["edges"]):
        where = f"{source}: 'edges[{k}]'"
        for end in ("source", "target"):
            if edge[end] not in seen:
                raise InputError(f"{where}: '{end}' refers to node {edge[end]!r}, which 'nodes' "
                                 "lacks")
        u, v = seen[edge["source"]], seen[edge["target"]]
        cu, cv = clips[u["clip"]], clips[v["clip"]]
        same_clip = u["clip"] == v["clip"] and u["stop"] == v["start"]
        same_take = (cu["take"] and cu["take"] == cv["take"] and u["stop"] == cu["frames"]
                     and v["start"] == 0 and cu["take_start"] + cu["frames"] == cv["take_start"])
        if edge["kind"] == CONTINUATION and not (same_clip or same_take):
            raise InputError(f"{where}: a continuation must join consecutive frames of one clip "
                             f"or take, got {edge['source']!r} -> {edge['target']!r}")


def read_graph(path: str | os.PathLike[str]) -> MotionGraph:
    """Read graph.json (schema-validated; an unknown format or version raises
    :class:`~fvvgraph.errors.FormatVersionError`)."""
    p = Path(path)
    doc = read_json(p)
    check_format(doc, p, "graph")
    validate_document(doc, "graph", p)
    _check_graph(doc, str(p))
    clips = [ClipInfo(c["name"], c["frames"], float(c["fps"]), tuple(c["labels"]),
                      str((p.parent / c["path"]).resolve()) if c["path"] else "", c["joints"],
                      c["layout"], c["take"], c["take_start"], c.get("units", ""),
                      c.get("units_note", "")) for c in doc["clips"]]
    g = nx.DiGraph()
    g.add_nodes_from((n["id"], {"clip": n["clip"], "start": n["start"], "stop": n["stop"],
                                "labels": tuple(n["labels"])}) for n in doc["nodes"])
    g.add_edges_from((e["source"], e["target"], {
        "kind": e["kind"], "cost": float(e["cost"]), "cost_per_joint_mm": (
            None if e["cost_per_joint_mm"] is None else float(e["cost_per_joint_mm"])),
        "yaw": float(e["yaw"]), "offset": (float(e["offset"][0]), float(e["offset"][1])),
        "blend": e["blend"]}) for e in doc["edges"])
    report = doc["prune_report"]
    try:
        prune_report = PruneReport.from_dict(report) if report is not None else None
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        raise InputError(f"{p}: 'prune_report': malformed ({exc!r})") from exc
    return MotionGraph(g, clips, doc["parameters"], prune_report)


def write_walk(walk: Walk, path: str | os.PathLike[str], graph: MotionGraph, *,
               graph_path: str | os.PathLike[str] | None = None) -> Path:
    """Write ``walk`` (checked against ``graph``) to walk.json atomically."""
    check_walk(graph, walk)
    p = Path(path)
    steps = []
    for k, (clip, start, stop) in enumerate(walk_segments(graph, walk)):
        node = walk.nodes[k]
        entry = None
        if k > 0:
            e = graph.edge(walk.nodes[k - 1], node)
            entry = {"kind": e.kind, "cost": e.cost, "yaw": e.yaw, "offset": list(e.offset),
                     "blend": e.blend}
        steps.append({"node": node, "clip": clip, "start": start, "stop": stop, "edge": entry})
    frames = sum(stop - start for _, start, stop in walk_segments(graph, walk))
    doc = {"format": WALK_FORMAT, "version": 1, "generator": _generator(),
           "graph": relative_posix(graph_path, p.parent) if graph_path is not None else None,
           "kind": walk.kind, "parameters": dict(walk.parameters), "frames": frames,
           "steps": steps}
    return write_json(p, doc)


def read_walk(path: str | os.PathLike[str], graph: MotionGraph | None = None) -> Walk:
    """Read walk.json (schema-validated); with ``graph``, check every step is an edge of it."""
    p = Path(path)
    doc = read_json(p)
    check_format(doc, p, "walk")
    validate_document(doc, "walk", p)
    nodes = tuple(s["node"] for s in doc["steps"])
    try:
        walk = Walk(nodes, doc["kind"], doc["parameters"], doc["frames"])
        if graph is not None:
            check_walk(graph, walk)
    except GraphError as exc:  # the walk file's content: name the file
        raise InputError(f"{p}: {exc}") from exc
    return walk
