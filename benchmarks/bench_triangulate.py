"""Triangulation throughput: 50 cameras x 25 joints, robust (20% outliers, 5% swaps) and paper.

Prints frames per second of each method (wall clock, and per CPU-second summed over threads, which
a busy machine disturbs less; the load average is printed beside), each as a ratio against a
reference run in the same process: a plain DLT as aniposelib's ``triangulate_simple`` does it
(homogeneous least squares over every camera, the SVD of a (2C, 4) matrix per point), batched in
numpy over all points. Then peak traced memory, the median joint error against the synthetic
truth, and two tables: median error against the outlier rate, and against the 2D noise (where the
robust method's gate adapts).

Run: ``python benchmarks/bench_triangulate.py [--frames N] [--workers W]`` (a minute or two).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # for tests/detector/_rigs.py

from fvvgraph.cameras import Camera
from fvvgraph.detector.triangulation.robust.solve import triangulate_robust
from fvvgraph.detector.triangulation.triangulate import triangulate_points
from fvvgraph.skeleton import BODY_25
from tests.detector.triangulation._rigs import observe, performer, ring_rig


def plain_dlt(points: np.ndarray, cameras: list[Camera]) -> np.ndarray:
    """Reference: unweighted homogeneous DLT over all cameras, ``(C, F, J, 2)`` -> ``(F, J, 3)``.

    As aniposelib's ``triangulate_simple``, but batched over points and without the full ``U``
    (``full_matrices=False``: the same right singular vectors at a fraction of the memory).
    """
    P = np.stack([cam.projection for cam in cameras])  # (C, 3, 4)
    seen = np.isfinite(points).all(axis=-1)
    pts = np.nan_to_num(points)
    rows_x = pts[..., 0, None] * P[:, None, None, 2] - P[:, None, None, 0]
    rows_y = pts[..., 1, None] * P[:, None, None, 2] - P[:, None, None, 1]
    A = np.concatenate([rows_x * seen[..., None], rows_y * seen[..., None]])  # (2C, F, J, 4)
    X = np.linalg.svd(A.transpose(1, 2, 0, 3), full_matrices=False)[2][..., -1, :]
    return X[..., :3] / X[..., 3:]


def _best_of(fn: Callable[[], object], repeats: int) -> tuple[float, float, object]:
    """Best wall-clock and best CPU seconds (all threads) over ``repeats`` runs, and a result."""
    best, best_cpu, result = float("inf"), float("inf"), None
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        result = fn()
        best = min(best, time.perf_counter() - start)
        best_cpu = min(best_cpu, time.process_time() - start_cpu)
    return best, best_cpu, result


def _peak_mib(fn: Callable[[], object]) -> float:
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 2**20


def _median_mm(positions: np.ndarray, truth: np.ndarray) -> float:
    return 1e3 * float(np.nanmedian(np.linalg.norm(positions - truth, axis=-1)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workers", type=int, default=None, help="threads (default: up to 2)")
    args = parser.parse_args()
    cams = ring_rig(50, rng=1)
    truth = performer(args.frames, rng=1)
    det = observe(cams, truth, noise_px=2.0, outlier_rate=0.2, swap_rate=0.05, rng=1)
    F, W = args.frames, args.workers

    print(f"50 cameras x 25 joints x {F} frames, 2 px noise, 20% outliers, 5% left/right swaps; "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start")
    t_ref, cpu_ref, ref = _best_of(lambda: plain_dlt(det.points, cams), args.repeats)
    print(f"reference (plain DLT, batched SVD): {F / t_ref:8,.0f} frames/s  "
          f"{F / cpu_ref:8,.0f} frames per CPU-second  peak "
          f"{_peak_mib(lambda: plain_dlt(det.points, cams)):6.1f} MiB  median error "
          f"{_median_mm(ref, truth):7.2f} mm")  # type: ignore[arg-type]

    def robust() -> object:
        return triangulate_robust(det.points, det.confidence, cams, layout=BODY_25, workers=W)

    def paper() -> object:
        return triangulate_points(det.points, det.confidence, cams, workers=W)

    for name, fn in (("robust", robust), ("paper", paper)):
        seconds, cpu, result = _best_of(fn, args.repeats)
        print(f"{name:>6}: {F / seconds:8,.0f} frames/s ({t_ref / seconds:5.1f} x DLT)  "
              f"{F / cpu:8,.0f} frames per CPU-second ({cpu_ref / cpu:5.1f} x DLT)  "
              f"peak {_peak_mib(fn):6.1f} MiB  median error "
              f"{_median_mm(result.positions, truth):7.2f} mm")  # type: ignore[attr-defined]
    print(f"load average {os.getloadavg()[0]:.2f} at the end")

    print("\nmedian joint error (mm) against the outlier rate, 50 cameras, 2 px noise, 5% swaps, "
          "300 frames")
    print(" outliers   robust    paper")
    short = truth[:300]
    for rate in (0.0, 0.1, 0.2, 0.3, 0.4):
        d = observe(cams, short, noise_px=2.0, outlier_rate=rate, swap_rate=0.05, rng=2)
        r = triangulate_robust(d.points, d.confidence, cams, layout=BODY_25, workers=W)
        p = triangulate_points(d.points, d.confidence, cams, workers=W)
        print(f"   {100 * rate:4.0f}%  {_median_mm(r.positions, short):7.2f}  "
              f"{_median_mm(p.positions, short):7.1f}")

    print("\nmedian joint error (mm) against the 2D noise, 50 cameras at 2048 px, 300 frames;")
    print("'clean': Gaussian noise only, '2%': plus 2% outliers and 1% swaps; gate: robust's")
    print(" noise px   clean: robust  paper     2%: robust  paper    gate px")
    for noise in (2.0, 8.0, 15.7, 31.4, 62.8):
        row = []
        for rate, swaps in ((0.0, 0.0), (0.02, 0.01)):
            d = observe(cams, short, noise_px=noise, outlier_rate=rate, swap_rate=swaps, rng=3)
            r = triangulate_robust(d.points, d.confidence, cams, layout=BODY_25, workers=W)
            p = triangulate_points(d.points, d.confidence, cams, workers=W)
            row.append(f"{_median_mm(r.positions, short):7.2f} "
                       f"{_median_mm(p.positions, short):6.2f}")
        print(f"   {noise:6.1f}   {row[0]}       {row[1]}    {np.median(r.gate_px):7.1f}")


if __name__ == "__main__":
    main()
