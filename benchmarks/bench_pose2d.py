"""Speed/accuracy of the 2D pose front end on the Pose2Sim balancing trial, in one run.

One table: input size x precision (float32 | int8) x batch (crops per model call), at the
library's threads, lanes and denormal flushing; then the default row again with one lane of
two-threaded calls and with IEEE denormals (accuracy measured again), each compared bit for bit
with the default's keypoints. Each row with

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
        [--batches 1,4] [--speed-frames 24] [--eval-frames 0:80] [--threads 1] [--lanes 2]
        [--save F] [--baseline F]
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
    DEFAULT_INPUT_SIZE,
    DEFAULT_LANES,
    DEFAULT_MAX_BATCH,
    DEFAULT_PRECISION,
    DEFAULT_THREADS,
)
from fvvgraph.detector.pose2d.session import open_session
from fvvgraph.samples import pose2sim_demo, pose2sim_videos
from fvvgraph.skeleton import BODY_25, BODY_25B

ACCEPT_RATE, ACCEPT_PX, ACCEPT_CM = 8.0, 15.0, 4.0


def _videos() -> list[str]:
    folder = pose2sim_videos()
    return [str(folder / f"cam0{c}.mp4") for c in range(1, 5)]


class Reference:
    """The bundled model as exported (float32, batch 1, 432x368) on a fixed input, with two
    intra-op threads and IEEE denormals: one fixed workload, whatever the settings measured."""

    def __init__(self) -> None:
        self.session = open_session(bundled_model(), threads=2, flush_denormals=False)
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
    threads: int
    lanes: int
    flush: bool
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


def _same(cams: list, others: list) -> bool:  # type: ignore[type-arg]
    return all(np.array_equal(a.points, b.points, equal_nan=True)
               and np.array_equal(a.confidence, b.confidence)
               for a, b in zip(cams, others, strict=True))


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
    parser.add_argument("--threads", type=int, default=DEFAULT_THREADS,
                        help="intra-op threads of each model call")
    parser.add_argument("--lanes", type=int, default=DEFAULT_LANES,
                        help="camera groups estimated at once")
    parser.add_argument("--save", type=Path, help="write the table as JSON")
    parser.add_argument("--baseline", type=Path, help="compare ratios with a saved run")
    args = parser.parse_args()
    sizes = [_size(s) for s in args.sizes.split(",")]
    precisions = args.precisions.split(",")
    batches = [int(b) for b in args.batches.split(",")]
    evaluated = tuple(int(v) for v in args.eval_frames.split(":"))

    ref = Reference()
    provider = ref.session.providers[0]
    load = os.getloadavg()
    cpu = platform.processor() or platform.machine()
    print(f"== 2D pose, Pose2Sim balancing trial, 4 cameras; provider {provider}; "
          f"{args.threads} intra-op thread(s) x {args.lanes} lane(s); {os.cpu_count()} CPUs "
          f"({cpu}); load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at start")
    print(f"reference: bundled model as exported, float32, batch 1, 432x368, 2 threads, IEEE "
          f"denormals, {ref.rate():.2f} runs/s now")
    shipped = _shipped()
    rows: list[Row] = []
    default_px: np.ndarray | None = None

    def measure(precision: str, size: tuple[int, int], batch: int, threads: int, lanes: int,
                flush: bool, accuracy: bool) -> tuple[Row, list]:  # type: ignore[type-arg]
        est = PoseEstimator(precision=precision, input_size=size, max_batch=batch,
                            threads=threads, lanes=lanes, flush_denormals=flush)
        if est.providers[0] != provider:
            raise SystemExit(f"refusing to compare: {precision} {size} runs on "
                             f"{est.providers[0]}, the reference on {provider}")
        _timed(est, 2)  # warm-up: first runs at each input size plan memory
        before = ref.rate()
        rate, cams = _timed(est, args.speed_frames)
        after = ref.rate()
        row = Row(size, precision, batch, threads, lanes, flush, rate,
                  rate / (0.5 * (before + after)))
        if accuracy:
            _, full = _timed(est, evaluated[1])
            row.median_px, row.median_cm, row.matched, px = _accuracy(
                full, evaluated, shipped)  # type: ignore[arg-type]
            row.px = px  # type: ignore[attr-defined]
        rows.append(row)
        print(_format(row, header=len(rows) == 1), flush=True)
        return row, cams

    default_cams: list | None = None  # type: ignore[type-arg]
    for precision in precisions:
        for size in sizes:
            batched_cams = None
            for batch in sorted(batches, reverse=True):
                row, cams = measure(precision, size, batch, args.threads, args.lanes, True,
                                    accuracy=batched_cams is None)
                if batched_cams is None:
                    batched_cams = cams
                    if (precision, size) == (DEFAULT_PRECISION, DEFAULT_INPUT_SIZE):
                        default_px = row.px  # type: ignore[attr-defined]
                if (precision, size, batch) == (DEFAULT_PRECISION, DEFAULT_INPUT_SIZE,
                                                DEFAULT_MAX_BATCH):
                    default_cams = cams
                if row.median_px is None:
                    row.identical_to_batched = _same(cams, batched_cams)
                    print(f"{'':>8s} batch {batch}: keypoints "
                          f"{'same' if row.identical_to_batched else 'DIFFER'}")
    if default_cams is not None:
        _, cams = measure(DEFAULT_PRECISION, DEFAULT_INPUT_SIZE, DEFAULT_MAX_BATCH, 2, 1, True,
                          accuracy=False)
        print(f"{'':>8s} 2 threads x 1 lane: keypoints "
              f"{'same' if _same(cams, default_cams) else 'DIFFER'}")
        _, cams = measure(DEFAULT_PRECISION, DEFAULT_INPUT_SIZE, DEFAULT_MAX_BATCH, args.threads,
                          args.lanes, False, accuracy=True)
        print(f"{'':>8s} IEEE denormals: keypoints "
              f"{'same' if _same(cams, default_cams) else 'DIFFER'}")
    load = os.getloadavg()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the end; "
          f"process peak RSS {rss:.0f} MiB")
    print(f"* meets >= {ACCEPT_RATE:g} camera-frames/s, <= {ACCEPT_PX:g} px, <= {ACCEPT_CM:g} cm; "
          f"D: the library default ({DEFAULT_PRECISION}, {DEFAULT_INPUT_SIZE[0]}x"
          f"{DEFAULT_INPUT_SIZE[1]}, batch {DEFAULT_MAX_BATCH}, {DEFAULT_THREADS} thread(s) x "
          f"{DEFAULT_LANES} lanes, denormals flushed); whether batch, threads, lanes and "
          "flushing change the keypoints is checked above")
    if default_px is not None:
        names = [BODY_25.joints[i] for i, _ in BODY_25.common_joints(BODY_25B)]
        per_joint = ", ".join(
            f"{n} {np.nanmedian(default_px[:, :, j]):.1f}"
            if np.isfinite(default_px[:, :, j]).any() else f"{n} -"  # no feet in COCO-18
            for j, n in enumerate(names))
        per_cam = ", ".join(f"cam0{c + 1} {np.nanmedian(default_px[c]):.1f}" for c in range(4))
        print(f"default, median px per camera: {per_cam}")
        print(f"default, median px per joint: {per_joint}")
    document = {"provider": provider, "load_average": list(load),
                "rows": [{k: v for k, v in row.__dict__.items() if k != "px"} for row in rows]}
    if args.save:
        args.save.write_text(json.dumps(document, indent=1, default=list))
    if args.baseline:
        return _compare(document, json.loads(args.baseline.read_text()))
    return 0


def _format(row: Row, header: bool) -> str:
    line = ""
    if header:
        line = (f"{'size':>8s} {'precision':>9s} {'batch':>5s} {'threads':>7s} {'lanes':>5s} "
                f"{'denormals':>9s} {'cam-frames/s':>12s} {'x reference':>11s} "
                f"{'median px':>9s} {'median cm':>9s} {'matched':>7s}\n")
    default = ((row.precision, row.size, row.batch, row.threads, row.lanes, row.flush)
               == (DEFAULT_PRECISION, DEFAULT_INPUT_SIZE, DEFAULT_MAX_BATCH, DEFAULT_THREADS,
                   DEFAULT_LANES, True))
    px = f"{row.median_px:9.1f}" if row.median_px is not None else f"{'':9s}"
    cm = f"{row.median_cm:9.2f}" if row.median_cm is not None else f"{'':9s}"
    matched = f"{row.matched:7.0%}" if row.matched is not None else f"{'':7s}"
    size = f"{row.size[0]}x{row.size[1]}"
    mark = ("*" if row.meets() else " ") + ("D" if default else " ")
    denormals = "flushed" if row.flush else "IEEE"
    return line + (f"{size:>8s} {row.precision:>9s} {row.batch:5d} {row.threads:7d} "
                   f"{row.lanes:5d} {denormals:>9s} {row.rate:12.2f} {row.ratio:11.2f} "
                   f"{px} {cm} {matched} {mark}")


def _compare(now: dict, before: dict) -> int:  # type: ignore[type-arg]
    if now["provider"] != before.get("provider"):
        print(f"refusing to compare: this run used {now['provider']}, the baseline "
              f"{before.get('provider')}", file=sys.stderr)
        return 2
    def key(r: dict) -> tuple:  # type: ignore[type-arg]
        # runs saved before threads, lanes and flushing were rows were 2 threads x 1 lane, IEEE
        return (tuple(r["size"]), r["precision"], r["batch"], r.get("threads", 2),
                r.get("lanes", 1), r.get("flush", False))

    old = {key(r): r for r in before["rows"]}
    for r in now["rows"]:
        prev = old.get(key(r))
        if prev:
            print(f"{r['size'][0]}x{r['size'][1]} {r['precision']} batch {r['batch']} "
                  f"{r['threads']}x{r['lanes']} {'flushed' if r['flush'] else 'IEEE'}: "
                  f"ratio {prev['ratio']:.2f} -> {r['ratio']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
