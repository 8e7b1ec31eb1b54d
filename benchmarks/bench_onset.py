"""Benchmark: the on-set verdict on a new 10 s take, as the director waits for it.

    python benchmarks/bench_onset.py [--seconds 10] [--time-limit 20]

A library holding the two real takes (segmented into labelled clips, default preset, 40 mm) is
made first, in this process. The new take is ten seconds of the first take's walking, turned
and moved on the floor as if filmed again, cut into its labelled clips. Then, as a user meets
it, ``fvvgraph onset CLIPS --library DIR --labels ... --json --picture`` runs in a fresh
process (imports, reading the library, matching the take against every stored one, building
and planning everything, the verdict's text, JSON and picture): its wall time and own peak
resident memory (``wait4``) are printed, beside the reference run in the same process: a fresh
``fvvgraph --version`` (the process floor a command cannot go below). Run three times; the
median is printed.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from fvvgraph.clip import Clip, save_clip
from fvvgraph.detector.segment import segment_take
from fvvgraph.graph.verdict import add_take
from fvvgraph.io.mocap import read_bvh
from fvvgraph.samples import mocap_takes

LABELS = ("stand", "start", "walk", "turn", "stop")


def _fresh(command: list[str]) -> tuple[float, float, int]:
    """Wall seconds, own peak RSS (MiB) and exit status of ``command`` in a fresh process."""
    start = time.perf_counter()
    child = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    assert child.stderr is not None
    child.stderr.read()
    _, status, usage = os.wait4(child.pid, 0)
    return time.perf_counter() - start, usage.ru_maxrss / 1024, os.waitstatus_to_exitcode(status)


def _new_take(take: Clip, seconds: float) -> Clip:
    """``seconds`` of ``take`` from its busiest stretch, turned and moved, as a take of its own."""
    n = round(seconds * take.fps)
    root = take.positions[:, 0, [0, 2]]
    speed = np.linalg.norm(np.diff(root, axis=0), axis=1)
    window = np.convolve(np.nan_to_num(speed), np.ones(n), mode="valid")
    start = int(np.argmax(window))
    part = take.slice(start, start + n, name="take_new")
    c, s = np.cos(1.1), np.sin(1.1)
    pos = part.positions @ np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]).T + [2.0, 0, 1.0]
    return part.with_(positions=pos, take="take_new", take_start=0, extras={})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--time-limit", type=float, default=20.0)
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    takes = [read_bvh(path) for path in mocap_takes()[:2]]
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        started = time.perf_counter()
        for take in takes:
            add_take(work / "base", segment_take(take), LABELS, time_limit=120.0)
        print(f"library of the two takes ({sum(t.n_frames for t in takes):,} frames) made in "
              f"{time.perf_counter() - started:.1f} s (this process)")
        new = _new_take(takes[0], args.seconds)
        clips = [save_clip(c, work / "new" / f"{c.name}.npz") for c in segment_take(new)]
        print(f"new take: {new.n_frames} frames ({args.seconds:g} s) as {len(clips)} clips")
        walls, peaks, floors = [], [], []
        for run in range(args.runs):
            library = work / f"run{run}"
            subprocess.run(["cp", "-r", str(work / "base"), str(library)], check=True)
            floor, _, _ = _fresh([sys.executable, "-m", "fvvgraph", "--version"])
            load = os.getloadavg()[0]
            wall, peak, code = _fresh(
                [sys.executable, "-m", "fvvgraph", "onset", *map(str, clips), "--library",
                 str(library), "--labels", *LABELS, "--time-limit", f"{args.time_limit:g}",
                 "--json", str(work / f"v{run}.json"), "--picture", str(work / f"v{run}.png")])
            if code != 0:
                raise SystemExit(f"fvvgraph onset exited {code}")
            walls.append(wall)
            peaks.append(peak)
            floors.append(floor)
            print(f"   run {run + 1}: {wall:.2f} s wall = {wall / floor:.1f}x the process floor "
                  f"({floor:.2f} s), peak RSS {peak:.0f} MiB; load average {load:.1f}")
        print(f"verdict on a {args.seconds:g} s take, fresh process: median {np.median(walls):.2f} "
              f"s ({np.median(walls) / np.median(floors):.1f}x the process floor), peak RSS "
              f"{max(peaks):.0f} MiB; within 5 s: {'yes' if np.median(walls) <= 5 else 'NO'}")


if __name__ == "__main__":
    main()
