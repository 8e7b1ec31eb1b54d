"""``fvvgraph pose2d VIDEOS_OR_IMAGES --out CAPTURE``: camera videos/images → OpenPose JSON."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

__all__ = ["register"]


def register(subparsers: Any) -> None:
    from fvvgraph.detector.pose2d.adapters import ADAPTERS
    from fvvgraph.detector.pose2d.derive import PRECISIONS
    from fvvgraph.detector.pose2d.run import (
        BOOTSTRAPS,
        BUNDLED_MODELS,
        DEFAULT_INPUT_SIZE,
        DEFAULT_LANES,
        DEFAULT_MAX_BATCH,
        DEFAULT_MODEL,
        DEFAULT_PRECISION,
        DEFAULT_THREADS,
    )

    p = subparsers.add_parser(
        "pose2d",
        help="camera videos or image folders -> OpenPose BODY_25 JSON capture (onnxruntime)",
        description=(
            "Estimate the performer's 2D keypoints in every frame of every camera with an ONNX "
            "pose model and write the capture folder `fvvgraph triangulate` reads: "
            "CAPTURE/keypoints/<camera>/<camera>_<frame>_keypoints.json (BODY_25)."
        ),
    )
    p.add_argument("inputs", nargs="+", metavar="VIDEOS_OR_IMAGES",
                   help="per camera a video or an image folder, or a folder holding them "
                        "(or a capture folder with videos/ or images/); cameras are named after "
                        "the file or folder")
    p.add_argument("--out", required=True, type=Path, metavar="CAPTURE",
                   help="capture folder to write")
    p.add_argument("--model", default=None, metavar="MODEL",
                   help=f"ONNX model file, or a bundled one: {', '.join(sorted(BUNDLED_MODELS))} "
                        f"(default {DEFAULT_MODEL}: BlazePose GHUM full, BODY_25 with heels and "
                        "toes; tfpose_mobilenet_thin has no feet; docs/pose2d.md compares them)")
    p.add_argument("--adapter", default="auto", choices=["auto", *ADAPTERS],
                   help="how to read the model (default: detected from its inputs and outputs)")
    p.add_argument("--bootstrap", default="auto", choices=list(BOOTSTRAPS),
                   help="how a top-down model (BlazePose) finds the performer on the first "
                        "frame and after losing the track: the bundled bottom-up model "
                        "(paf, the default) or the whole image")
    p.add_argument("--precision", default=DEFAULT_PRECISION, choices=list(PRECISIONS),
                   help="int8: the model statically quantised at first use from its shipped "
                        "calibration table (tfpose_mobilenet_thin has one; cached; faster, less "
                        "accurate: see "
                        f"benchmarks/bench_pose2d.py); default {DEFAULT_PRECISION}")
    p.add_argument("--input-size", default=None, metavar="WxH",
                   help="size of the crop around a tracked performer fed to a size-free model "
                        "(tfpose_mobilenet_thin; BlazePose runs at its own 256x256), "
                        f"multiples of 8 (default {DEFAULT_INPUT_SIZE[0]}x{DEFAULT_INPUT_SIZE[1]}; "
                        "'native': the model's own size)")
    p.add_argument("--max-batch", type=int, default=DEFAULT_MAX_BATCH, metavar="N",
                   help=f"most crops per model call (default {DEFAULT_MAX_BATCH}); also the "
                        "number of cameras estimated together in one process (a Dask task "
                        "runs one camera)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the cameras as tasks on a Dask cluster (tcp://host:8786), each "
                        "worker with its own onnxruntime session; the videos must be at the "
                        "same path on the workers")
    p.add_argument("--calibration", type=Path, default=None, metavar="FILE",
                   help="calibration copied unchanged into the capture (ready to triangulate)")
    p.add_argument("--threads", type=int, default=DEFAULT_THREADS,
                   help=f"intra-op CPU threads of each onnxruntime call (default "
                        f"{DEFAULT_THREADS}; 0: onnxruntime chooses)")
    p.add_argument("--lanes", type=int, default=DEFAULT_LANES, metavar="N",
                   help=f"camera groups estimated at once in one process, sharing the model "
                        f"(default {DEFAULT_LANES}: with one thread each, one per core of a "
                        "2-core machine; a single camera runs in one lane, so give it "
                        "--threads 2); the keypoints do not depend on it")
    p.add_argument("--ieee-denormals", action="store_true",
                   help="run the model with IEEE denormal floats instead of flushing them to "
                        "zero (about a quarter slower on x86-64; on the sample trial the "
                        "keypoints are the same bits)")
    p.add_argument("--provider", action="append", default=None, metavar="NAME",
                   help="onnxruntime execution provider (repeatable, e.g. cuda); "
                        "default: the best available")
    p.add_argument("--max-frames", type=int, default=None, metavar="N",
                   help="stop after N frames per camera")
    p.set_defaults(run=run)


def _input_size(text: str | None) -> tuple[int, int] | str | None:
    from fvvgraph.errors import InputError

    if text is None:
        return "default"
    if text.strip().lower() == "native":
        return None
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError(f"--input-size: expected WxH (e.g. 192x256) or 'native', got {text!r}"
                         ) from None
    return w, h


def run(args: argparse.Namespace) -> int:
    from fvvgraph.cli._progress import progress_callback
    from fvvgraph.detector.pose2d.capture import estimate_capture
    from fvvgraph.detector.pose2d.run import PoseSettings
    from fvvgraph.detector.pose2d.sources import discover_sources
    from fvvgraph.errors import InputError

    if args.threads < 0:
        raise InputError(f"--threads must be 0 or more, got {args.threads}")
    size = _input_size(args.input_size)
    fields: dict[str, object] = {}
    if size != "default":
        fields["input_size"] = size
    settings = PoseSettings(
        model=args.model or PoseSettings().model, adapter=args.adapter, bootstrap=args.bootstrap,
        precision=args.precision, threads=args.threads or None,
        providers=tuple(args.provider) if args.provider else None, max_batch=args.max_batch,
        lanes=args.lanes,
        flush_denormals=not args.ieee_denormals, **fields,  # type: ignore[arg-type]
    )
    sources = discover_sources(args.inputs)
    frames = [s.n_frames for s in sources]
    total: int | None = None
    if all(n is not None for n in frames):
        total = sum(min(n or 0, args.max_frames or (n or 0)) for n in frames)
    kept: list[str] = []

    def on_camera(name: str, estimated: bool) -> None:
        if not estimated:
            kept.append(name)

    with progress_callback("pose2d", total) as advance:
        out = estimate_capture(
            sources, args.out, calibration=args.calibration, settings=settings,
            scheduler=args.scheduler, max_frames=args.max_frames, progress=advance,
            on_camera=on_camera,
        )
    names = ", ".join(s.name for s in sources)
    print(f"wrote {out / 'keypoints'} ({len(sources)} cameras: {names})", file=sys.stdout)
    if kept:
        print(f"kept from an earlier run (complete and valid): {', '.join(kept)}",
              file=sys.stdout)
    return 0
