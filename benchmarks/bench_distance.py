"""Throughput of ``frame_distances`` on the real mocap takes, against a one-pair-at-a-time loop.

Run: ``python benchmarks/bench_distance.py [--frames N] [--reference-pairs P]``

Prints frame pairs per second for the tiled engine (two takes against each other, and one take
against itself, which computes half the tiles) and for a plain per-pair reference (the same
closed-form yaw, one pair per Python iteration) measured on a small subset in the same process,
their ratio, the largest difference between the two on that subset, and peak memory.
"""

from __future__ import annotations

import argparse
import resource
import time
import tracemalloc
from collections.abc import Callable
from typing import TypeVar

import numpy as np

from fvvgraph.detector.matching.distance import frame_distances
from fvvgraph.io.mocap import read_bvh
from fvvgraph.samples import mocap_takes

T = TypeVar("T")


def reference_pair(p: np.ndarray, q: np.ndarray) -> float:
    """One pair, the plain way: centre, closed-form yaw, rotate, sum the joint distances."""
    valid = ~(np.isnan(p).any(axis=1) | np.isnan(q).any(axis=1))
    a, b = p[valid], q[valid]
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    u, v = a - ca, b - cb
    yaw = np.arctan2(np.sum(u[:, 0] * v[:, 2] - u[:, 2] * v[:, 0]),
                     np.sum(u[:, 0] * v[:, 0] + u[:, 2] * v[:, 2]))
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return float(np.linalg.norm(u - v @ rot.T, axis=1).sum() * p.shape[0] / valid.sum())


def _timed(fn: Callable[[], T]) -> tuple[T, float]:
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=None,
                        help="use only the first N frames of each take (default: all)")
    parser.add_argument("--reference-pairs", type=int, default=40,
                        help="side of the square subset the reference loop scores (default 40)")
    args = parser.parse_args()

    takes = [read_bvh(path) for path in mocap_takes()]
    a, b = (t.positions[: args.frames] for t in takes)
    print(f"takes: {takes[0].name} {a.shape}, {takes[1].name} {b.shape} (frames, joints, xyz)")

    frame_distances(a[:200], b[:200])  # warm-up
    tracemalloc.start()
    cross, t_cross = _timed(lambda: frame_distances(a, b))
    _, peak_cross = tracemalloc.get_traced_memory()
    tracemalloc.reset_peak()
    held, _ = tracemalloc.get_traced_memory()  # `cross` is still alive: not the next call's
    _, t_self = _timed(lambda: frame_distances(a, a))
    _, peak_self = tracemalloc.get_traced_memory()
    peak_self -= held
    tracemalloc.stop()

    n = args.reference_pairs
    rows = np.linspace(0, len(a) - 1, n).astype(int)
    cols = np.linspace(0, len(b) - 1, n).astype(int)
    ref, t_ref = _timed(lambda: np.array([[reference_pair(a[i], b[j]) for j in cols]
                                          for i in rows]))
    diff = float(np.max(np.abs(ref - cross[np.ix_(rows, cols)])))

    pairs_cross, pairs_self, pairs_ref = a.shape[0] * b.shape[0], a.shape[0] ** 2, n * n
    rate_cross, rate_self, rate_ref = pairs_cross / t_cross, pairs_self / t_self, pairs_ref / t_ref
    mib = 2**20
    print(f"frame_distances(a, b): {pairs_cross:,} pairs in {t_cross:.2f} s = "
          f"{rate_cross:,.0f} pairs/s; peak traced memory {peak_cross / mib:.0f} MiB "
          f"(output {cross.nbytes / mib:.0f} MiB)")
    print(f"frame_distances(a, a): {pairs_self:,} pairs in {t_self:.2f} s = "
          f"{rate_self:,.0f} pairs/s (symmetric: half the tiles); peak traced memory "
          f"{peak_self / mib:.0f} MiB (output {a.shape[0] ** 2 * 8 / mib:.0f} MiB)")
    print(f"reference, one pair at a time: {pairs_ref:,} pairs in {t_ref:.2f} s = "
          f"{rate_ref:,.0f} pairs/s")
    print(f"speed-up: {rate_cross / rate_ref:,.0f}x (a vs b), "
          f"{rate_self / rate_ref:,.0f}x (a vs a)")
    print(f"largest difference to the reference on its subset: {diff:.2e} m")
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak resident memory of the process: {rss:.0f} MiB")


if __name__ == "__main__":
    main()
