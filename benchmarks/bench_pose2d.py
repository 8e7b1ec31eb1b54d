"""Speed/accuracy of every 2D pose model on the Pose2Sim balancing trial: the table the default
model was chosen from.

One row per model x precision (x tracked-crop size for the size-free tf-pose model), at the
library's batch, threads, lanes and denormal flushing; models are bundled names or ``.onnx``
paths (``--models``), e.g. BlazePose heavy, which is not bundled. Each row with

- the model file's size and the precision it runs at;
- throughput: camera-frames/s of the whole pipeline (threaded video decoding, crops, model,
  decoding, tracking; a top-down model's first frame bootstrapped by tf-pose) over the first
  ``--speed-frames`` frames of the 4 videos, and its ratio against a reference run in the same
  process just before and after (tf-pose as exported, float32, batch 1, 432x368, on a fixed
  input): the ratio is what to compare across runs on a shared machine, the absolute figure is
  what this machine gave (print ``uptime`` beside it);
- accuracy, over the evaluation frames (default 0-79; the int8 calibration table was made from
  frames 80-99, never evaluated on): median pixel distance to the shipped OpenPose BODY_25B
  keypoints over the joints both layouts name alike (all cameras), the same over the feet only
  (heels, big and little toes), the share of the shipped keypoints matched, and the median 3D
  distance between triangulating our keypoints and triangulating the shipped JSON (same
  calibration, cm).

Rows meeting the acceptance figures (>= 8 camera-frames/s, <= 10 px, <= 2.5 cm) are marked, and
so is the library's default. ``--baseline FILE`` (a ``--save`` of an earlier run) compares the
ratios, refusing runs made on different providers.

    python benchmarks/bench_pose2d.py [--models tfpose_mobilenet_thin,pose_landmark_full,X.onnx]
        [--precisions float32,int8] [--sizes 240x320] [--speed-frames 24] [--eval-frames 0:80]
        [--threads 1] [--lanes 2] [--save F] [--baseline F]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fvvgraph.detector.pose2d import PoseEstimator, bundled_model, estimate_keypoints
from fvvgraph.detector.pose2d.run import (
    BOOTSTRAP_MODEL,
    BUNDLED_MODELS,
    DEFAULT_INPUT_SIZE,
    DEFAULT_LANES,
    DEFAULT_MAX_BATCH,
    DEFAULT_MODEL,
    DEFAULT_PRECISION,
    DEFAULT_THREADS,
)
from fvvgraph.detector.pose2d.session import open_session
from fvvgraph.errors import InputError
from fvvgraph.samples import pose2sim_demo, pose2sim_videos
from fvvgraph.skeleton import BODY_25, BODY_25B

ACCEPT_RATE, ACCEPT_PX, ACCEPT_CM = 8.0, 10.0, 2.5
FEET = [k for k, (i, _) in enumerate(BODY_25.common_joints(BODY_25B))
        if "Toe" in BODY_25.joints[i] or "Heel" in BODY_25.joints[i]]


def _videos() -> list[str]:
    folder = pose2sim_videos()
    return [str(folder / f"cam0{c}.mp4") for c in range(1, 5)]


class Reference:
    """The bundled tf-pose model as exported (float32, batch 1, 432x368) on a fixed input, with two
    intra-op threads and IEEE denormals: one fixed workload, whatever the settings measured."""

    def __init__(self) -> None:
        self.session = open_session(bundled_model(BOOTSTRAP_MODEL), threads=2,
                                    flush_denormals=False)
        shape = self.session.inputs[0].shape
        rng = np.random.default_rng(0)
        self.x = (rng.random((1, *shape[1:])) * 255).astype(np.float32)  # type: ignore[misc]
        self.session.run(self.x)

    def rate(self, repeats: int = 6) -> float:
        start = time.perf_counter()
        for _ in range(repeats):
            self.session.run(self.x)
        return repeats / (time.perf_counter() - start)


@dataclass
class Row:
    model: str
    megabytes: float
    precision: str
    size: tuple[int, int] | None
    rate: float
    ratio: float
    median_px: float | None = None
    feet_px: float | None = None
    median_cm: float | None = None
    matched: float | None = None

    def meets(self) -> bool:
        return (self.rate >= ACCEPT_RATE and self.median_px is not None
                and self.median_px <= ACCEPT_PX and self.median_cm is not None
                and self.median_cm <= ACCEPT_CM)

    def is_default(self) -> bool:
        return (self.model == DEFAULT_MODEL and self.precision == DEFAULT_PRECISION
                and self.size in (None, DEFAULT_INPUT_SIZE))


def _shipped() -> tuple[object, np.ndarray, np.ndarray, np.ndarray]:
    from fvvgraph.detector.triangulation.triangulate import triangulate_points
    from fvvgraph.io.calibration import read_calibration
    from fvvgraph.io.keypoints import read_openpose_views

    demo = pose2sim_demo()
    cameras = read_calibration(demo / "calibration" / "Calib_qualisys.toml")
    folders = {f"cam0{c}": demo / "pose" / f"cam{c}_json" for c in range(1, 5)}
    views = read_openpose_views(folders, "BODY_25B", cameras=cameras)
    order = cameras.ordered([f"cam0{c}" for c in range(1, 5)])
    ref_idx = [k for _, k in BODY_25.common_joints(BODY_25B)]
    ref3d = triangulate_points(views.points[:, :, ref_idx], views.confidence[:, :, ref_idx],
                               order, cutoff=0.5).positions
    return order, views.points[:, :, ref_idx], views.confidence[:, :, ref_idx], ref3d


def _accuracy(cams: list, frames: tuple[int, int],  # type: ignore[type-arg]
              shipped: tuple) -> tuple[float, float, float, np.ndarray]:  # type: ignore[type-arg]
    from fvvgraph.detector.triangulation.triangulate import triangulate_points

    order, ref_pts, _, ref3d = shipped
    start, stop = frames
    ours_idx = [i for i, _ in BODY_25.common_joints(BODY_25B)]
    pts = np.stack([c.points[start:stop] for c in cams])[:, :, ours_idx]
    conf = np.stack([c.confidence[start:stop] for c in cams])[:, :, ours_idx]
    ref = ref_pts[:, start:stop]
    px = np.linalg.norm(pts - ref, axis=-1)  # (C, F, J); NaN where either is missing
    ours3d = triangulate_points(pts, conf, order, cutoff=0.3).positions
    cm = 100 * np.linalg.norm(ours3d - ref3d[start:stop], axis=-1)
    matched = float(np.isfinite(px).sum() / np.isfinite(ref).all(axis=-1).sum())
    return float(np.nanmedian(px)), float(np.nanmedian(cm)), matched, px


def _timed(est: PoseEstimator, frames: int) -> tuple[float, list]:  # type: ignore[type-arg]
    start = time.perf_counter()
    cams = estimate_keypoints(_videos(), estimator=est, max_frames=frames)
    return sum(c.n_frames for c in cams) / (time.perf_counter() - start), cams


def _size(text: str) -> tuple[int, int]:
    w, h = (int(v) for v in text.lower().split("x"))
    return w, h


def _model_path(model: str) -> Path:
    return bundled_model(model) if model.removesuffix(".onnx") in BUNDLED_MODELS else Path(model)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", default=",".join(BUNDLED_MODELS),
                        help="bundled model names or .onnx paths, comma-separated")
    parser.add_argument("--precisions", default="float32,int8",
                        help="int8 runs for the models with a calibration table only")
    parser.add_argument("--sizes", default=f"{DEFAULT_INPUT_SIZE[0]}x{DEFAULT_INPUT_SIZE[1]}",
                        help="tracked-crop sizes WxH of a size-free model, comma-separated")
    parser.add_argument("--speed-frames", type=int, default=24, help="frames per camera timed")
    parser.add_argument("--eval-frames", default="0:80", help="start:stop evaluated on")
    parser.add_argument("--threads", type=int, default=DEFAULT_THREADS,
                        help="intra-op threads of each model call")
    parser.add_argument("--lanes", type=int, default=DEFAULT_LANES,
                        help="camera groups estimated at once")
    parser.add_argument("--save", type=Path, help="write the table as JSON")
    parser.add_argument("--baseline", type=Path, help="compare ratios with a saved run")
    args = parser.parse_args()
    models = args.models.split(",")
    sizes = [_size(v) for v in args.sizes.split(",")]
    precisions = args.precisions.split(",")
    evaluated = tuple(int(v) for v in args.eval_frames.split(":"))

    ref = Reference()
    provider = ref.session.providers[0]
    load = os.getloadavg()
    cpu = platform.processor() or platform.machine()
    print(f"== 2D pose, Pose2Sim balancing trial, 4 cameras; provider {provider}; "
          f"{args.threads} intra-op thread(s) x {args.lanes} lane(s), batch {DEFAULT_MAX_BATCH}; "
          f"{os.cpu_count()} CPUs ({cpu}); load average {load[0]:.2f} {load[1]:.2f} "
          f"{load[2]:.2f} at start")
    print(f"reference: tf-pose as exported, float32, batch 1, 432x368, 2 threads, IEEE "
          f"denormals, {ref.rate():.2f} runs/s now")
    shipped = _shipped()
    rows: list[Row] = []
    default_px: np.ndarray | None = None

    for model in models:
        path = _model_path(model)
        if not path.is_file():
            raise SystemExit(f"{path}: model file not found")
        megabytes = path.stat().st_size / 1e6
        for precision in precisions:
            for size in sizes:
                try:
                    est = PoseEstimator(model=str(path), precision=precision, input_size=size,
                                        threads=args.threads, lanes=args.lanes)
                except InputError as exc:  # e.g. int8 without a calibration table
                    print(f"{path.stem} {precision}: not run ({exc})")
                    break
                if est.providers[0] != provider:
                    raise SystemExit(f"refusing to compare: {path.stem} runs on "
                                     f"{est.providers[0]}, the reference on {provider}")
                size_free = est.adapter.kind == "bottom-up" and est.adapter.input_size == size
                _timed(est, 2)  # warm-up: first runs at each input size plan memory
                before = ref.rate()
                rate, _ = _timed(est, args.speed_frames)
                after = ref.rate()
                row = Row(path.stem, megabytes, precision, size if size_free else None, rate,
                          rate / (0.5 * (before + after)))
                _, full = _timed(est, evaluated[1])
                row.median_px, row.median_cm, row.matched, px = _accuracy(
                    full, evaluated, shipped)  # type: ignore[arg-type]
                feet = px[:, :, FEET]
                row.feet_px = float(np.nanmedian(feet)) if np.isfinite(feet).any() else None
                if row.is_default():
                    default_px = px
                rows.append(row)
                print(_format(row, header=len(rows) == 1), flush=True)
                if not size_free:
                    break  # a fixed-size model runs at its own size whatever was asked
    load = os.getloadavg()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the end; "
          f"process peak RSS {rss:.0f} MiB")
    print(f"* meets >= {ACCEPT_RATE:g} camera-frames/s, <= {ACCEPT_PX:g} px, <= {ACCEPT_CM:g} cm; "
          f"D: the library default ({DEFAULT_MODEL}, {DEFAULT_PRECISION}); px over the joints "
          "both layouts share, feet px over heels and toes, matched: share of the shipped "
          "keypoints we give too")
    if default_px is not None:
        names = [BODY_25.joints[i] for i, _ in BODY_25.common_joints(BODY_25B)]
        per_joint = ", ".join(
            f"{n} {np.nanmedian(default_px[:, :, j]):.1f}"
            if np.isfinite(default_px[:, :, j]).any() else f"{n} -"
            for j, n in enumerate(names))
        per_cam = ", ".join(f"cam0{c + 1} {np.nanmedian(default_px[c]):.1f}" for c in range(4))
        print(f"default, median px per camera: {per_cam}")
        print(f"default, median px per joint: {per_joint}")
    document = {"provider": provider, "load_average": list(load),
                "rows": [row.__dict__ for row in rows]}
    if args.save:
        args.save.write_text(json.dumps(document, indent=1, default=list))
    if args.baseline:
        return _compare(document, json.loads(args.baseline.read_text()))
    return 0


def _format(row: Row, header: bool) -> str:
    line = ""
    if header:
        line = (f"{'model':>22s} {'MB':>5s} {'precision':>9s} {'size':>7s} "
                f"{'cam-frames/s':>12s} {'x reference':>11s} {'median px':>9s} "
                f"{'feet px':>7s} {'median cm':>9s} {'matched':>7s}\n")
    feet = f"{row.feet_px:7.1f}" if row.feet_px is not None else f"{'-':>7s}"
    size = f"{row.size[0]}x{row.size[1]}" if row.size else "own"
    mark = ("*" if row.meets() else " ") + ("D" if row.is_default() else " ")
    return line + (f"{row.model:>22s} {row.megabytes:5.1f} {row.precision:>9s} {size:>7s} "
                   f"{row.rate:12.2f} {row.ratio:11.2f} {row.median_px:9.1f} {feet} "
                   f"{row.median_cm:9.2f} {row.matched:7.0%} {mark}")


def _compare(now: dict, before: dict) -> int:  # type: ignore[type-arg]
    if now["provider"] != before.get("provider"):
        print(f"refusing to compare: this run used {now['provider']}, the baseline "
              f"{before.get('provider')}", file=sys.stderr)
        return 2

    def key(r: dict) -> tuple:  # type: ignore[type-arg]
        return (r.get("model"), r["precision"], tuple(r["size"]) if r.get("size") else None)

    old = {key(r): r for r in before["rows"]}
    for r in now["rows"]:
        prev = old.get(key(r))
        if prev:
            print(f"{r['model']} {r['precision']} {r['size'] or 'own size'}: "
                  f"ratio {prev['ratio']:.2f} -> {r['ratio']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
