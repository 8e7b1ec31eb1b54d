"""``fvvgraph triangulate CAPTURE --out DIR``: 2D keypoints + calibration -> 3D clips per take."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from fvvgraph.conventions import UP_CHOICES
from fvvgraph.detector.triangulation.result import METHODS
from fvvgraph.skeleton import BUILTIN_LAYOUTS

__all__ = ["register", "run"]

_DESCRIPTION = """\
Triangulate every take of a capture folder (calibration + per-camera OpenPose JSON; layout in
docs/formats.md) into DIR/<take>.npz (format fvvgraph.clip v1, metres, Y up) and a quality summary
DIR/<take>.summary.json, printed too.

methods:
  paper   the paper's: unweighted least-squares ray intersection of the 2D joints with
          confidence >= 0.5, no undistortion, no outlier rejection
  robust  undistorted rays, camera-pair consensus with a pixel gate, left/right swap test,
          confidence- and distance-weighted IRLS, left/right kept straight over the take
          (docs/pose2d.md); reports uncertainty and why joints are missing
The default is the method of the 'default' detector preset.

Cameras are matched by name: a keypoint folder whose camera is not calibrated is an error; a
calibrated camera without keypoints is skipped with one warning. Nothing is written unless every
take succeeds.
"""


def _default_method() -> str:
    from fvvgraph.detector.triangulation.pipeline import default_method

    return default_method()


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "triangulate",
        help="2D keypoints x cameras -> 3D clips per take (+ a quality summary)",
        description=_DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("capture", type=Path, metavar="CAPTURE", help="the capture folder")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR",
                        help="folder for <take>.npz and <take>.summary.json")
    parser.add_argument("--method", choices=METHODS, default=None,
                        help=f"triangulation method (default: the 'default' preset's, "
                             f"now {_default_method()!r})")
    parser.add_argument("--layout", choices=sorted(BUILTIN_LAYOUTS), default=None,
                        help="keypoint layout where the files cannot tell (BODY_25 and BODY_25B "
                             "both have 25 keypoints); default: capture.toml's, else guessed")
    parser.add_argument("--fps", type=float, default=None,
                        help="frame rate of the takes (default: capture.toml's, else 30)")
    parser.add_argument("--up", choices=UP_CHOICES, default=None,
                        help="the calibration world's up axis (default: capture.toml's, else "
                             "auto: estimated from the cameras)")
    parser.add_argument("--max-gap", type=int, default=0, metavar="N",
                        help="fill gaps of at most N frames inside a joint's track (default 0: "
                             "none); longer gaps stay missing")
    parser.add_argument("--lowpass", type=float, default=None, metavar="HZ",
                        help="zero-phase Butterworth low-pass at HZ (default: none)")
    parser.add_argument("--take", action="append", default=None, metavar="NAME",
                        help="only this take (repeatable; default: every take)")
    parser.add_argument("--refine", action="store_true",
                        help="robust only: finish with Levenberg-Marquardt on the reprojection "
                             "error with the full (distorted) camera model")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from fvvgraph.cli._progress import progress_callback
    from fvvgraph.detector.triangulation.pipeline import triangulate_capture, write_takes
    from fvvgraph.errors import InputError

    # option errors name the option as typed; the library checks the rest
    if args.max_gap < 0:
        raise InputError(f"--max-gap: expected an integer >= 0 frames, got {args.max_gap}")
    if args.fps is not None and not args.fps > 0:
        raise InputError(f"--fps: expected a positive number, got {args.fps}")
    method = args.method or _default_method()
    if args.refine and method != "robust":
        raise InputError(f"--refine: only the 'robust' method refines, the method is {method!r}")
    results = triangulate_capture(
        args.capture, method=method, layout=args.layout, fps=args.fps, up=args.up,
        max_gap=args.max_gap, lowpass_hz=args.lowpass, takes=args.take, refine=args.refine,
        progress=progress_callback,
    )
    # Every take succeeded: only now write, each file atomically.
    written = write_takes(results, args.out)
    for result, (clip_path, summary_path) in zip(results, zip(written[::2], written[1::2],
                                                              strict=True), strict=True):
        print(result.summary.format())
        print(f"  wrote {clip_path} and {summary_path.name}")
    return 0
