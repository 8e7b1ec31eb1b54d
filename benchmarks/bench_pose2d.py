"""Throughput (and, with --accuracy, accuracy) of the 2D pose front end on the Pose2Sim videos.

Throughput: camera-frames per second of the whole pipeline (decode, crop, model, decode, track)
per bundled model on this CPU, as a ratio against a reference run in the same process (the bare
model on a fixed input, one sample per call), and what that means for a 50-camera take at 30 fps.
Peak memory from tracemalloc (Python allocations) and getrusage (process RSS).

Accuracy (--accuracy): over the whole balancing trial (4 cameras x 100 frames), median pixel
distance to the shipped OpenPose BODY_25B keypoints of the performer per shared joint and model,
and the median 3D distance between triangulating our keypoints and triangulating the shipped
JSON (paper triangulation, same calibration).

    python benchmarks/bench_pose2d.py [--frames 20] [--threads 2] [--accuracy]
"""

from __future__ import annotations

import argparse
import resource
import time
import tracemalloc

import numpy as np

from fvvgraph.detector.pose2d import BUNDLED_MODELS, PoseEstimator, estimate_keypoints
from fvvgraph.samples import pose2sim_demo, pose2sim_videos
from fvvgraph.skeleton import BODY_25, BODY_25B

CAMERAS_IN_RIG = 50
RIG_FPS = 30.0


def _videos() -> list[str]:
    folder = pose2sim_videos()
    return [str(folder / f"cam0{c}.mp4") for c in range(1, 5)]


def _bare_rate(est: PoseEstimator, repeats: int) -> float:
    """Bare model runs per second on a fixed input (the in-process reference)."""
    w, h = est.adapter.input_size
    image = np.random.default_rng(0).integers(0, 256, (h, w, 3), dtype=np.uint8)
    from fvvgraph.detector.pose2d.crops import Crop

    sample = est.adapter.prepare(image, Crop(((w - 1) / 2, (h - 1) / 2), w, h))[None]
    est.adapter.session.run(sample)
    start = time.perf_counter()
    for _ in range(repeats):
        est.adapter.session.run(sample)
    return repeats / (time.perf_counter() - start)


def throughput(frames: int, threads: int) -> None:
    videos = _videos()
    print(f"== throughput: {len(videos)} cameras x {frames} frames, {threads} intra-op threads")
    for name in BUNDLED_MODELS:
        est = PoseEstimator(name, threads=threads)
        bare = _bare_rate(est, 20)
        start = time.perf_counter()
        cams = estimate_keypoints(videos, estimator=est, max_frames=frames)
        elapsed = time.perf_counter() - start
        # Memory in a separate short run: tracemalloc slows numpy-heavy code down.
        tracemalloc.start()
        estimate_keypoints(videos, estimator=est, max_frames=3)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        n = sum(c.n_frames for c in cams)
        rate = n / elapsed
        # A 50-camera take at 30 fps: footage seconds processed per minute of compute.
        per_minute = 60.0 * rate / (CAMERAS_IN_RIG * RIG_FPS)
        print(f"{name:24s} {rate:6.2f} camera-frames/s  bare model {bare:6.2f}/s  "
              f"ratio {rate / bare:4.2f}  | 50 cameras @30 fps: {per_minute:5.2f} s of footage "
              f"per minute  | tracemalloc peak {peak / 2**20:6.1f} MiB  "
              f"(providers {','.join(est.providers)})")
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"process peak RSS {rss:.0f} MiB")


def _reference_views() -> tuple[object, np.ndarray, np.ndarray]:
    from fvvgraph.detector.calibration import read_calibration
    from fvvgraph.detector.keypoints import read_openpose_views

    demo = pose2sim_demo()
    cameras = read_calibration(demo / "calibration" / "Calib_qualisys.toml")
    folders = {f"cam0{c}": demo / "pose" / f"cam{c}_json" for c in range(1, 5)}
    views = read_openpose_views(folders, "BODY_25B", cameras=cameras)
    return cameras, views.points, views.confidence


def accuracy(threads: int, cutoff: float) -> None:
    from fvvgraph.detector.triangulate import triangulate_points

    cameras, ref_pts, ref_conf = _reference_views()
    common = BODY_25.common_joints(BODY_25B)
    ours_idx = [i for i, _ in common]
    ref_idx = [k for _, k in common]
    names = [BODY_25.joints[i] for i in ours_idx]
    order = cameras.ordered([f"cam0{c}" for c in range(1, 5)])  # type: ignore[attr-defined]
    ref3d = triangulate_points(ref_pts[:, :, ref_idx], ref_conf[:, :, ref_idx], order,
                               cutoff=0.5).positions
    table: dict[str, np.ndarray] = {}
    tri: dict[str, np.ndarray] = {}
    print(f"== accuracy over the whole trial ({ref_pts.shape[1]} frames x 4 cameras)")
    for name in BUNDLED_MODELS:
        cams = estimate_keypoints(_videos(), model=name, threads=threads)
        F = min(c.n_frames for c in cams)
        ours = np.stack([c.points[:F] for c in cams])[:, :, ours_idx]
        conf = np.stack([c.confidence[:F] for c in cams])[:, :, ours_idx]
        ref = ref_pts[:, :F, ref_idx]
        dist = np.linalg.norm(ours - ref, axis=-1)  # (C, F, J'); NaN where either is missing
        table[name] = dist
        ours3d = triangulate_points(ours, conf, order, cutoff=cutoff).positions
        tri[name] = np.linalg.norm(ours3d - ref3d[:F], axis=-1)
        found = np.isfinite(dist).sum() / np.isfinite(ref).all(axis=-1).sum()
        print(f"{name}: {found:.0%} of the shipped keypoints matched by one of ours")
    print("median pixel distance to the shipped BODY_25B keypoints (all cameras and frames), "
          "and median 3D distance between the triangulations (cm)")
    header = "".join(f"{n[:22]:>24s}" for n in table)
    print(f"{'joint':12s}{header}")
    for j, joint in enumerate(names):
        cells = ""
        for name in table:
            d, t = table[name][:, :, j], tri[name][:, j]
            px = f"{np.nanmedian(d):6.1f} px" if np.isfinite(d).any() else "     - px"
            cm = f"{100 * np.nanmedian(t):6.1f} cm" if np.isfinite(t).any() else "     - cm"
            cells += f"{px + cm:>24s}"
        print(f"{joint:12s}{cells}")
    cells = "".join(
        f"{f'{np.nanmedian(table[n]):6.1f} px{100 * np.nanmedian(tri[n]):6.1f} cm':>24s}"
        for n in table
    )
    print(f"{'all':12s}{cells}")
    for name in table:
        per_cam = ", ".join(f"cam0{c + 1} {np.nanmedian(table[name][c]):.1f}" for c in range(4))
        print(f"{name}: median px per camera: {per_cam}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=20, help="frames per camera (throughput)")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--accuracy", action="store_true", help="also run the accuracy table")
    parser.add_argument("--cutoff", type=float, default=0.3,
                        help="confidence cutoff when triangulating our keypoints")
    args = parser.parse_args()
    throughput(args.frames, args.threads)
    if args.accuracy:
        accuracy(args.threads, args.cutoff)


if __name__ == "__main__":
    main()
