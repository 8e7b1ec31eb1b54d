"""The match-point engine on the real takes and on a one-hour library built from them.

Run: ``python benchmarks/bench_engine.py [--hour-frames 108000] [--reference-frames 1500]
[--direct] [--threshold SPEC]``

Prints, in one run:

1. the references: the direct path (``frame_distances`` + ``temporal_filter``, plain tiled
   numpy) on the first ``--reference-frames`` frames of each take (a vs b), and the same score
   one frame pair per Python iteration (fairmotion-scale work: its motion graph scores pairs
   one by one), pairs/s;
2. the engine on the two real takes (all pairs, each take with itself too, default and paper
   presets; like the references, best of three runs): time, effective frame pairs/s (the pairs
   the direct path computes, divided by the engine's time), the ratio to the reference, peak
   resident memory; ``--direct`` also runs the direct path on them and checks the match points
   are identical;
3. a library of ``--hour-frames`` frames (108,000 = one hour at 30 fps) made of copies of the
   two takes turned about the vertical and moved on the floor — the score is invariant to
   both, so this is the same motion in volume — built with the on-set library at the default
   preset's absolute threshold (40 mm per joint; ``--threshold`` to change it); and the same at
   1/8 and 1/4 of the size, to show how time and peak memory grow;
4. the incremental cost of adding one 10 s take to the hour library (on set: the library
   object holds the takes it stored), and of one more after opening the library afresh;
5. what a user meets: ``fvvgraph detect`` as a fresh process (wall clock, imports and writing
   matches.json included; ``--python`` runs it in another environment, a fresh install's) on
   the two takes — the first run of the benchmark, the next runs (median of five, each also set
   against the reference run again right after it, best of two, since this machine's speed
   drifts over the minutes between section 1 and here), and once on numpy's kernels
   (``FVVGRAPH_KERNELS=numpy``, whose matches.json must be the same bytes) — on one short
   455-frame clip beside ``--exact-dense`` (alternated, medians of five), and adding a 10 s take
   to the hour library with ``--library`` (one process per take, as on set; median of five
   takes). Each line ends with the machine's 1-minute load average: other work slows every
   figure alike.

The two-takes figure is set against fairmotion's motion graph, 241 s for the same 11,129
frames, as measured by the issue's author on this machine (fairmotion is not installed here).

Times are wall-clock with nothing traced (``tracemalloc`` slows Python-level allocation by
half or more, so it is not used). Memory is the process's resident set, sampled every 5 ms by
a thread while a case runs: its peak, and that peak's rise above the resident set when the case
began (after handing earlier cases' freed memory back with ``malloc_trim``; the process still
holds the takes and, for the library's additions, the library).
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import gc
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import numpy as np

from fvvgraph._compiled import kernels_name
from fvvgraph.clip import Clip, save_clip
from fvvgraph.detector.matching.distance import frame_distances, per_joint_mm
from fvvgraph.detector.matching.engine.library import MatchLibrary
from fvvgraph.detector.matching.engine.search import run_engine
from fvvgraph.detector.matching.matchpoints import Threshold, find_match_points, n_frame_pairs
from fvvgraph.detector.matching.temporal import temporal_filter
from fvvgraph.detector.presets import get_preset
from fvvgraph.io.mocap import read_bvh
from fvvgraph.samples import mocap_takes

T = TypeVar("T")
MIB = 2**20
FAIRMOTION_S = 241.0
# The references and the two-takes runs are repeated and the best time kept for each, alike:
# this machine's two cores vary by 15% or more from run to run.
REPEATS = 3
# Fresh processes per short command (section 5), alternated and reported as medians.
SHORT_REPEATS = 5


_PAGE = os.sysconf("SC_PAGE_SIZE")


def _rss_now() -> float:
    """Resident set of this process now (MiB)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * _PAGE / MIB


def _release_freed_memory() -> None:
    """Hand memory freed by earlier cases back to the system (glibc keeps it otherwise), so
    that each case's resident set starts from what is really held."""
    gc.collect()
    # Not glibc: nothing is handed back, and the rise is then a lower bound.
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6").malloc_trim(0)


def _measured(fn: Callable[[], T]) -> tuple[T, float, float, float]:
    """Result, seconds, peak resident MiB while ``fn`` ran, and that peak's rise above the
    resident set at its start (sampled every 5 ms by a thread)."""
    _release_freed_memory()
    start_rss = _rss_now()
    peak = [start_rss]
    done = threading.Event()

    def sample() -> None:
        while not done.wait(0.005):
            peak[0] = max(peak[0], _rss_now())

    watcher = threading.Thread(target=sample, daemon=True)
    watcher.start()
    start = time.perf_counter()
    try:
        out = fn()
    finally:
        seconds = time.perf_counter() - start
        done.set()
        watcher.join()
    peak[0] = max(peak[0], _rss_now())
    return out, seconds, peak[0], peak[0] - start_rss


