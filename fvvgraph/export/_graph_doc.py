"""The motion graph as plain data for every exporter (glTF extras, Godot metadata, USD prims).

``graph_document(graph)`` returns::

    {"clips": [{"name", "frames", "fps", "labels", "take", "take_start", "animation"}],
     "nodes": [{"id", "clip", "start", "stop", "labels", "state"}],
     "transitions": [{"from", "to", "kind", "cost", "cost_per_joint_mm", "blend", "yaw", "offset"}]}

``nodes[].start/stop`` are clip frames (half-open); ``transitions`` lists *every* edge, the
``kind`` telling a ``"continuation"`` (next node of the same clip) from a ``"transition"`` (a cut);
``cost`` is metres summed over joints, ``yaw`` radians about +Y and ``offset`` ``[x, z]`` metres
(the floor transform carrying the target clip into the source clip's space), ``blend`` frames.
``clips[].animation`` and ``nodes[].state`` are the engine-safe names the glTF animations and
Godot states get (see :func:`engine_names`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from typing import Any

from fvvgraph.graph.model import MotionGraph

__all__ = ["engine_names", "graph_document"]


def engine_names(names: Iterable[str]) -> dict[str, str]:
    """Map names to unique ones of letters, digits, ``_`` and ``-`` (safe in Godot and glTF)."""
    out: dict[str, str] = {}
    taken: set[str] = set()
    for name in names:
        clean = re.sub(r"[^A-Za-z0-9_\-]", "_", name) or "_"
        base, n = clean, 1
        while clean in taken:
            clean = f"{base}_{n}"
            n += 1
        taken.add(clean)
        out[name] = clean
    return out


def _number(x: Any) -> float | None:
    if x is None:
        return None
    value = float(x)
    return value if math.isfinite(value) else None


def graph_document(graph: MotionGraph) -> dict[str, Any]:
    """The clips, nodes and edges of ``graph`` as JSON-ready data (see the module docstring)."""
    animation = engine_names(c.name for c in graph.clips)
    state = engine_names(str(n) for n in graph.nx.nodes)
    clips = [{"name": c.name, "frames": c.frames, "fps": c.fps, "labels": list(c.labels),
              "take": c.take_name, "take_start": c.take_start, "animation": animation[c.name]}
             for c in graph.clips]
    nodes = [{"id": str(n), "clip": d["clip"], "start": int(d["start"]), "stop": int(d["stop"]),
              "labels": list(d.get("labels", ())), "state": state[str(n)]}
             for n, d in graph.nx.nodes(data=True)]
    transitions = []
    for u, v in graph.nx.edges:
        e = graph.edge(u, v)
        transitions.append({
            "from": str(u), "to": str(v), "kind": e.kind, "cost": _number(e.cost),
            "cost_per_joint_mm": _number(e.cost_per_joint_mm), "blend": e.blend,
            "yaw": e.yaw, "offset": [e.offset[0], e.offset[1]],
        })
    return {"clips": clips, "nodes": nodes, "transitions": transitions}
