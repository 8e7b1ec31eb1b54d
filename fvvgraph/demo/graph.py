"""Demo step: match points → pruned motion graph, its picture, quality, budget and a walk."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fvvgraph._io import atomic_write_text
from fvvgraph.demo.summary import Section, Table, facts

__all__ = ["WALK_LABELS", "section", "step"]

#: The goal-directed walk the demo plans: every label of the segmented takes, in acting order.
WALK_LABELS = ("stand", "start", "walk", "turn", "stop")
#: Frames each label but the last is shown before the walk moves on (4 s at 30 fps), so the walk
#: lasts well over 20 s and each action reads.
HOLD_FRAMES = 120


def step(out: Path, context: dict[str, Any], progress: Any) -> dict[str, Any]:
    """Build and prune the graph from the mocap step's matches (default cut check and node
    length); measure it at the cut; plan stand → start → walk → turn → stop with holds."""
    from fvvgraph.graph import (
        build_graph,
        draw_graph,
        frame_budget,
        graph_quality,
        load_clips,
        plan_walk,
        random_walk,
        walk_segments,
        write_graph,
        write_walk,
    )

    folder = out / "graph"
    with progress("motion graph", None) as advance:
        graph = build_graph(context["mocap"].matches_path, prune="labels", progress=advance)
    graph_path = write_graph(graph, folder / "graph.json")
    picture = folder / "graph.png"
    clips = load_clips(graph)
    draw_graph(graph, picture, clips=clips)
    draw_graph(graph, folder / "graph_clips.png", by="clip", clips=clips)
    quality = graph_quality(graph, clips=clips)
    budget = frame_budget(graph)
    walk = plan_walk(graph, list(WALK_LABELS), hold=HOLD_FRAMES)
    walk_path = write_walk(walk, folder / "walk_goal.json", graph, graph_path=graph_path)
    wander = random_walk(graph, 1800, rng=1)
    cuts_60s = sum(1 for u, v in zip(wander.nodes[:-1], wander.nodes[1:], strict=True)
                   if graph.edge(u, v).is_transition)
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
        "quality": quality.format(),
        "at_the_cut": {k: {s: None if x is None else round(x, 2) for s, x in v.items()}
                       for k, v in (q["cuts"] or {}).items()},
        "random_walk_60s_transitions": cuts_60s,
        "budget_graph": budget.to_dict().get("cost"),
        "budget_walk": walk_budget.to_dict().get("cost"),
    }


#: The measures of a transition at the cut (:func:`fvvgraph.graph.measure_cuts`), as the report
#: names them.
_CUT_MEASURES = {"jump_mm": "jump, mm per joint", "velocity_jump": "velocity jump, m/s per joint",
                 "added_acceleration": "added acceleration, m/s²",
                 "sliding_cm": "foot sliding (blend, lock), cm"}


def section(result: dict[str, Any]) -> Section:
    """The report's section of :func:`step`."""
    picture = Path(result["picture"])
    cuts = result["at_the_cut"]
    return Section(
        "The motion graph",
        f"Built from the match points and pruned to one strongly connected component: "
        f"{result['nodes']} nodes, {result['edges']} edges, "
        f"{100 * result['share_of_frames_kept']:.1f}% of the frames kept. The goal walk plays "
        f"{' → '.join(result['walk_labels_in_order'])} ({result['walk_frames']} frames).",
        tables=[
            facts({"transitions in a random walk of 60 s":
                       result["random_walk_60s_transitions"]}, ("", "value")),
            Table(("reconstructing", "reconstruction", "pose estimation", "total",
                   "times cheaper than everything captured"),
                  [(what, *(f"{cost['currency']}{cost[k]:,.0f}"
                            for k in ("reconstruction", "pose_estimation", "total")),
                    round(cost["saving_factor"], 1))
                   for what, cost in (("every graph frame", result["budget_graph"]),
                                      ("the goal walk's frames", result["budget_walk"]))
                   if cost is not None]),
            Table(("label", "worst response, frames"),
                  list(result["worst_response_frames"].items())),
            Table(("at the cut", *next(iter(cuts.values()), {}).keys()),
                  [(_CUT_MEASURES.get(name, name), *values.values())
                   for name, values in cuts.items()]),
        ],
        pictures=[("the graph, a box per label", picture),
                  ("the graph, a box per clip", picture.with_name("graph_clips.png"))],
        files=[("graph", result["graph"]), ("goal walk", result["walk"]),
               ("quality report", picture.with_name("quality.txt")),
               ("budget", picture.with_name("budget.txt"))])
