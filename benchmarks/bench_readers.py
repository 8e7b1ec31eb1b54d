"""Throughput of the readers on the real samples, against plain parsing in the same process.

Run: ``python benchmarks/bench_readers.py [--repeat N]``

* BVH: :func:`read_bvh` (parse + forward kinematics + units) on ``test.bvh`` (7184 frames x 22
  joints), against ``np.loadtxt`` of the same MOTION block (number parsing only, no FK).
* OpenPose: :func:`read_openpose_views` on the Pose2Sim trial (4 cameras x 100 files, with
  tracking and the calibrated performer choice), against ``json.load`` of the same files.

Prints frames (or files) per second, the ratio reader / reference (>1: the reader is faster),
and the peak traced memory of one reader call.
"""

from __future__ import annotations

import argparse
import json
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path

import numpy as np

from fvvgraph.io.calibration import read_calibration
from fvvgraph.io.keypoints import read_openpose_views
from fvvgraph.io.mocap import read_bvh
from fvvgraph.samples import mocap_takes, pose2sim_demo


def best_of(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def peak_mib(fn: Callable[[], object]) -> float:
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 2**20


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()

    bvh = mocap_takes()[0]
    lines = bvh.read_text().splitlines()
    motion = lines.index("MOTION") + 3
    frames = len(lines) - motion
    read_bvh(bvh)  # warm up imports
    t_reader = best_of(lambda: read_bvh(bvh), args.repeat)
    t_ref = best_of(lambda: np.loadtxt(bvh, skiprows=motion), args.repeat)
    print(f"read_bvh      {frames / t_reader:12.0f} frames/s   np.loadtxt (parse only) "
          f"{frames / t_ref:10.0f} frames/s   ratio {t_ref / t_reader:5.2f}   "
          f"peak {peak_mib(lambda: read_bvh(bvh)):6.1f} MiB   ({bvh.name}, {frames} frames)")

    demo = pose2sim_demo()
    cams = read_calibration(demo / "calibration" / "Calib_qualisys.toml")
    folders = {f"cam{c}": demo / "pose" / f"cam{c}_json" for c in range(1, 5)}
    files = [p for f in folders.values() for p in sorted(Path(f).glob("*.json"))]

    def reader() -> object:
        return read_openpose_views(folders, "BODY_25B", cameras=cams)

    def reference() -> object:
        return [json.loads(p.read_text()) for p in files]

    reader()
    t_reader = best_of(reader, args.repeat)
    t_ref = best_of(reference, args.repeat)
    print(f"openpose      {len(files) / t_reader:12.0f} files/s    json.load (parse only)  "
          f"{len(files) / t_ref:10.0f} files/s    ratio {t_ref / t_reader:5.2f}   "
          f"peak {peak_mib(reader):6.1f} MiB   (Pose2Sim trial, {len(files)} files)")


if __name__ == "__main__":
    main()