def _rss() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def reference_pair(p: np.ndarray, q: np.ndarray) -> float:
    """One pair, the plain way: centre, closed-form yaw, rotate, sum the joint distances."""
    u, v = p - p.mean(axis=0), q - q.mean(axis=0)
    yaw = np.arctan2(np.sum(u[:, 0] * v[:, 2] - u[:, 2] * v[:, 0]),
                     np.sum(u[:, 0] * v[:, 0] + u[:, 2] * v[:, 2]))
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return float(np.linalg.norm(u - v @ rot.T, axis=1).sum())


def _turned(clip: Clip, k: int, frames: int | None = None) -> Clip:
    """Copy ``k`` of a clip: turned by a yaw, moved on the floor, optionally shortened."""
    yaw = 0.7 * k + 0.3
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    pos = clip.positions[:frames] @ rot.T + [1.5 * k, 0.0, -0.8 * k]
    return clip.with_(positions=pos, confidence=clip.confidence[:frames],
                      name=f"{clip.name}_copy{k:02d}", extras={})


def _library_clips(takes: list[Clip], total: int) -> list[Clip]:
    clips, have, k = [], 0, 0
    while have < total:
        for take in takes:
            if have < total:
                n = min(take.n_frames, total - have)
                clips.append(_turned(take, k, n))
                have += n
        k += 1
    return clips


def _build(folder: Path, clips: list[Clip],
           threshold: str) -> tuple[MatchLibrary, float, float, float]:
    if folder.exists():
        shutil.rmtree(folder)
    lib = MatchLibrary.create(folder, "default", threshold=threshold)
    _, seconds, peak, rise = _measured(lambda: lib.add(clips))
    return lib, seconds, peak, rise


def _command(words: list[str], env: dict[str, str], python: str) -> tuple[float, str]:
    """Wall seconds of ``fvvgraph WORDS`` in a fresh process of ``python``, and what it
    logged."""
    start = time.perf_counter()
    done = subprocess.run([python, "-m", "fvvgraph", "-v", *words], env=env,
                          capture_output=True, text=True, check=True)
    return time.perf_counter() - start, done.stderr


def _kernels_line(log: str) -> str:
    """What the command logged about its kernels (the C extension or numpy's)."""
    said = [line.split(": ", 1)[1] for line in log.splitlines() if "kernels: " in line]
    return said[0] if said else "no kernels logged"


def _load() -> str:
    return f"load {os.getloadavg()[0]:.1f}"


