"""``fvvgraph triangulate CAPTURE --out DIR``: 2D keypoints + calibration -> 3D clips per take."""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Any

from fvvgraph.detector.capture import UP_CHOICES
from fvvgraph.detector.triangulate import METHODS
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
          confidence- and distance-weighted IRLS; reports uncertainty and why joints are missing
The default is the method of the 'default' detector preset.

Cameras are matched by name: a keypoint folder whose camera is not calibrated is an error; a
calibrated camera without keypoints is skipped with one warning. Nothing is written unless every
take succeeds.
"""


def _default_method() -> str:
    from fvvgraph.detector.presets import get_preset

    return get_preset("default").triangulation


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


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_.") or "take"


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from fvvgraph.cli._progress import progress_callback
    from fvvgraph.clip import save_clip
    from fvvgraph.detector.capture import open_capture
    from fvvgraph.detector.presets import get_preset
    from fvvgraph.detector.smoothing import smooth_clip
    from fvvgraph.detector.triangulate import triangulate_keypoints
    from fvvgraph.detector.triangulation_report import (
        reprojection_residuals,
        summarize_triangulation,
        write_summary,
    )
    from fvvgraph.detector.world import to_fvvgraph, world_transform
    from fvvgraph.errors import InputError

    method = args.method or _default_method()
    if args.max_gap < 0:
        raise InputError(f"--max-gap: expected an integer >= 0 frames, got {args.max_gap}")
    if args.fps is not None and not (np.isfinite(args.fps) and args.fps > 0):
        raise InputError(f"--fps: expected a positive number, got {args.fps}")
    if args.refine and method != "robust":
        raise InputError(f"--refine: only the 'robust' method refines, the method is {method!r}")
    capture = open_capture(args.capture)
    fps = float(args.fps or capture.fps)
    if args.lowpass is not None and not (0 < args.lowpass < fps / 2):
        raise InputError(
            f"--lowpass: expected a cutoff in (0, {fps / 2:g}) Hz at {fps:g} fps, "
            f"got {args.lowpass}"
        )
    takes = list(args.take or capture.take_names)
    unknown = [t for t in takes if t not in capture.takes]
    if unknown:
        raise InputError(f"{capture.root}: --take: no take {unknown[0]!r}; takes are "
                         f"{capture.take_names}")
    up = args.up or capture.up

    results = []
    for take in takes:
        with progress_callback(f"reading {take}") as advance:
            keypoints = capture.read_take(take, args.layout, progress=advance)
        cameras = capture.cameras.ordered(keypoints.camera_names)
        transform = world_transform(up, cameras)
        options: dict[str, Any]
        if method == "paper":
            options = {"cutoff": get_preset("paper").confidence_cutoff}
        else:
            options = {"layout": keypoints.layout, "refine": args.refine}
        with progress_callback(f"triangulating {take}", keypoints.n_frames) as advance:
            if method == "robust":
                options["progress"] = advance
            clip, tri = triangulate_keypoints(keypoints, capture.cameras, method=method, fps=fps,
                                              name=take, **options)
        extras = dict(clip.extras)
        for name in ("uncertainty_m", "reasons"):
            if hasattr(tri, name):
                extras[name] = getattr(tri, name)
        clip = clip.with_(positions=to_fvvgraph(clip.positions, transform), extras=extras,
                          labels=capture.labels.labels_for(take),
                          source=f"{capture.root}: {clip.source}; {transform.describe()}")
        clip = smooth_clip(clip, max_gap=args.max_gap, cutoff_hz=args.lowpass)
        residual = None
        if method == "paper":
            residual = reprojection_residuals(tri.positions, keypoints.points, cameras, tri.used,
                                              distort=False)
        summary = summarize_triangulation(
            tri, keypoints.camera_names, keypoints.layout, take=take, method=method, fps=fps,
            residual_px=residual, positions=clip.positions, filled=clip.extras["filled"],
            world=transform,
        )
        results.append((take, clip, summary))

    # Every take succeeded: only now write, each file atomically.
    args.out.mkdir(parents=True, exist_ok=True)
    for take, clip, summary in results:
        base = _safe(take)
        save_clip(clip, args.out / f"{base}.npz")
        write_summary(summary, args.out / f"{base}.summary.json")
        print(summary.format())
        print(f"  wrote {args.out / (base + '.npz')} and {base}.summary.json")
    return 0
