"""Benchmark: build + prune a motion graph from synthetic match points.

Clips of 300 frames at 30 fps; about 100 match points per clip, drawn near-uniformly over clip
pairs and frames (1,000 clips give ~100,000 match points). For each size it prints the build and
prune times, the throughput in match points per second as a ratio to the smallest size (the
reference run, measured in this same process), the peak traced memory, and the growth exponent
of time and memory with size (a log-log fit).

    python benchmarks/bench_graph.py [--sizes 100 300 1000] [--frames 300] [--per-clip 100]
        [--real | --no-real]

With the sample data cached, it also times the step after detection on the two real takes
(``--real``, the default when they are there): ``build_graph`` with the default cut check (the
clips read and every match point measured), node merging and label pruning, then the quality
measured at the cut — the seconds a user waits between ``fvvgraph detect`` and a graph — and
``fvvgraph build`` in a fresh process on a 120 fps take of 3,037 frames (the first 760 frames of
the sample take ``test.bvh``, resampled to 120 fps: ``--rate-fps``, ``--rate-frames``), segmented
and matched first (not timed), its wall time and peak resident memory (the child's, from the
kernel) beside the machine's load.
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np

from fvvgraph.graph.build import build_graph_arrays
from fvvgraph.graph.model import ClipInfo
from fvvgraph.graph.prune import prune_graph

LABELS = ("stand", "start", "walk", "stop", "turn")


def synthetic(n_clips: int, frames: int, per_clip: int, seed: int = 0) -> tuple:
    rng = np.random.default_rng(seed)
    clips = [ClipInfo(f"take{k // 10:03d}_{LABELS[k % 5]}_{k % 10:02d}", frames, 30.0,
                      (LABELS[k % 5],), joints=25) for k in range(n_clips)]
    m = n_clips * per_clip
    a = rng.integers(0, n_clips, m)
    b = rng.integers(0, n_clips, m)
    i = rng.integers(0, frames, m)
    j = rng.integers(0, frames, m)
    keep = ~((a == b) & (i == j))
    a, b, i, j = a[keep], b[keep], i[keep], j[keep]
    n = len(a)
    return (clips, a, i, b, j, rng.uniform(0.2, 1.5, n), rng.uniform(-np.pi, np.pi, n),
            rng.normal(0, 1, n), rng.normal(0, 1, n))


def run(args: tuple) -> tuple[float, float, object]:
    t0 = time.perf_counter()
    graph = build_graph_arrays(*args)
    t1 = time.perf_counter()
    pruned = prune_graph(graph)
    t2 = time.perf_counter()
    return t1 - t0, t2 - t1, pruned


def real_takes() -> None:
    """Detect once (not timed), then time build + prune and quality on the real takes."""
    import tempfile
    from pathlib import Path

    from fvvgraph.clip import save_clip
    from fvvgraph.detector.matching.engine import find_match_points_fast
    from fvvgraph.detector.matching.matchpoints import write_matches
    from fvvgraph.detector.matching.prepare import detection_clips
    from fvvgraph.detector.segment import segment_take
    from fvvgraph.graph import build_graph, graph_quality, load_clips
    from fvvgraph.io.mocap import read_bvh
    from fvvgraph.samples import mocap_takes

    clips = [c for p in mocap_takes() for c in segment_take(read_bvh(p))]
    with tempfile.TemporaryDirectory() as tmp:
        paths = {c.name: save_clip(c, Path(tmp) / f"{c.name}.npz") for c in clips}
        matches = write_matches(Path(tmp) / "matches.json",
                                find_match_points_fast(*detection_clips(clips, "default")),
                                paths)
        t0 = time.perf_counter()
        graph = build_graph(matches, prune="labels")
        t1 = time.perf_counter()
        report = graph_quality(graph, clips=load_clips(graph))
        t2 = time.perf_counter()
    cuts = report.cuts or {}
    print(f"real takes ({sum(c.n_frames for c in clips)} frames, {len(clips)} clips): build + "
          f"prune {t1 - t0:.2f} s (after detect), quality at the cut {t2 - t1:.2f} s; "
          f"{report.nodes} nodes, {report.transitions} transitions, jump median "
          f"{cuts.get('jump_mm', {}).get('median')} mm")


def rate_take(fps: float, frames_30: int) -> None:
    """Time ``fvvgraph build`` (default cut check) in a fresh process on a resampled take."""
    import os
    import resource
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    from fvvgraph.clip import resample_clip, save_clip
    from fvvgraph.detector.matching.engine import find_match_points_fast
    from fvvgraph.detector.matching.matchpoints import write_matches
    from fvvgraph.detector.matching.prepare import detection_clips
    from fvvgraph.detector.segment import segment_take
    from fvvgraph.io.mocap import read_bvh
    from fvvgraph.samples import mocap_takes

    take = resample_clip(read_bvh(mocap_takes()[0]).slice(0, frames_30, name="take"), fps)
    clips = segment_take(take)
    with tempfile.TemporaryDirectory() as tmp:
        paths = {c.name: save_clip(c, Path(tmp) / f"{c.name}.npz") for c in clips}
        matchset = find_match_points_fast(*detection_clips(clips, "default"))
        matches = write_matches(Path(tmp) / "matches.json", matchset, paths)
        t0 = time.perf_counter()
        child = subprocess.Popen([sys.executable, "-m", "fvvgraph", "build", str(matches),
                                  "--out", str(Path(tmp) / "graph.json")],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        out, err = child.communicate()
        wall = time.perf_counter() - t0
        # communicate() reaped the child: its peak memory is in the children's usage.
        usage = resource.getrusage(resource.RUSAGE_CHILDREN)
        peak, cpu = usage.ru_maxrss / 1024, usage.ru_utime + usage.ru_stime
        if child.returncode:
            raise RuntimeError(f"fvvgraph build failed: {err}")
    load = os.getloadavg()
    print(f"build at {fps:g} fps ({take.n_frames} frames, {len(clips)} clips, "
          f"{matchset.n_matches} match points): fvvgraph build {wall:.2f} s in a fresh "
          f"process ({cpu:.2f} s of CPU), peak RSS {peak:.0f} MB; {out.splitlines()[0]} "
          f"(load average {load[0]:.1f} on {os.cpu_count()} cores)")

def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 300, 1000])
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--per-clip", type=int, default=100)
    parser.add_argument("--real", action=argparse.BooleanOptionalAction, default=None,
                        help="also time the two real takes (default: when cached)")
    parser.add_argument("--rate-fps", type=float, default=120.0,
                        help="frame rate of the resampled take (default: %(default)s)")
    parser.add_argument("--rate-frames", type=int, default=760,
                        help="frames of test.bvh (30 fps) it is resampled from (default: "
                             "%(default)s, 3,037 frames at 120 fps)")
    opts = parser.parse_args()
    if opts.real is not False:
        try:
            rate_take(opts.rate_fps, opts.rate_frames)
        except Exception as exc:  # the sample data is optional here: say why it was skipped
            if opts.real:
                raise
            print(f"resampled take skipped: {exc}")
    if opts.real is not False:
        try:
            real_takes()
        except Exception as exc:  # the sample data is optional here: say why it was skipped
            if opts.real:
                raise
            print(f"real takes skipped: {exc}")
    rows = []
    print(f"{'clips':>6} {'matches':>8} {'nodes':>7} {'trans.':>8} {'build s':>8} "
          f"{'prune s':>8} {'total s':>8} {'rel. thru':>9} {'peak MB':>8}")
    for size in opts.sizes:
        data = synthetic(size, opts.frames, opts.per_clip)
        build_s, prune_s, pruned = run(data)  # timed without tracing (tracemalloc slows it)
        tracemalloc.start()
        run(data)
        peak = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
        matches = len(data[1])
        total = build_s + prune_s
        rows.append((size, matches, total, peak))
        thru = matches / total / (rows[0][1] / rows[0][2])
        g = pruned.prune_report  # type: ignore[attr-defined]
        print(f"{size:>6} {matches:>8} {g.nodes_before:>7} "
              f"{g.transitions_before:>8} {build_s:>8.2f} {prune_s:>8.2f} "
              f"{total:>8.2f} {thru:>9.2f} {peak:>8.1f}")
    if len(rows) > 1:
        x = np.log([r[1] for r in rows])
        t_exp = np.polyfit(x, np.log([r[2] for r in rows]), 1)[0]
        m_exp = np.polyfit(x, np.log([r[3] for r in rows]), 1)[0]
        print(f"growth with match points: time ~ M^{t_exp:.2f}, peak memory ~ M^{m_exp:.2f} "
              "(rel. thru: match points per second against the first size)")


if __name__ == "__main__":
    main()
