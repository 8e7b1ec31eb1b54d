"""``fvvgraph segment TAKE... --out CLIPS_DIR``: long takes -> labelled clips."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from fvvgraph.cli._units import add_units_option

__all__ = ["register", "run"]

_DESCRIPTION = """\
Cut long takes (.bvh, .trc, DeepMimic .txt or clip .npz) into labelled clips and write each as
CLIPS_DIR/<take>_<label>_<nn>.npz, ready for `fvvgraph detect CLIPS_DIR/*.npz`. Clips remember
their take and where in it they start, so the graph continues from one into the next.

The rules (docs/segment.md) label stand, start, walk, stop and turn by the root's floor speed
and the body's heading; run, idle, crouch, jump, floor, getup and getdown by the body's
proportions. The [[ranges]] of a labels.toml (--label-file; docs/formats.md) label stretches of a
take with any labels, in seconds or frames, and override the rules where they cover it; with
--ranges-only they alone make clips.
"""


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "segment", help="long takes -> labelled clips (rules and labels.toml ranges)",
        description=_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("takes", nargs="+", type=Path, metavar="TAKE",
                        help="take files (.bvh, .trc, .txt, .npz)")
    parser.add_argument("--out", required=True, type=Path, metavar="CLIPS_DIR",
                        help="folder for the clips (created)")
    parser.add_argument("--labels", nargs="+", metavar="LABEL",
                        help="write only clips with these labels (default: all)")
    parser.add_argument("--label-file", type=Path, metavar="LABELS_TOML",
                        help="labels.toml whose [[ranges]] label stretches of the takes")
    parser.add_argument("--ranges-only", action="store_true",
                        help="only the label file's ranges make clips (no rules)")
    add_units_option(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from fvvgraph.clip import save_clip
    from fvvgraph.detector.segment import SEGMENT_LABELS, segment_take
    from fvvgraph.errors import InputError
    from fvvgraph.graph.frames import read_clip
    from fvvgraph.labels import LabelTable, read_labels

    if args.ranges_only and args.label_file is None:
        raise InputError("--ranges-only: needs --label-file (the ranges to cut)")
    table = read_labels(args.label_file) if args.label_file is not None else LabelTable()
    names = [p.stem for p in args.takes]
    if len(set(names)) != len(names):
        raise InputError(f"takes: names must be unique (they name the clips), got {names}")
    strays = sorted({r.take for r in table.ranges} - set(names))
    if strays:
        raise InputError(f"{table.source}: [[ranges]] name take(s) {strays} not given; takes "
                         f"are {names}")
    known = set() if args.ranges_only else set(SEGMENT_LABELS)
    known |= {label for r in table.ranges for label in r.labels[:1]}
    unknown = [x for x in args.labels or () if x not in known]
    if unknown:
        raise InputError(f"--labels: no clip can have label {unknown[0]!r}; expected some of "
                         f"{sorted(known)}")
    # read every take before writing anything
    takes = [read_clip(p, units=args.units) for p in args.takes]
    # and cut them all, so a bad range writes nothing; ranges name a take by its file's stem
    cut = [segment_take(take, ranges=table.ranges_for(name), ranges_only=args.ranges_only)
           for take, name in zip(takes, names, strict=True)]
    written = 0
    for take, all_clips in zip(takes, cut, strict=True):
        clips = [c for c in all_clips if not args.labels or c.labels[0] in args.labels]
        for clip in clips:
            save_clip(clip, args.out / f"{clip.name}.npz")
        counts: dict[str, int] = {}
        for c in clips:
            counts[c.labels[0]] = counts.get(c.labels[0], 0) + 1
        print(f"{take.name}: {take.n_frames} frames -> {len(clips)} clips ("
              + ", ".join(f"{n} {lab}" for lab, n in counts.items()) + ")")
        written += len(clips)
    print(f"wrote {written} clips to {args.out}/")
    return 0
