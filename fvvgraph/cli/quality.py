"""``fvvgraph quality graph.json --require ...``: graph-quality checks for content CI."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from fvvgraph.cli._units import add_units_option
from fvvgraph.errors import EXIT_REQUIREMENT

__all__ = ["register", "run"]


def _epilog() -> str:
    from fvvgraph.graph.quality import METRICS

    lines = ["requirements: METRIC[LABEL] OP VALUE, OP one of >= <= > < == =, e.g.",
             "  --require kept>=0.5 --require response[walk]<=90 --require reachable=walk,stop",
             "metrics:"]
    lines += [f"  {name:<14} {desc}" for name, (desc, _) in METRICS.items()]
    from fvvgraph.graph.surface_quality import SURFACE_METRICS

    lines += [f"  {name:<14} {desc} (with --meshes)" for name, (desc, _) in
              SURFACE_METRICS.items()]
    lines += ["metrics marked (clips) are measured on the clips the graph names (skipped with",
              "--no-clips); exit status: 0 all hold, 3 a requirement failed, 2 bad input or",
              "requirement, 1 an internal error"]
    return "\n".join(lines)


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "quality", help="measure a graph; exit 3 if a --require fails",
        description="Frames kept, components, label reachability and response times, "
                    "transition costs, branching and the longest stretch without a choice; "
                    "on the clips, every transition at the cut: jump, velocity jump, added "
                    "acceleration, foot sliding during the blend, and which takes and labels "
                    "are held only by transitions above --jump-limit.",
        epilog=_epilog(), formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("graph", type=Path, metavar="GRAPH_JSON", help="graph.json")
    parser.add_argument("--require", action="append", default=[], metavar="REQ",
                        help="a requirement (repeatable; syntax below)")
    parser.add_argument("--jump-limit", type=float, default=30.0, metavar="MM",
                        help="jump at the cut (mm per joint, the joints of the build's cut check) "
                             "a "
                             "shippable transition stays under (default: %(default)s, the "
                             "build's cut check)")
    parser.add_argument("--no-clips", action="store_true",
                        help="do not read the clips (no figures at the cut)")
    parser.add_argument("--meshes", type=Path, metavar="DIR",
                        help="reconstructed meshes, DIR/<take>/<frame>.ply|obj: every "
                             "transition is also measured at the cut on its two surfaces "
                             "(docs/meshes.md)")
    parser.add_argument("--missing-meshes", choices=("error", "skip"), default="error",
                        help="with --meshes: a planned frame without a mesh is an error, or "
                             "its transitions are left unmeasured (default: %(default)s)")
    parser.add_argument("--surface-limit", type=float, metavar="MM",
                        help="with --meshes: the surface distance (95th percentile) a "
                             "shippable transition stays under (default: 1.5 x --jump-limit)")
    parser.add_argument("--json", type=Path, metavar="PATH",
                        help="also write the figures as JSON (format fvvgraph.quality v1)")
    add_units_option(parser, recorded=True)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import sys

    from fvvgraph._io import write_json
    from fvvgraph.errors import InputError
    from fvvgraph.graph.io import read_graph
    from fvvgraph.graph.quality import check_requirements, graph_quality, parse_requirement
    from fvvgraph.graph.surface_quality import (
        check_surface_requirements,
        is_surface_requirement,
        parse_surface_requirement,
    )

    on_surface = [r for r in args.require if is_surface_requirement(r)]
    for text in on_surface:
        parse_surface_requirement(text)
    if on_surface and args.meshes is None:
        raise InputError(f"requirement {on_surface[0]!r} is measured on the meshes: give "
                         "--meshes DIR")
    if args.meshes is not None and args.no_clips:
        raise InputError("--meshes needs the clips (the meshes are checked against the "
                         "skeletons): drop --no-clips")
    requirements = [parse_requirement(r) for r in args.require
                    if not is_surface_requirement(r)]  # malformed: exit 2 first
    from fvvgraph.graph.frames import load_clips

    graph = read_graph(args.graph)
    clips = None if args.no_clips else load_clips(graph, units=args.units)
    surface = None
    if args.meshes is not None and clips is not None:
        from fvvgraph.cli._progress import progress_callback
        from fvvgraph.graph.meshes import bind_meshes
        from fvvgraph.graph.surface_quality import measure_surface_cuts

        with progress_callback("checking meshes") as advance:
            bound = bind_meshes(graph, args.meshes, clips, missing=args.missing_meshes,
                                progress=advance)
        with progress_callback("surfaces at the cut") as advance:
            surface = measure_surface_cuts(graph, clips, bound, jump_limit_mm=args.jump_limit,
                                           surface_limit_mm=args.surface_limit,
                                           progress=advance)
    report = graph_quality(graph, clips=clips, jump_limit_mm=args.jump_limit)
    failures = check_requirements(report, requirements)
    if surface is not None:
        failures += check_surface_requirements(surface, on_surface)
    print(report.format())
    if surface is not None:
        print(surface.format())
    if args.json is not None:
        figures = report.to_dict()
        if surface is not None:
            figures["surface"] = surface.to_dict()
        write_json(args.json, {"format": "fvvgraph.quality", "version": 1,
                               "graph": str(args.graph), "requirements": args.require,
                               "failures": failures, "figures": figures})
    if failures:
        failed = sum(any(line.startswith(f"{r}:") for line in failures) for r in args.require)
        print(f"{failed} of {len(args.require)} requirement(s) failed:", file=sys.stderr)
        for line in failures:
            print(f"  {line}", file=sys.stderr)
        return EXIT_REQUIREMENT
    if args.require:
        print(f"all {len(args.require)} requirement(s) hold")
    return 0
