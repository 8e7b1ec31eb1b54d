"""``fvvgraph plan graph.json --labels ... --out plan/``: the cheapest frames to reconstruct."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from fvvgraph.cli._units import add_units_option

__all__ = ["register", "run"]

_DESCRIPTION = """\
Choose the cheapest frame ranges to reconstruct (handles included, priced by the budget's
rates) whose motion graph is strongly connected, holds at least --min-label of every asked
label, reaches any asked label from anywhere within --response, and uses only transitions
jumping at most --max-jump at the cut. Solved exactly as a mixed-integer program (HiGHS) where
it fits in --time-limit (the whole command's), else by a heuristic with a lower bound (the
program's LP relaxation or its dual bound after branching) and the gap.

Writes into --out: plan.json (format fvvgraph.plan v1: per take the ranges, the cost, every
constraint and whether it holds, the solver's status and gap), graph.json (the planned graph:
walk, play, quality, export and budget read it), summary.txt and timeline.png. Every
constraint is verified on the planned graph by the measures of `fvvgraph quality`; the
command to check it again is in plan.json. When no plan exists the command says which
constraint is in the way and what would make it feasible, exits 2 and writes nothing to --out.

On set, --library DIR keeps the plan's history: after each new take the report says what the
take added (labels newly covered, frames the plan now takes from it, money saved or spent).
"""


def register(subparsers: Any) -> None:
    from fvvgraph.cli._rates import add_rate_arguments

    parser = subparsers.add_parser(
        "plan", help="the cheapest frames to reconstruct that keep the character whole",
        description=_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("graph", type=Path, metavar="GRAPH_JSON", help="graph.json")
    parser.add_argument("--labels", nargs="+", required=True, metavar="LABEL",
                        help="labels the character must offer")
    parser.add_argument("--min-label", default="2s", metavar="SECONDS",
                        help="frames of each label the plan holds, e.g. 2s (default: "
                             "%(default)s)")
    parser.add_argument("--response", default="3s", metavar="SECONDS",
                        help="worst time from any frame to each label (default: %(default)s)")
    parser.add_argument("--max-jump", metavar="MM",
                        help="largest jump at the cut a transition may have, e.g. 40mm "
                             "(default: the graph's cut-check limit)")
    parser.add_argument("--budget", metavar="AMOUNT",
                        help="the plan may cost at most this, e.g. £5000")
    parser.add_argument("--handles", type=int, metavar="FRAMES",
                        help="frames each side of each range (default: the longest blend)")
    parser.add_argument("--method", choices=("auto", "milp", "heuristic"), default="auto",
                        help="auto: exact where it fits, else heuristic (default: %(default)s)")
    parser.add_argument("--time-limit", type=float, default=300.0, metavar="SECONDS",
                        help="for the whole command: reading the graph and its clips, the "
                             "search, verifying and writing the plan (default: %(default)s)")
    parser.add_argument("--no-clips", action="store_true",
                        help="judge transitions by the detector's score, not at the cut")
    add_rate_arguments(parser)
    parser.add_argument("--library", type=Path, metavar="DIR",
                        help="on set: keep the plan's history here and report what the newest "
                             "take changed")
    parser.add_argument("--out", type=Path, required=True, metavar="PLAN_DIR",
                        help="folder for plan.json, graph.json, summary.txt, timeline.png")
    add_units_option(parser, recorded=True)
    parser.set_defaults(run=run)


# Seconds (at most a tenth of --time-limit) kept for writing the plan's files after plan().
_WRITING = 10.0


def run(args: argparse.Namespace) -> int:
    import sys
    import time

    started = time.perf_counter()

    from fvvgraph.cli._progress import progress_callback
    from fvvgraph.cli._rates import rates_from
    from fvvgraph.errors import InfeasiblePlanError
    from fvvgraph.graph.frames import load_clips
    from fvvgraph.graph.io import read_graph
    from fvvgraph.graph.planning import (
        parse_millimetres,
        parse_money,
        parse_seconds,
        plan,
        write_plan,
    )
    from fvvgraph.graph.planning.onset import update_library

    min_label = parse_seconds(args.min_label, "--min-label")
    response = parse_seconds(args.response, "--response")
    max_jump = None if args.max_jump is None else parse_millimetres(args.max_jump, "--max-jump")
    budget = None if args.budget is None else parse_money(args.budget, "--budget")
    rates = rates_from(args)
    if not args.time_limit > 0:
        from fvvgraph.errors import InputError

        raise InputError(f"--time-limit: expected seconds > 0, got {args.time_limit:g}")
    graph = read_graph(args.graph)
    clips = None if args.no_clips else load_clips(graph, units=args.units)
    # What reading took, and what writing will, come out of the search's time.
    search = (args.time_limit - min(_WRITING, 0.1 * args.time_limit)
              - (time.perf_counter() - started))
    if search <= 0:
        from fvvgraph.errors import InputError

        raise InputError(f"--time-limit: {args.time_limit:g} s are spent reading "
                         f"{args.graph} and its clips; allow more")
    try:
        with progress_callback("plan") as advance:
            result = plan(graph, args.labels, min_label=min_label, response=response,
                          max_jump_mm=max_jump, budget=budget, rates=rates,
                          handles=args.handles, clips=clips, method=args.method,
                          time_limit=search, source=str(args.graph),
                          progress=advance)
    except InfeasiblePlanError as exc:
        if args.library is not None:
            report = update_library(args.library, graph, args.labels, None, reason=str(exc))
            print(report["report"], file=sys.stderr)
        raise
    library = (update_library(args.library, graph, args.labels, result)
               if args.library is not None else None)
    written = write_plan(result, args.out, graph_path=args.graph, source=graph,
                         library=library)
    print(result.format())
    if library is not None:
        print("on set:\n" + library["report"])
    print(f"wrote {written['plan']} (and graph.json, summary.txt, timeline.png)")
    return 0
