"""``fvvgraph budget graph.json``: frames to reconstruct, seconds, and the cost against all."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

__all__ = ["register", "run"]

_DESCRIPTION = """\
The frames the graph (or the given walks, or a plan from `fvvgraph plan`) plays, per take,
widened by handles for blending and merged; their seconds; and the paper's cost model:
reconstruction per minute of content used, plus 2D pose estimation over every captured frame
on the render farm, against reconstructing everything captured.
"""


def register(subparsers: Any) -> None:
    from fvvgraph.cli._rates import add_rate_arguments

    parser = subparsers.add_parser(
        "budget", help="frames to reconstruct and what they cost",
        description=_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("graph", type=Path, metavar="GRAPH_JSON|PLAN",
                        help="graph.json, or a plan (plan.json or its folder): the planned "
                             "graph with the plan's handles and rates")
    parser.add_argument("--walk", action="append", type=Path, metavar="WALK_JSON",
                        help="budget only what these walks play (repeatable)")
    parser.add_argument("--handles", type=int, metavar="FRAMES",
                        help="frames added each side of each range (default: longest blend)")
    add_rate_arguments(parser)
    parser.add_argument("--json", type=Path, metavar="PATH",
                        help="also write the budget as JSON (format fvvgraph.budget v1)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from fvvgraph._io import write_json
    from fvvgraph.cli._rates import rates_from
    from fvvgraph.graph.budget import CostRates, frame_budget
    from fvvgraph.graph.io import read_graph, read_walk

    rates = rates_from(args)
    handles = args.handles
    if _is_plan(args.graph):
        from fvvgraph.graph.planning import read_plan

        doc, graph = read_plan(args.graph)
        if handles is None:
            handles = doc["constraints"]["handles"]
        rates = rates_from(args, CostRates(**doc["constraints"]["rates"]))
    else:
        graph = read_graph(args.graph)
    walks = [read_walk(p, graph) for p in args.walk] if args.walk else None
    budget = frame_budget(graph, walks, handles=handles, rates=rates)
    print(budget.format())
    if args.json is not None:
        write_json(args.json, {"format": "fvvgraph.budget", "version": 1,
                               "graph": str(args.graph), **budget.to_dict()})
    return 0


def _is_plan(path: Path) -> bool:
    """A plan folder, or a JSON file whose format is fvvgraph.plan."""
    from fvvgraph._io import read_json

    if path.is_dir():
        return True
    doc = read_json(path)
    return isinstance(doc, dict) and doc.get("format") == "fvvgraph.plan"
