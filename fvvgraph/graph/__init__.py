"""Motion graphs from match points: build, prune, walk, control, measure, budget, files.

::

    from fvvgraph.graph import build_graph, plan_walk, walk_frames, load_clips, write_graph
    graph = build_graph("matches.json")                 # built and pruned (largest SCC)
    walk = plan_walk(graph, ["stand", "walk", "stop"])  # cheapest walk through those labels
    frames = walk_frames(graph, walk, load_clips(graph))
    write_graph(graph, "graph.json")

Modules: :mod:`~fvvgraph.graph.model` (``MotionGraph``), :mod:`~fvvgraph.graph.build`,
:mod:`~fvvgraph.graph.prune`, :mod:`~fvvgraph.graph.walk`, :mod:`~fvvgraph.graph.frames`,
:mod:`~fvvgraph.graph.controller`, :mod:`~fvvgraph.graph.roots`, :mod:`~fvvgraph.graph.quality`,
:mod:`~fvvgraph.graph.budget`, :mod:`~fvvgraph.graph.io`, :mod:`~fvvgraph.graph.picture`,
:mod:`~fvvgraph.graph.blend` (the root-aligned blend and the foot lock),
:mod:`~fvvgraph.graph.transition` (the frames a cut shows), :mod:`~fvvgraph.graph.cuts`
(transitions measured at the cut), :mod:`~fvvgraph.graph.cutpoints` (no node shorter than a
minimum), :mod:`~fvvgraph.graph.planning` (the reconstruction plan: ``plan(graph, labels,
...)``).
Names are imported lazily.
"""

from __future__ import annotations

from fvvgraph._lazy import lazy_exports

_LAZY = {
    "ClipInfo": "model", "Edge": "model", "MotionGraph": "model", "graph_arrays": "model",
    "node_id": "model",
    "build_graph": "build", "build_graph_arrays": "build",
    "MatchTable": "_matches", "matchset_table": "_matches", "read_matches_table": "_matches",
    "apply_labels": "_labels",
    "PruneReport": "prune", "prune_graph": "prune",
    "DwellPolicy": "walk", "Planner": "walk", "Walk": "walk", "check_walk": "walk",
    "plan_walk": "walk",
    "random_walk": "walk", "walk_segments": "walk",
    "WalkFrames": "frames", "load_clips": "frames", "walk_frames": "frames",
    "Controller": "controller", "FrameState": "controller",
    "RootTransform": "roots",
    "QualityReport": "quality", "assert_graph_quality": "quality", "check_requirements": "quality",
    "graph_quality": "quality", "parse_requirement": "quality",
    "Budget": "budget", "CostEstimate": "budget", "CostRates": "budget",
    "cost_estimate": "budget", "frame_budget": "budget",
    "load_schema": "io", "read_graph": "io", "read_walk": "io", "write_graph": "io",
    "write_walk": "io",
    "draw_graph": "picture",
    "CutTable": "cuts", "measure_cuts": "cuts", "blend_poses": "blend",
    "foot_contacts": "blend", "lock_feet": "blend",
    "edge_transition": "transition", "walk_transition": "transition",
    "Plan": "planning.solve", "PlanConstraints": "planning.constraints",
    "plan": "planning.solve", "read_plan": "planning.files", "write_plan": "planning.files",
}

__all__ = sorted(_LAZY)


__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
