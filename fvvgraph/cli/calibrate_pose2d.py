"""``python -m fvvgraph.cli.calibrate_pose2d``: measure the int8 calibration table of a pose model.

A maintainer's tool, not a ``fvvgraph`` command: it remakes the activation ranges shipped beside
the bundled models (``fvvgraph/models/<model>.int8-calibration.json``, see
:mod:`fvvgraph.detector.pose2d.calibrate`), on frames never used to evaluate the int8 variant::

    python -m fvvgraph.cli.calibrate_pose2d --float-nodes Openpose/
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from fvvgraph.detector.pose2d.calibrate import calibrate_model
from fvvgraph.detector.pose2d.run import PoseSettings

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("videos", nargs="*", help="calibration videos (default: the Pose2Sim "
                        "balancing trial's four videos)")
    parser.add_argument("--model", default=PoseSettings().model)
    parser.add_argument("--frames", default="80:100", help="start:stop (default 80:100)")
    parser.add_argument("--input-size", default=None, help="WxH of tracked crops")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--float-nodes", action="append", default=[], metavar="PREFIX",
                        help="leave nodes whose name starts with PREFIX in float (repeatable)")
    args = parser.parse_args(argv)
    videos = args.videos
    if not videos:
        from fvvgraph.samples import pose2sim_videos

        videos = sorted(str(p) for p in pose2sim_videos().glob("cam0*.mp4"))
    start, stop = (int(v) for v in args.frames.split(":"))
    size = PoseSettings().input_size
    if args.input_size:
        w, h = (int(v) for v in args.input_size.lower().split("x"))
        size = (w, h)
    table = calibrate_model(videos, args.out, settings=PoseSettings(model=args.model,
                                                                    input_size=size),
                            frames=(start, stop), float_nodes=args.float_nodes)
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
