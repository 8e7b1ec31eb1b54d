"""``fvvgraph walk graph.json (--random N | --to LABEL ...) --out walk.json``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

__all__ = ["register", "run"]

_DESCRIPTION = """\
A random walk of N frames (seeded; after each transition it stays --dwell seconds in the clip,
then draws its way out with transitions weighted by their quality), or the cheapest walk
through nodes carrying the given labels in order (--to stand walk stop), minimising
cost-weight x transition cost (metres) + length-weight x seconds played. Writes walk.json
(format fvvgraph.walk v1).
"""


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "walk", help="random or goal-directed walk on a graph -> walk.json",
        description=_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("graph", type=Path, metavar="GRAPH_JSON", help="graph.json")
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--random", type=int, metavar="N", help="random walk of N frames")
    what.add_argument("--to", nargs="+", metavar="LABEL",
                      help="cheapest walk through these labels, in order")
    parser.add_argument("--out", required=True, type=Path, metavar="WALK_JSON",
                        help="the walk.json to write")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default: %(default)s)")
    parser.add_argument("--start", metavar="NODE",
                        help="first node (default: random for --random, cheapest for --to)")
    parser.add_argument("--p-transition", type=float, metavar="P",
                        help="--random: once it may leave a clip, the chance of cutting where "
                             "the clip could continue (default: by weights)")
    parser.add_argument("--dwell", type=float, default=1.0, metavar="SECONDS",
                        help="time in a clip after a transition before the next (--random, "
                             "and --to keeps to it too; default: %(default)s s)")
    parser.add_argument("--quality-scale", type=float, default=10.0, metavar="MM",
                        help="--random: a transition weighs exp(-its mm per joint / MM) against "
                             "1 for continuing the clip (default: %(default)s)")
    parser.add_argument("--cost-weight", type=float, default=1.0,
                        help="--to: weight per metre of transition cost (default: %(default)s)")
    parser.add_argument("--hold", type=float, default=0.5, metavar="SECONDS",
                        help="--to: how long each label but the last is shown before the walk "
                             "moves on to the next (default: %(default)s s; 0: just reach it)")
    parser.add_argument("--length-weight", type=float, default=1.0,
                        help="--to: weight per second played (default: %(default)s)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from fvvgraph.errors import InputError
    from fvvgraph.graph.io import read_graph, write_walk
    from fvvgraph.graph.walk import DwellPolicy, plan_walk, random_walk, walk_segments

    graph = read_graph(args.graph)
    if args.random is not None:
        policy = DwellPolicy(args.dwell, args.quality_scale, args.p_transition)
        walk = random_walk(graph, args.random, rng=args.seed, start=args.start, policy=policy)
    else:
        policy = DwellPolicy(args.dwell)
        if not args.hold >= 0:
            raise InputError(f"--hold: expected seconds >= 0, got {args.hold}")
        fps = max(c.fps for c in graph.clips)
        walk = plan_walk(graph, args.to, start=args.start, cost_weight=args.cost_weight,
                         length_weight=args.length_weight, hold=max(1, round(args.hold * fps)),
                         policy=policy)
    write_walk(walk, args.out, graph, graph_path=args.graph)
    segments = walk_segments(graph, walk)
    frames = sum(b - a for _, a, b in segments)
    seconds = sum((b - a) / graph.clip(c).fps for c, a, b in segments)
    cuts = sum(1 for u, v in zip(walk.nodes[:-1], walk.nodes[1:], strict=True)
               if graph.edge(u, v).is_transition)
    print(f"{walk.kind} walk: {len(segments)} nodes, {frames} frames ({seconds:.1f} s), "
          f"{cuts} transitions")
    runs: list[list[Any]] = []  # a clip played on through consecutive nodes is one line
    for clip, a, b in segments:
        if runs and runs[-1][0] == clip and runs[-1][2] == a:
            runs[-1][2] = b
        else:
            runs.append([clip, a, b])
    for clip, a, b in runs:
        print(f"  {clip} [{a}, {b}) {', '.join(graph.clip(clip).labels)}")
    print(f"wrote {args.out}")
    return 0
