"""Triangulation throughput: 50 cameras x 25 joints, robust (20% outliers, 5% swaps) and paper.

Prints frames per second of each method (wall clock, and per CPU-second summed over threads, which
a busy machine disturbs less), each as a ratio against a reference run in the same process (a
plain numpy batched 3x3 solve over the same number of points: the floor any triangulation pays),
peak traced memory, and the median joint error against the synthetic truth.
Then the median error of both methods against the outlier rate, as a table.

Run: ``python benchmarks/bench_triangulate.py [--frames N]`` (about a minute).
"""

from __future__ import annotations

import argparse
import sys
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # for tests/detector/_rigs.py

from fvvgraph.detector.robust import triangulate_robust
from fvvgraph.detector.triangulate import triangulate_points
from fvvgraph.skeleton import BODY_25
from tests.detector._rigs import observe, performer, ring_rig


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    cams = ring_rig(50, rng=1)
    truth = performer(args.frames, rng=1)
    det = observe(cams, truth, noise_px=2.0, outlier_rate=0.2, swap_rate=0.05, rng=1)
    F = args.frames

    rng = np.random.default_rng(0)
    A = rng.normal(size=(F * 25, 3, 3))
    A = A @ A.transpose(0, 2, 1) + np.eye(3)
    b = rng.normal(size=(F * 25, 3, 1))
    t_ref, _, _ = _best_of(lambda: np.linalg.solve(A, b), args.repeats)

    def robust() -> object:
        return triangulate_robust(det.points, det.confidence, cams, layout=BODY_25)

    def paper() -> object:
        return triangulate_points(det.points, det.confidence, cams)

    print(f"50 cameras x 25 joints x {F} frames, 2 px noise, 20% outliers, 5% left/right swaps")
    print(f"reference (batched 3x3 solve of {F * 25} points): {F / t_ref:,.0f} frames/s")
    for name, fn in (("robust", robust), ("paper", paper)):
        seconds, cpu, result = _best_of(fn, args.repeats)
        err = np.linalg.norm(result.positions - truth, axis=-1)  # type: ignore[attr-defined]
        print(f"{name:>6}: {F / seconds:8,.0f} frames/s  ({t_ref / seconds:.3f} x reference)  "
              f"{F / cpu:8,.0f} frames per CPU-second  peak {_peak_mib(fn):6.1f} MiB  "
              f"median error {1e3 * np.nanmedian(err):7.2f} mm")

    print("\nmedian joint error (mm) against the outlier rate, 50 cameras, 5% swaps, 300 frames")
    print(" outliers   robust    paper")
    short = truth[:300]
    for rate in (0.0, 0.1, 0.2, 0.3, 0.4):
        d = observe(cams, short, noise_px=2.0, outlier_rate=rate, swap_rate=0.05, rng=2)
        r = triangulate_robust(d.points, d.confidence, cams, layout=BODY_25)
        p = triangulate_points(d.points, d.confidence, cams)
        er = np.nanmedian(np.linalg.norm(r.positions - short, axis=-1))
        ep = np.nanmedian(np.linalg.norm(p.positions - short, axis=-1))
        print(f"   {100 * rate:4.0f}%  {1e3 * er:7.2f}  {1e3 * ep:7.1f}")


if __name__ == "__main__":
    main()