def _user_commands(tmp: Path, takes: list[Clip], library: Path, pairs: int,
                   ref_rate: float, reference: Callable[[], float], python: str) -> None:
    paths = [str(p) for p in mocap_takes()]
    env = {k: v for k, v in os.environ.items() if k != "FVVGRAPH_KERNELS"}
    numpy_only = {**env, "FVVGRAPH_KERNELS": "numpy"}
    print(f"\n5. fvvgraph detect as a user runs it ({python}; fresh process each, wall clock, "
          "-v; the 1-minute load average after each):")
    two = ["detect", *paths]
    for label, how, repeats in (("first run of this benchmark", env, 1),
                                ("next runs", env, SHORT_REPEATS),
                                ("numpy's kernels (FVVGRAPH_KERNELS=numpy)", numpy_only, 1)):
        times, beside = [], []
        for _ in range(repeats):
            out = tmp / ("numpy.json" if how is numpy_only else "m.json")
            seconds, log = _command([*two, "--out", str(out)], how, python)
            times.append(seconds)
            if repeats > 1:  # the reference again, right after: the machine's speed drifts
                beside.append(pairs / seconds / reference())
        seconds = float(np.median(times))
        runs = f" (median of {', '.join(f'{t:.2f}' for t in times)})" if repeats > 1 else ""
        paired = (f" (against the reference run again after each: "
                  f"{', '.join(f'{r:.1f}' for r in beside)}x, median {np.median(beside):.1f}x)"
                  if beside else "")
        print(f"   two takes, {label}: {seconds:.2f} s{runs} = {pairs / seconds / 1e6:.1f} M "
              f"pairs/s = {pairs / seconds / ref_rate:.1f}x the plain numpy path{paired}; "
              f"{_kernels_line(log)}; {_load()}")
    same = (tmp / "numpy.json").read_bytes() == (tmp / "m.json").read_bytes()
    print(f"   matches.json of numpy's kernels byte-identical to the C kernels': {same}")
    short = save_clip(takes[0].slice(1000, 1455, name="short"), tmp / "short.npz")
    # Alternated, so that both see the same load; medians.
    runs: dict[str, list[float]] = {"": [], "--exact-dense": []}
    for _ in range(SHORT_REPEATS):
        for extra in runs:
            runs[extra].append(_command(["detect", str(short), "--out", str(tmp / "s.json"),
                                         *([extra] if extra else [])], env, python)[0])
    for extra, times in runs.items():
        print(f"   one 455-frame clip{' ' + extra if extra else ''}: median "
              f"{np.median(times):.2f} s ({', '.join(f'{r:.2f}' for r in times)}); {_load()}")
    ratio = np.median(runs[""]) / np.median(runs["--exact-dense"])
    print(f"   default / --exact-dense: {ratio:.2f} (medians; at most 1 is the target)")
    _command(["detect", str(short), "--out", str(tmp / "s.json")], env, python)
    _command(["detect", str(short), "--out", str(tmp / "s_numpy.json")], numpy_only, python)
    same = (tmp / "s_numpy.json").read_bytes() == (tmp / "s.json").read_bytes()
    print(f"   its matches.json on numpy's kernels byte-identical to the C kernels': {same}")
    adds = []
    for k in range(SHORT_REPEATS):
        take = save_clip(_turned(takes[1], 90 + k, 300).with_(name=f"onset_take_{k + 3}"),
                         tmp / f"onset_take_{k + 3}.npz")
        seconds, log = _command(["detect", str(take), "--library", str(library), "--out",
                                 str(tmp / "lib.json")], env, python)
        adds.append(seconds)
    print(f"   adding a 10 s take to the hour library (one process per take, as on set; reads "
          f"the library, writes the matches file of all of it, v2: naming the library's "
          f"per-take match files): median {np.median(adds):.2f} s "
          f"({', '.join(f'{r:.2f}' for r in adds)}); {_load()}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hour-frames", type=int, default=108_000)
    parser.add_argument("--reference-frames", type=int, default=1500)
    parser.add_argument("--direct", action="store_true",
                        help="also run the direct path on the two takes and compare")
    parser.add_argument("--python", default=sys.executable,
                        help="the interpreter section 5's commands run in (another venv's, "
                             "to measure a fresh install; default: this one)")
    parser.add_argument("--threshold", default=None,
                        help="the libraries' absolute threshold (default: the default "
                             "preset's own if absolute, else the value its quantile takes on "
                             "the two takes)")
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores; load average at start {os.getloadavg()[0]:.1f} "
          "(other work on the machine slows every figure below alike)")
    takes = [read_bvh(path) for path in mocap_takes()]
    print(f"takes: {', '.join(f'{t.name} {t.n_frames} frames' for t in takes)}")
    print(f"kernels: {kernels_name()}")

    n = args.reference_frames
    a, b = takes[0].positions[:n], takes[1].positions[:n]

    def reference_seconds() -> float:
        """One run of the reference: the direct path on ``n x n`` frames."""
        return _measured(lambda: temporal_filter(frame_distances(a, b), 2))[1]

    def reference() -> float:
        """The reference's pairs/s now (best of two runs)."""
        return n * n / min(reference_seconds() for _ in range(2))

    t_refs = [reference_seconds() for _ in range(REPEATS)]
    t_ref = min(t_refs)
    ref_rate = n * n / t_ref

    one = min(n, 60)
    t_one = min(_measured(lambda: [reference_pair(a[i], b[j]) for i in range(one)
                                   for j in range(one)])[1] for _ in range(REPEATS))
    one_rate = one * one / t_one
    print(f"\n1. references (best of {REPEATS}): the direct path (plain tiled numpy), {n} x {n} "
          f"frames in {t_ref:.2f} s (runs: {', '.join(f'{t:.2f}' for t in t_refs)}) = "
          f"{ref_rate / 1e6:.2f} M pairs/s;\n   one pair per Python iteration "
          f"(fairmotion-scale work), {one * one:,} pairs in {t_one:.2f} s = "
          f"{one_rate / 1e3:.1f} k pairs/s")

    pairs = n_frame_pairs(takes)
    print(f"\n2. the two real takes, all {pairs:,} frame pairs (3 pairs of clips):")
    results = {}
    for preset in ("default", "paper"):
        runs = [_measured(lambda p=preset: run_engine(takes, p)) for _ in range(REPEATS)]
        res, seconds, peak, rise = min(runs, key=lambda run: run[1])
        peak, rise = max(run[2] for run in runs), max(run[3] for run in runs)
        if preset == "default":  # kept for the threshold and --direct; the paper's freed
            results[preset] = res
        rate = pairs / seconds
        print(f"   {preset:7s}: {seconds:6.2f} s = {rate / 1e6:5.1f} M pairs/s = "
              f"{rate / ref_rate:4.1f}x the plain numpy path = {rate / one_rate:,.0f}x one pair "
              f"at a time; {res.matchset.n_matches:,} match points; peak RSS {peak:.0f} MiB "
              f"(+{rise:.0f}); band {res.stats.band:,} cells; "
              f"{res.stats.tiles_skipped}/{res.stats.tiles} tiles skipped by the bound")
        print(f"            best of {REPEATS} (runs: {', '.join(f'{r[1]:.2f}' for r in runs)} s); "
              f"vs fairmotion's 241 s (issue author's measurement here): "
              f"{FAIRMOTION_S / seconds:.0f}x faster")
        del runs, res
    print("   (the paper preset keeps every cell below the threshold: its time is mostly the "
          "yaw and offset of each of its match points, which the direct path computes alike)")
    if args.direct:
        direct, seconds, peak, rise = _measured(lambda: find_match_points(takes, "default"))
        same = (direct.pairs == results["default"].matchset.pairs and all(
            np.array_equal(direct.matches[k], results["default"].matchset.matches[k])
            for k in ("a", "i", "b", "j")))
        print(f"   direct path: {seconds:.1f} s, peak RSS {peak:.0f} MiB (+{rise:.0f}); "
              f"identical match points: {same}")
    resolved = float(results["default"].matchset.parameters["threshold"]["metres"])
    own = Threshold.parse(get_preset("default").threshold)
    threshold = args.threshold or (own.spec if own.kind != "quantile" else f"{resolved!r}")
    cut = Threshold.parse(threshold).metres(takes[0].n_joints)
    print(f"   default preset's threshold {own.spec} on the two takes: {resolved:.4f} m "
          f"({float(per_joint_mm(resolved, takes[0].n_joints)):.1f} mm/joint)")

    tmp = Path(tempfile.mkdtemp(prefix="bench_engine_"))
    try:
        print(f"\n3. libraries of copies of the takes turned and moved (same motion, more of "
              f"it), threshold {threshold} = {cut:.4f} m, default preset:")
        sizes = sorted({args.hour_frames // 8, args.hour_frames // 4, args.hour_frames})
        lib = None
        for size in sizes:
            clips = _library_clips(takes, size)
            lib, seconds, peak, rise = _build(tmp / f"lib{size}", clips, threshold)
            cells = n_frame_pairs(clips)
            ms = lib.matchset()
            print(f"   {size:7,} frames ({size / 30 / 60:5.1f} min, {len(clips)} clips, "
                  f"{cells / 1e9:.2f} G frame pairs): {seconds:7.1f} s = "
                  f"{cells / seconds / 1e6:5.1f} M pairs/s ({cells / seconds / ref_rate:4.1f}x); "
                  f"peak RSS {peak:6.0f} MiB (+{rise:5.0f}); {ms.n_matches:,} match points; "
                  f"{_load()}")
        assert lib is not None
        extra = _turned(takes[1], 99, 300).with_(name="onset_take")
        _, seconds, peak, rise = _measured(lambda: lib.add(extra))
        print(f"\n4. adding one 10 s take (300 frames) to the {sizes[-1]:,}-frame library: "
              f"{seconds:.2f} s, peak RSS {peak:.0f} MiB (+{rise:.0f}) (the library object "
              f"that built it, holding the stored takes); {_load()}")
        again = MatchLibrary.open(lib.folder)
        second = _turned(takes[0], 98, 300).with_(name="onset_take_2")
        _, seconds, peak, rise = _measured(lambda: again.add(second))
        print(f"   another 10 s take, library freshly opened (reads every stored take first): "
              f"{seconds:.2f} s, peak RSS {peak:.0f} MiB (+{rise:.0f}); {_load()}")
        _user_commands(tmp, takes, lib.folder, pairs, ref_rate, reference, args.python)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"\npeak resident memory of the process: {_rss():.0f} MiB; load average at end "
          f"{os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
