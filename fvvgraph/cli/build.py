"""``fvvgraph build matches.json --out graph.json``: the pruned motion graph."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from fvvgraph.cli._units import add_units_option, with_units

__all__ = ["register", "run"]

_DESCRIPTION = """\
Split every clip at its match points, join the pieces with continuations and transitions (both
directions of every match; a cut plays the source's matched frame i, then the target's frame j+1),
keep no node shorter than --min-node (cuts closer are merged, cheapest first), drop every
transition whose jump at the cut, measured on the clips, exceeds --max-jump, and prune to one
strongly connected component so no walk ever gets stuck. Writes graph.json
(format fvvgraph.graph v1, JSON Schema in the package) and prints what pruning cut.
"""


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "build", help="match points -> pruned motion graph (graph.json)",
        description=_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("matches", type=Path, metavar="MATCHES_JSON", help="matches.json")
    parser.add_argument("--out", required=True, type=Path, metavar="GRAPH_JSON",
                        help="the graph.json to write")
    parser.add_argument("--labels", type=Path, metavar="LABELS_TOML",
                        help="labels.toml overriding the labels the matches file gives")
    parser.add_argument("--prune", choices=("largest", "labels", "none"), default="largest",
                        help="largest: the strongly connected component with most frames; labels: "
                             "the one keeping most labels (default: %(default)s)")
    parser.add_argument("--keep-label", action="append", metavar="LABEL", dest="keep_labels",
                        help="with --prune labels: a label that must be kept (repeatable; "
                             "default: all)")
    parser.add_argument("--max-cost", type=float, metavar="METRES",
                        help="drop match points scoring above this (metres summed over joints)")
    parser.add_argument("--blend", type=_seconds, default=0.3, metavar="SECONDS",
                        help="cross-fade after each cut, seconds ('0.3' or '0.3s'; default: "
                             "%(default)s s, frames at each clip's rate)")
    parser.add_argument("--min-node", type=_seconds, default=0.3, metavar="SECONDS",
                        help="shortest node, seconds (default: %(default)s s; 0 cuts at every "
                             "match)")
    parser.add_argument("--max-jump", default="30", metavar="MM",
                        help="the cut check: drop transitions jumping more than MM per joint "
                             "(the joints the detector scored) at the cut, measured on the clips "
                             "the matches name (default: %(default)s; 'none' skips it)")
    parser.add_argument("--picture", type=Path, metavar="PNG",
                        help="also draw the graph: a box per label, transitions bundled with "
                             "their count and best/median jump")
    parser.add_argument("--picture-by", choices=("label", "clip", "frames"), default="label",
                        help="--picture: boxes per label or per clip, or every node and "
                             "transition on clip timelines (default: %(default)s)")
    add_units_option(parser, recorded=True)
    parser.set_defaults(run=run)


def _seconds(text: str) -> float:
    """``0.3`` or ``0.3s``: seconds (argparse reports a malformed one with the option's name)."""
    try:
        value = float(text[:-1] if text.endswith("s") else text)
    except ValueError:
        value = float("nan")
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"expected seconds >= 0 ('0.3' or '0.3s'), got {text!r}")
    return value


def run(args: argparse.Namespace) -> int:
    from fvvgraph.cli._progress import progress_callback
    from fvvgraph.errors import InputError
    from fvvgraph.graph.build import build_graph
    from fvvgraph.graph.io import write_graph

    if args.keep_labels and args.prune != "labels":
        raise InputError("--keep-label needs --prune labels")
    try:
        max_jump = None if args.max_jump.lower() == "none" else float(args.max_jump)
    except ValueError:
        raise InputError(f"--max-jump: expected millimetres or 'none', got "
                         f"{args.max_jump!r}") from None
    with progress_callback("build", total=3) as advance:
        graph = build_graph(with_units(args.matches, args.units), labels=args.labels,
                            prune=None if args.prune == "none" else args.prune,
                            required_labels=args.keep_labels, max_cost=args.max_cost,
                            blend_seconds=args.blend, min_node_seconds=args.min_node,
                            max_jump_mm=max_jump, progress=advance)
    write_graph(graph, args.out)
    print(f"{graph.nx.number_of_nodes()} nodes, {graph.n_transitions} transitions, "
          f"{graph.n_frames} of {graph.captured_frames} captured frames, labels: "
          f"{', '.join(graph.labels) or '(none)'}")
    if graph.prune_report is not None:
        print(graph.prune_report.format())
    for x in graph.parameters["build"].get("left_out") or ():
        best = x["best"]
        how = ("no match point joins it" if best is None else
               f"its best cut jumps {best['jump_mm']:.1f} mm per joint ({best['clip_a']}"
               f"[{best['frame_a']}] ~ {best['clip_b']}[{best['frame_b']}])")
        print(f"{x['kind']} {x['name']} ({x['frames']} frames) is not in the graph: {how}, "
              f"and the cut check keeps cuts up to {args.max_jump} mm (--max-jump)")
    if args.picture is not None:
        from fvvgraph.graph.picture import draw_graph

        draw_graph(graph, args.picture, by=args.picture_by)
        print(f"wrote {args.picture}")
    print(f"wrote {args.out}")
    return 0
