"""Benchmark: the reconstruction plan on the two real takes and on one hour of footage.

    python benchmarks/bench_plan.py [--hour-frames 108000] [--time-limit 300] [--hour-dir DIR]

1. The two takes segmented into labelled clips, matched (default preset) and built twice: with
   the default cut check (30 mm) and keeping cuts up to the default preset's 40 mm threshold.
   Each is planned with labels stand/start/walk/turn/stop, 2 s of each, response 3 s, the
   graph's own jump limit: the seconds, the peak resident memory, the frames planned, the
   solver's status and gap. The reference run in the same process is ``graph_quality`` of the
   same graph (what a user runs on a graph anyway): the plan's time is printed as a multiple of
   it.
2. One hour of footage as the engine benchmark builds its library: copies of the takes, turned
   and moved on the floor (the same motion, more of it), here of the *segmented* clips so the
   labels survive, written as clip files; matched with the engine and built with the 40 mm cut
   check in this process (their seconds printed apart), written as matches.json and
   graph.json; then planned the way a user meets it: ``fvvgraph plan graph.json --labels ...
   --time-limit`` in a fresh process, whose wall time (imports, reading the graph and clips,
   pre-processing, search, verification and writing included) and peak resident memory (its
   own, from ``wait4``) are printed with the plan's frames, lower bound, what gives it, and the
   gap. ``--hour-dir DIR`` keeps the written hour there, and a DIR holding a graph.json from
   an earlier run is planned again without matching and building.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import numpy as np

from fvvgraph.clip import Clip, save_clip
from fvvgraph.detector.matching.engine import find_match_points_fast
from fvvgraph.detector.segment import segment_take
from fvvgraph.errors import InfeasiblePlanError
from fvvgraph.graph import build_graph, graph_quality, matchset_table, plan
from fvvgraph.graph.io import write_graph
from fvvgraph.io.matchfile import write_matches
from fvvgraph.io.mocap import read_clip_file
from fvvgraph.samples import mocap_takes

T = TypeVar("T")
LABELS = ("stand", "start", "walk", "turn", "stop")


def _rss_now() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def _measured(fn: Callable[[], T]) -> tuple[T | Exception, float, float]:
    """Result (or the exception raised), seconds, peak resident MiB while it ran (the process's,
    so it includes what was resident before; :func:`_report` prints the step's own share)."""
    peak = [_rss_now()]
    done = threading.Event()

    def sample() -> None:
        while not done.wait(0.01):
            peak[0] = max(peak[0], _rss_now())

    watcher = threading.Thread(target=sample, daemon=True)
    watcher.start()
    start = time.perf_counter()
    try:
        out: T | Exception = fn()
    except InfeasiblePlanError as exc:
        out = exc
    finally:
        seconds = time.perf_counter() - start
        done.set()
        watcher.join()
    return out, seconds, max(peak[0], _rss_now())


def _turned(clip: Clip, k: int) -> Clip:
    """Copy ``k`` of a clip turned by a yaw and moved on the floor, as a take of its own."""
    yaw = 0.7 * k + 0.3
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    pos = clip.positions @ rot.T + [1.5 * k, 0.0, -0.8 * k]
    take = f"{clip.take or clip.name}_copy{k:02d}"
    return clip.with_(positions=pos, name=f"{clip.name}_copy{k:02d}", take=take, extras={})


def _report(name: str, graph, clips, time_limit: float) -> None:  # type: ignore[no-untyped-def]
    _, t_ref, _ = _measured(lambda: graph_quality(graph, clips=clips))
    before = _rss_now()
    result, seconds, peak = _measured(lambda: plan(
        graph, LABELS, min_label=2.0, response=3.0, clips=clips, time_limit=time_limit))
    print(f"   {name}: {graph.nx.number_of_nodes():,} nodes, {graph.n_transitions:,} "
          f"transitions, {graph.captured_frames:,} captured frames")
    if isinstance(result, Exception):
        print(f"      no plan ({seconds:.1f} s = {seconds / t_ref:.1f}x graph_quality's "
              f"{t_ref:.1f} s; peak RSS {peak:.0f} MiB): {result}")
        return
    s = result.solver
    print(f"      plan: {result.frames:,} frames ({100 * result.share:.2f}% of captured), "
          f"{result.budget.cost.saving_factor:.1f}x cheaper; {s.method} {s.status}, lower bound "
          f"{s.lower_bound_frames:,.0f} frames ({s.lower_bound_by}), gap {100 * s.gap:.2f}%; "
          f"{s.candidates:,} "
          f"candidates, {s.rounds} solve(s), {s.cuts} cuts")
    print(f"      {seconds:.1f} s = {seconds / t_ref:.1f}x graph_quality's {t_ref:.1f} s (the "
          f"reference, same process); peak RSS {peak:.0f} MiB, of which the plan's own "
          f"{peak - before:.0f} MiB above the {before:.0f} MiB resident before it")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hour-frames", type=int, default=108_000)
    parser.add_argument("--time-limit", type=float, default=300.0)
    parser.add_argument("--hour-dir", type=Path, help="keep the written hour here (and plan "
                        "a graph.json found there without matching and building again)")
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f} at start")
    clips = [c for p in mocap_takes()[:2] for c in segment_take(read_clip_file(p))]
    table = {c.name: c for c in clips}
    matches = find_match_points_fast(clips, "default")
    print("1. the two real takes:")
    for jump in (30.0, 40.0):
        graph = build_graph(matchset_table(matches), clips=clips, prune="labels",
                            max_jump_mm=jump)
        _report(f"cut check {jump:g} mm", graph, table, args.time_limit)

    copies, have, k = [], 0, 0
    while have < args.hour_frames:
        for c in clips:
            if have >= args.hour_frames:
                break
            copies.append(_turned(c, k))
            have += c.n_frames
        k += 1
    print(f"\n2. one hour: {have:,} frames in {len(copies):,} clips ({k} copies of the takes, "
          "turned and moved)")
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(args.hour_dir or scratch)
        graph_path = folder / "graph.json"
        if graph_path.exists():
            print(f"   planning {graph_path} as written by an earlier run")
        else:
            _write_hour(copies, folder)
        _plan_command(graph_path, folder / "plan", args.time_limit)
    print(f"\npeak resident memory of the benchmark's own process: "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")


def _write_hour(copies: list[Clip], folder: Path) -> None:
    """Clip files, matches.json (the engine) and graph.json (the 40 mm cut check) of the hour."""
    (folder / "clips").mkdir(parents=True, exist_ok=True)
    paths = [save_clip(c, folder / "clips" / f"{c.name}.npz") for c in copies]
    hour, t_detect, peak_d = _measured(lambda: find_match_points_fast(copies, "default"))
    assert not isinstance(hour, Exception)
    print(f"   matched in {t_detect:.0f} s (peak RSS {peak_d:.0f} MiB; load average "
          f"{os.getloadavg()[0]:.1f}): {hour.n_matches:,} match points")
    write_matches(folder / "matches.json", hour, paths)
    graph, t_build, peak_b = _measured(lambda: build_graph(
        folder / "matches.json", prune="labels", max_jump_mm=40.0))
    assert not isinstance(graph, Exception)
    print(f"   built in {t_build:.0f} s (peak RSS {peak_b:.0f} MiB; load average "
          f"{os.getloadavg()[0]:.1f}): {graph.nx.number_of_nodes():,} nodes, "
          f"{graph.n_transitions:,} transitions")
    write_graph(graph, folder / "graph.json")


def _plan_command(graph_path: Path, out: Path, time_limit: float) -> None:
    """``fvvgraph plan`` on ``graph_path`` in a fresh process: its wall time and own peak RSS."""
    command = [sys.executable, "-m", "fvvgraph", "plan", str(graph_path), "--labels", *LABELS,
               "--min-label", "2s", "--response", "3s", "--time-limit", f"{time_limit:g}",
               "--out", str(out)]
    load = os.getloadavg()[0]
    start = time.perf_counter()
    child = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    assert child.stdout is not None
    output = child.stdout.read().decode()
    _, status, usage = os.wait4(child.pid, 0)
    child.returncode = os.waitstatus_to_exitcode(status)
    seconds = time.perf_counter() - start
    print(f"   fvvgraph plan --time-limit {time_limit:g} (a fresh process): {seconds:.1f} s wall, "
          f"peak RSS {usage.ru_maxrss / 1024:.0f} MiB (its own); exit {child.returncode}; "
          f"load average {load:.1f} at start, {os.getloadavg()[0]:.1f} at end")
    if child.returncode != 0:
        print("      " + output.strip().replace("\n", "\n      "))
        return
    doc = json.loads((out / "plan.json").read_text())
    s = doc["solver"]
    how = s["method"] if s["status"] == s["method"] else f"{s['method']} ({s['status']})"
    print(f"      plan: {doc['frames']:,} frames ({100 * doc['share']:.2f}% of captured); "
          f"by the {how}, lower bound {s['lower_bound_frames']:,.0f} frames "
          f"({s.get('lower_bound_by', 'label minimum')}), gap {100 * s['gap']:.2f}%; "
          f"{s['candidates']:,} of {s['graph_nodes']:,} nodes could be planned")
    print(f"      within 5 min: {'yes' if seconds <= 300 else 'NO'}; within 2 GB: "
          f"{'yes' if usage.ru_maxrss * 1024 <= 2 * 2**30 else 'NO'}")


if __name__ == "__main__":
    main()
