"""``fvvgraph onset TAKE... --library DIR --labels ...``: the verdict on a take, on set."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

__all__ = ["register"]

_DESCRIPTION = """\
Add a take to the on-set library in DIR (created on the first take), build the graph of
everything filmed so far, plan its reconstruction and say what the take brought: the labels it
newly covers, the transitions it adds into the graph and their jump at the cut, the plan's
change in frames and money (priced as fvvgraph budget prices them), and what is still
missing, as what to shoot next. A take is segmented into labelled clips first (the rules of
fvvgraph segment) unless --no-segment; clip files (.npz) from fvvgraph segment are added as
they are. Several operators may add to one library at once: adds wait for each other.
"""


def register(sub: Any) -> None:
    from fvvgraph.cli._rates import add_rate_arguments

    parser = sub.add_parser("onset", help="add a take to the on-set library and say what it "
                            "brought and what is still missing",
                            description=_DESCRIPTION,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("takes", nargs="+", type=Path, metavar="TAKE",
                        help="the take (.bvh, .trc) or its clips (.npz)")
    parser.add_argument("--library", type=Path, required=True, metavar="DIR",
                        help="the on-set library (created on the first take)")
    parser.add_argument("--labels", nargs="+", required=True, metavar="LABEL",
                        help="the labels the character must offer")
    parser.add_argument("--min-label", default="2s", metavar="SECONDS",
                        help="material of each label the plan must hold (default: "
                             "%(default)s)")
    parser.add_argument("--response", default="3s", metavar="SECONDS",
                        help="worst time from any planned frame to each label (default: "
                             "%(default)s)")
    parser.add_argument("--threshold", default="40mm", metavar="MM",
                        help="match threshold when the library is created, per joint; also "
                             "the cut check's limit (default: %(default)s)")
    parser.add_argument("--time-limit", type=float, default=20.0, metavar="SECONDS",
                        help="for the plan's search (default: %(default)s)")
    parser.add_argument("--no-segment", action="store_true",
                        help="add each take as one clip instead of segmenting it")
    parser.add_argument("--json", type=Path, metavar="PATH",
                        help="also write the verdict as JSON (format fvvgraph.verdict v1)")
    parser.add_argument("--picture", type=Path, metavar="PNG",
                        help="also draw the verdict: the takes' timelines with the planned "
                             "frames, the label graph with the take's transitions")
    add_rate_arguments(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from fvvgraph._io import write_json
    from fvvgraph.cli._rates import rates_from
    from fvvgraph.detector.segment import segment_take
    from fvvgraph.graph.planning import parse_seconds
    from fvvgraph.graph.verdict import add_take, draw_verdict
    from fvvgraph.io.mocap import read_clip_file

    min_label = parse_seconds(args.min_label, "--min-label")
    response = parse_seconds(args.response, "--response")
    clips = []
    for path in args.takes:
        clip = read_clip_file(path)
        if args.no_segment or path.suffix.lower() == ".npz":
            clips.append(clip)
        else:
            clips += segment_take(clip)
    verdict, graph, plan = add_take(
        args.library, clips, args.labels, threshold=args.threshold, min_label=min_label,
        response=response, time_limit=args.time_limit, rates=rates_from(args))
    print(verdict.format())
    if args.json is not None:
        write_json(args.json, {"format": "fvvgraph.verdict", "version": 1,
                               **json.loads(json.dumps(verdict.to_dict()))})
        print(f"wrote {args.json}")
    if args.picture is not None:
        draw_verdict(verdict, graph, plan, args.picture)
        print(f"wrote {args.picture}")
    return 0
