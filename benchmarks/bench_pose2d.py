"""Speed/accuracy of the 2D pose front end on the Pose2Sim balancing trial, in one run.

One table: input size x precision (float32 | int8) x batch (crops per model call), each row with

- throughput: camera-frames/s of the whole pipeline (threaded video decoding, crops, model,
  part-affinity decoding, tracking) over the first ``--speed-frames`` frames of the 4 videos,
  and its ratio against a reference run in the same process just before and after (the bundled
  model as exported, float32, batch 1, its own 432x368 size, on a fixed input): the ratio is what
  to compare across runs on a shared machine, the absolute figure is what this machine gave;
- accuracy, over the evaluation frames (default 0-79; the int8 calibration table was made from
  frames 80-99, never evaluated on): median pixel distance to the shipped OpenPose BODY_25B
  keypoints (shared joints, all cameras), and median 3D distance between triangulating our
  keypoints and triangulating the shipped JSON (same calibration, cm).

Rows meeting the acceptance figures (>= 8 camera-frames/s, <= 15 px, <= 4 cm) are marked; the
library's defaults are marked too. The execution provider is printed, every session must use
the same one, and ``--baseline FILE`` (a ``--save`` of an earlier run) refuses to compare runs
made on different providers.

    python benchmarks/bench_pose2d.py [--sizes 432x368,192x256] [--precisions float32,int8]
        [--batches 1,4] [--speed-frames 24] [--eval-frames 0:80] [--save F] [--baseline F]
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
from fvvgraph.detector.pose2d.run import DEFAULT_INPUT_SIZE, DEFAULT_MAX_BATCH, DEFAULT_PRECISION
from fvvgraph.detector.pose2d.session import open_session
from fvvgraph.samples import pose2sim_demo, pose2sim_videos
from fvvgraph.skeleton import BODY_25, BODY_25B

ACCEPT_RATE, ACCEPT_PX, ACCEPT_CM = 8.0, 15.0, 4.0


def _videos() -> list[str]:
    folder = pose2sim_videos()
    return [str(folder / f"cam0{c}.mp4") for c in range(1, 5)]


class Reference:
    """The bundled model as exported (float32, batch 1, 432x368) on a fixed input."""

    def __init__(self, threads: int) -> None:
        self.session = open_session(bundled_model(), threads=threads)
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
    size: tuple[int, int]
    precision: str
    batch: int
    rate: float
    ratio: float
    median_px: float | None = None
    median_cm: float | None = None
    matched: float | None = None
    identical_to_batched: bool | None = None

    def meets(self) -> bool:
        return (self.rate >= ACCEPT_RATE and self.median_px is not None
                and self.median_px <= ACCEPT_PX and self.median_cm is not None
                and self.median_cm <= ACCEPT_CM)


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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="432x368,240x320,192x256,160x224",
                        help="tracked-crop sizes WxH, comma-separated (432x368: the model's own)")
    parser.add_argument("--precisions", default="float32,int8")
    parser.add_argument("--batches", default=f"1,{DEFAULT_MAX_BATCH}")
    parser.add_argument("--speed-frames", type=int, default=24, help="frames per camera timed")
    parser.add_argument("--eval-frames", default="0:80", help="start:stop evaluated on")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--save", type=Path, help="write the table as JSON")
    parser.add_argument("--baseline", type=Path, help="compare ratios with a saved run")
    args = parser.parse_args()
    sizes = [_size(s) for s in args.sizes.split(",")]
    precisions = args.precisions.split(",")
    batches = [int(b) for b in args.batches.split(",")]
    evaluated = tuple(int(v) for v in args.eval_frames.split(":"))

    ref = Reference(args.threads)
    provider = ref.session.providers[0]
    load = os.getloadavg()
    cpu = platform.processor() or platform.machine()
    print(f"== 2D pose, Pose2Sim balancing trial, 4 cameras; provider {provider}; "
          f"{args.threads} intra-op threads; {os.cpu_count()} CPUs ({cpu}); "
          f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at start")
    print(f"reference: bundled model as exported, float32, batch 1, 432x368, "
          f"{ref.rate():.2f} runs/s now")
    shipped = _shipped()
    rows: list[Row] = []
    default_px: np.ndarray | None = None
    for precision in precisions:
        for size in sizes:
            batched_cams = None
            for batch in sorted(batches, reverse=True):
                est = PoseEstimator(precision=precision, input_size=size, max_batch=batch,
                                    threads=args.threads)
                if est.providers[0] != provider:
                    print(f"refusing to compare: {precision} {size} runs on {est.providers[0]}, "
                          f"the reference on {provider}", file=sys.stderr)
                    return 2
                _timed(est, 2)  # warm-up: first runs at each input size plan memory
                before = ref.rate()
                rate, cams = _timed(est, args.speed_frames)
                after = ref.rate()
                row = Row(size, precision, batch, rate, rate / (0.5 * (before + after)))
                if batched_cams is None:
                    _, full = _timed(est, evaluated[1])
                    row.median_px, row.median_cm, row.matched, px = _accuracy(
                        full, evaluated, shipped)  # type: ignore[arg-type]
                    batched_cams = cams
                    if (precision, size) == (DEFAULT_PRECISION, DEFAULT_INPUT_SIZE):
                        default_px = px
                else:
                    row.identical_to_batched = all(
                        np.array_equal(a.points, b.points, equal_nan=True)
                        and np.array_equal(a.confidence, b.confidence)
                        for a, b in zip(cams, batched_cams, strict=True))
                rows.append(row)
                print(_format(row, header=len(rows) == 1), flush=True)
    load = os.getloadavg()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the end; "
          f"process peak RSS {rss:.0f} MiB")
    print(f"* meets >= {ACCEPT_RATE:g} camera-frames/s, <= {ACCEPT_PX:g} px, <= {ACCEPT_CM:g} cm; "
          f"D: the library default ({DEFAULT_PRECISION}, {DEFAULT_INPUT_SIZE[0]}x"
          f"{DEFAULT_INPUT_SIZE[1]}, batch {DEFAULT_MAX_BATCH}); accuracy is batch-independent "
          "('same' = keypoints bit-identical to the batched run)")
    if default_px is not None:
        names = [BODY_25.joints[i] for i, _ in BODY_25.common_joints(BODY_25B)]
        per_joint = ", ".join(
            f"{n} {np.nanmedian(default_px[:, :, j]):.1f}"
            if np.isfinite(default_px[:, :, j]).any() else f"{n} -"  # no feet in COCO-18
            for j, n in enumerate(names))
        per_cam = ", ".join(f"cam0{c + 1} {np.nanmedian(default_px[c]):.1f}" for c in range(4))
        print(f"default, median px per camera: {per_cam}")
        print(f"default, median px per joint: {per_joint}")
    document = {"provider": provider, "threads": args.threads, "load_average": list(load),
                "rows": [row.__dict__ for row in rows]}
    if args.save:
        args.save.write_text(json.dumps(document, indent=1, default=list))
    if args.baseline:
        return _compare(document, json.loads(args.baseline.read_text()))
    return 0


def _format(row: Row, header: bool) -> str:
    line = ""
    if header:
        line = (f"{'size':>8s} {'precision':>9s} {'batch':>5s} {'cam-frames/s':>12s} "
                f"{'x reference':>11s} {'median px':>9s} {'median cm':>9s} {'matched':>7s}\n")
    default = ((row.precision, row.size, row.batch)
               == (DEFAULT_PRECISION, DEFAULT_INPUT_SIZE, DEFAULT_MAX_BATCH))
    same = "same" if row.identical_to_batched else "DIFFERS"
    px = f"{row.median_px:9.1f}" if row.median_px is not None else f"{same:>9s}"
    cm = f"{row.median_cm:9.2f}" if row.median_cm is not None else f"{'':9s}"
    matched = f"{row.matched:7.0%}" if row.matched is not None else f"{'':7s}"
    size = f"{row.size[0]}x{row.size[1]}"
    mark = ("*" if row.meets() else " ") + ("D" if default else " ")
    return line + (f"{size:>8s} {row.precision:>9s} {row.batch:5d} {row.rate:12.2f} "
                   f"{row.ratio:11.2f} "
            f"{px} {cm} {matched} {mark}")


def _compare(now: dict, before: dict) -> int:  # type: ignore[type-arg]
    if now["provider"] != before.get("provider"):
        print(f"refusing to compare: this run used {now['provider']}, the baseline "
              f"{before.get('provider')}", file=sys.stderr)
        return 2
    old = {(tuple(r["size"]), r["precision"], r["batch"]): r for r in before["rows"]}
    for r in now["rows"]:
        prev = old.get((tuple(r["size"]), r["precision"], r["batch"]))
        if prev:
            print(f"{r['size'][0]}x{r['size'][1]} {r['precision']} batch {r['batch']}: "
                  f"ratio {prev['ratio']:.2f} -> {r['ratio']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
