"""The motion graph as a Godot 4 ``AnimationNodeStateMachine`` resource (``.tres``, text, format 3).

Use it as an ``AnimationTree``'s ``tree_root`` beside an ``AnimationPlayer`` holding the animations
of the GLB from :func:`fvvgraph.export.gltf.write_glb` (imported into Godot, the GLB's animations
keep their names; pass ``library`` if they live in a named ``AnimationLibrary``).

States — one per graph **node** (not per clip): a node is a frame range of a clip, so each state
is an ``AnimationNodeAnimation`` playing its clip's animation on a custom timeline:

=====================  ==========================================================================
``animation``          the clip's animation (``&"<library>/<clip>"`` with a library)
``use_custom_timeline`` ``true``
``start_offset``       ``start / fps`` seconds into the clip
``timeline_length``    ``(stop - start) / fps`` seconds
``stretch_time_scale`` ``false`` (play the window at the captured speed)
``loop_mode``          0 (none: the graph, not the clip, decides what follows)
=====================  ==========================================================================

State names are the node ids made safe for Godot (``walk_01:40-62`` → ``walk_01_40-62``); the
editor position puts clips in columns and their nodes in time order down each column.

Transitions — one ``AnimationNodeStateMachineTransition`` per graph edge:

=================  ==============================================================================
``switch_mode``    2 (*at end*): the source state plays to its last frame, then the cut — the
                   graph's semantics (``u.stop - 1`` is followed by ``v.start``)
``advance_mode``   continuation edges 2 (*auto*: the clip simply goes on), transitions 1
                   (*enabled*: taken by ``AnimationNodeStateMachinePlayback.travel()``)
``xfade_time``     ``blend / fps`` seconds (0 for a hard cut)
``priority``       0 for continuations; transitions 1, 2, … by increasing cost (cheapest first)
=================  ==============================================================================

``Start`` leads (auto) to the ``start`` node (default: the first node of the graph). The rigid
floor transform of each transition (``yaw``, ``offset``), which a state machine cannot apply, is
kept in the resource's ``metadata/fvvgraph`` dictionary together with the node ↔ state map, costs
and clip frame ranges, so a game script can move the character's root at each cut::

    {"format": "fvvgraph.godot", "version": 1, "library": "", "clips": [...], "nodes": [...],
     "transitions": [...]}      # as in fvvgraph.export._graph_doc.graph_document
"""

from __future__ import annotations

import json
import os
from collections import defaultdict
from pathlib import Path
from typing import Any

from fvvgraph._io import atomic_write_text
from fvvgraph.errors import input_error
from fvvgraph.export._graph_doc import graph_document
from fvvgraph.graph.model import CONTINUATION, MotionGraph

__all__ = ["GODOT_FORMAT", "GODOT_VERSION", "godot_state_machine", "write_godot_state_machine"]

GODOT_FORMAT = "fvvgraph.godot"
GODOT_VERSION = 1


def _real(x: float) -> str:
    """A float as Godot writes it (shortest repr that round-trips; integers keep ``.0``)."""
    text = repr(float(x))
    return text if ("." in text or "e" in text) else text + ".0"


def _string(s: str) -> str:
    return json.dumps(s)


def godot_state_machine(graph: MotionGraph, *, library: str = "", start: str | None = None) -> str:
    """The ``.tres`` text of ``graph``'s state machine (fields in the module docstring).

    Parameters
    ----------
    graph : MotionGraph
    library : str
        Name of the ``AnimationLibrary`` holding the clips (``""``: the default library).
    start : str, optional
        Node the ``Start`` state leads to; default the graph's first node.
    """
    doc = graph_document(graph)
    if not doc["nodes"]:
        raise input_error(None, "the graph has no nodes; nothing to put in a state machine",
                          field="graph")
    if start is not None:
        graph.check_node(start)
    fps = {c["name"]: c["fps"] for c in doc["clips"]}
    animation = {c["name"]: c["animation"] for c in doc["clips"]}
    state = {n["id"]: n["state"] for n in doc["nodes"]}
    prefix = f"{library}/" if library else ""

    sub: list[str] = []
    lines: list[str] = []
    columns: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for node in doc["nodes"]:
        columns[node["clip"]].append(node)
    clip_order = [c["name"] for c in doc["clips"]]
    lines.append("states/Start/position = Vector2(-250, 0)")
    for col, clip in enumerate(name for name in clip_order if name in columns):
        for row, node in enumerate(sorted(columns[clip], key=lambda n: n["start"])):
            sid = f"AnimationNodeAnimation_{len(sub)}"
            rate = fps[clip]
            sub.append(
                f'[sub_resource type="AnimationNodeAnimation" id="{sid}"]\n'
                f'animation = &{_string(prefix + animation[clip])}\n'
                f"use_custom_timeline = true\n"
                f"timeline_length = {_real((node['stop'] - node['start']) / rate)}\n"
                f"stretch_time_scale = false\n"
                f"start_offset = {_real(node['start'] / rate)}\n"
                f"loop_mode = 0\n")
            name = node["state"]
            lines.append(f'states/{name}/node = SubResource("{sid}")')
            lines.append(f"states/{name}/position = Vector2({col * 250}, {row * 100})")

    cuts = sorted((t for t in doc["transitions"] if t["kind"] != CONTINUATION),
                  key=lambda t: (t["cost"] is None, t["cost"] or 0.0, t["from"], t["to"]))
    rank = {(t["from"], t["to"]): k + 1 for k, t in enumerate(cuts)}
    first = start if start is not None else doc["nodes"][0]["id"]
    triples = []
    tid = f"AnimationNodeStateMachineTransition_{len(sub)}"
    sub.append(f'[sub_resource type="AnimationNodeStateMachineTransition" id="{tid}"]\n'
               f"advance_mode = 2\n")
    triples.append(f'"Start", {_string(state[first])}, SubResource("{tid}")')
    for t in doc["transitions"]:
        continuation = t["kind"] == CONTINUATION
        xfade = t["blend"] / fps[graph.nx.nodes[t["to"]]["clip"]]
        tid = f"AnimationNodeStateMachineTransition_{len(sub)}"
        sub.append(
            f'[sub_resource type="AnimationNodeStateMachineTransition" id="{tid}"]\n'
            f"xfade_time = {_real(xfade)}\n"
            f"switch_mode = 2\n"
            f"advance_mode = {2 if continuation else 1}\n"
            f"priority = {0 if continuation else rank[(t['from'], t['to'])]}\n")
        triples.append(f'{_string(state[t["from"]])}, {_string(state[t["to"]])}, '
                       f'SubResource("{tid}")')
    lines.append("transitions = [" + ", ".join(triples) + "]")
    lines.append("graph_offset = Vector2(-300, -100)")
    meta = {"format": GODOT_FORMAT, "version": GODOT_VERSION, "library": library, **doc}
    lines.append("metadata/fvvgraph = " + json.dumps(meta, allow_nan=False))
    header = (f'[gd_resource type="AnimationNodeStateMachine" load_steps={len(sub) + 1} '
              f"format=3]\n")
    return header + "\n" + "\n".join(sub) + "\n[resource]\n" + "\n".join(lines) + "\n"


def write_godot_state_machine(path: str | os.PathLike[str], graph: MotionGraph, *,
                              library: str = "", start: str | None = None) -> Path:
    """Write :func:`godot_state_machine` to a ``.tres`` file atomically."""
    target = Path(path)
    if target.suffix != ".tres":
        raise input_error(target, f"expected a .tres file, got {target.suffix!r}")
    return atomic_write_text(target, godot_state_machine(graph, library=library, start=start))
