"""Demo step: match points → pruned motion graph, its picture, quality, budget and a walk."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fvvgraph._io import atomic_write_text

__all__ = ["WALK_LABELS", "step"]

#: The goal-directed walk the demo plans: the paper's start–walk–stop sequence (Figure 1).
WALK_LABELS = ("stand", "walk", "stop")
#: Frames each label but the last is shown before the walk moves on (half a second at 30 fps).
HOLD_FRAMES = 15


def step(out: Path, context: dict[str, Any], progress: Any) -> dict[str, Any]:
    """Build and prune the graph from the mocap step's matches; plan stand → walk → stop."""
    from fvvgraph.graph import (
        build_graph,
        draw_graph,
        frame_budget,
        graph_quality,
        plan_walk,
        walk_segments,
        write_graph,
        write_walk,
    )

    folder = out / "graph"
    with progress("motion graph", None) as advance:
        graph = build_graph(context["mocap"].matches_path, prune="labels", progress=advance)
    graph_path = write_graph(graph, folder / "graph.json")
    picture = folder / "graph.png"
    draw_graph(graph, picture, title="Motion graph of the real mocap clips (pruned)")

    quality = graph_quality(graph)
    budget = frame_budget(graph)
    walk = plan_walk(graph, list(WALK_LABELS), hold=HOLD_FRAMES)
    walk_path = write_walk(walk, folder / "walk_stand_walk_stop.json", graph, graph_path=graph_path)
    walk_budget = frame_budget(graph, [walk])
    atomic_write_text(folder / "quality.txt", quality.format() + "\n")
    atomic_write_text(folder / "budget.txt", budget.format() + "\n\nOnly the demo walk:\n"
                      + walk_budget.format() + "\n")
    if graph.prune_report is not None:
        atomic_write_text(folder / "prune_report.txt", graph.prune_report.format() + "\n")

    labels_seen: list[str] = []
    for clip_name, _, _ in walk_segments(graph, walk):
        label = graph.clip(clip_name).labels[0] if graph.clip(clip_name).labels else clip_name
        if not labels_seen or labels_seen[-1] != label:
            labels_seen.append(label)
    context["graph"] = {"graph": graph, "graph_path": graph_path, "walk": walk,
                        "walk_path": walk_path}
    q = quality.to_dict()
    return {
        "graph": str(graph_path),
        "picture": str(picture),
        "nodes": graph.nx.number_of_nodes(),
        "edges": graph.nx.number_of_edges(),
        "share_of_frames_kept": round(q["kept"], 3),
        "worst_response_frames": {lq["label"]: lq["response_worst"] for lq in q["labels"]},
        "walk": str(walk_path),
        "walk_labels_in_order": labels_seen,
        "walk_frames": int(sum(b - a for _, a, b in walk_segments(graph, walk))),
        "budget_graph": budget.to_dict().get("cost"),
        "budget_walk": walk_budget.to_dict().get("cost"),
    }
