"""``fvvgraph segment TAKE... --out CLIPS_DIR``: long takes -> labelled clips."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from fvvgraph.cli._units import add_units_option

__all__ = ["register", "run"]

_DESCRIPTION = """\
Cut long takes (.bvh, .trc or clip .npz) into clips labelled stand, start, walk, stop and turn by
the root's floor speed and the body's heading (the demo's segmentation), and write each as
CLIPS_DIR/<take>_<label>_<nn>.npz, ready for `fvvgraph detect CLIPS_DIR/*.npz`. Clips remember
their take and where in it they start, so the graph continues from one into the next.
"""


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "segment", help="long takes -> labelled stand/start/walk/stop/turn clips",
        description=_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("takes", nargs="+", type=Path, metavar="TAKE",
                        help="take files (.bvh, .trc, .npz)")
    parser.add_argument("--out", required=True, type=Path, metavar="CLIPS_DIR",
                        help="folder for the clips (created)")
    parser.add_argument("--labels", nargs="+", metavar="LABEL",
                        help="write only clips with these labels (default: all of stand, start, "
                             "walk, stop, turn)")
    add_units_option(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from fvvgraph.clip import save_clip
    from fvvgraph.detector.segment import SEGMENT_LABELS, segment_take
    from fvvgraph.errors import InputError
    from fvvgraph.graph.frames import read_clip

    wanted = tuple(args.labels) if args.labels else SEGMENT_LABELS
    unknown = [x for x in wanted if x not in SEGMENT_LABELS]
    if unknown:
        raise InputError(f"--labels: {unknown[0]!r} is not a segment label; expected some of "
                         f"{list(SEGMENT_LABELS)}")
    names = [p.stem for p in args.takes]
    if len(set(names)) != len(names):
        raise InputError(f"takes: names must be unique (they name the clips), got {names}")
    # every take is read before anything is written
    takes = [read_clip(p, units=args.units) for p in args.takes]
    written = 0
    for take in takes:
        clips = [c for c in segment_take(take) if c.labels and c.labels[0] in wanted]
        for clip in clips:
            save_clip(clip, args.out / f"{clip.name}.npz")
        counts = {lab: sum(1 for c in clips if c.labels[0] == lab) for lab in wanted}
        print(f"{take.name}: {take.n_frames} frames -> {len(clips)} clips ("
              + ", ".join(f"{n} {lab}" for lab, n in counts.items()) + ")")
        written += len(clips)
    print(f"wrote {written} clips to {args.out}/")
    return 0
