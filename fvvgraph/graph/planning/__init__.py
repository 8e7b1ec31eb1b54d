"""The reconstruction plan: the cheapest frames to reconstruct that keep the character whole.

::

    from fvvgraph.graph import read_graph, load_clips
    from fvvgraph.graph.planning import plan, write_plan
    graph = read_graph("graph.json")
    p = plan(graph, ["stand", "start", "walk", "turn", "stop"], min_label=2, response=3,
             clips=load_clips(graph))
    write_plan(p, "plan/", graph_path="graph.json")   # plan.json, graph.json, summary, picture

Modules: :mod:`~fvvgraph.graph.planning.constraints` (what a plan must hold),
:mod:`~fvvgraph.graph.planning.problem` (candidates and exact costs),
:mod:`~fvvgraph.graph.planning.milp` (the exact mixed-integer program),
:mod:`~fvvgraph.graph.planning.heuristic` (large graphs), :mod:`~fvvgraph.graph.planning.diagnose`
(why no plan exists), :mod:`~fvvgraph.graph.planning.solve` (:func:`plan`, verification),
:mod:`~fvvgraph.graph.planning.files` (plan.json and friends), :mod:`~fvvgraph.graph.planning.onset`
(updating a plan take by take).
"""

from __future__ import annotations

from fvvgraph._lazy import lazy_exports

_LAZY = {
    "PlanConstraints": "constraints", "parse_millimetres": "constraints",
    "parse_money": "constraints", "parse_seconds": "constraints",
    "Check": "solve", "Plan": "solve", "SolverReport": "solve", "plan": "solve",
    "planned_graph": "solve", "quality_requirements": "solve",
    "draw_plan_timeline": "files", "plan_document": "files", "read_plan": "files",
    "write_plan": "files",
    "diagnose": "diagnose",
    "update_library": "onset",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
