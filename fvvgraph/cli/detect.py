"""``fvvgraph detect CLIPS... --out matches.json``: match points between 3D clips."""

from __future__ import annotations

import argparse
import contextlib
import re
import textwrap
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from fvvgraph.cli._units import add_units_option
from fvvgraph.detector.presets import PRESETS

__all__ = ["register", "run"]

_DESCRIPTION = """\
Compare every pair of clips (each clip with itself too) frame by frame: summed joint distance
after the best rotation about the up axis, averaged over a temporal window, and keep the frame
pairs below a threshold as match points. Writes matches.json (format fvvgraph.matches v1).

By default the match-point engine does it (tiles on both cores, exact lower bounds, no full
matrix in memory); it finds exactly the match points of the direct computation, which
--exact-dense runs instead (every pair's full matrix, for checking). --heatmaps draws every
cell of every pair, so it implies --exact-dense. --library DIR adds the clips to an on-set
library (created on first use; needs an absolute --threshold), comparing them with every take
stored there, and writes the matches of the whole library: as matches.json v2, which names the
library's per-take match files instead of printing every match point again after each take
(--self-contained writes v1, the columns inline). Several processes may add to one library at
once (two operators, or a background job): each add holds the library's lock, the later waits,
and every take lands; an add that fails or is killed leaves the library as it was.
"""


def _epilog() -> str:
    from fvvgraph.detector.matching.matchpoints import THRESHOLD_SYNTAX

    lines = ["presets:"]
    for preset in PRESETS.values():
        settings = (
            f"(window {preset.window_seconds:.3g} s = {preset.window} frames at 30 fps, "
            f"threshold {preset.threshold}, joints {preset.joints}, alignment "
            f"{preset.alignment}, local minima {'on' if preset.local_minima else 'off'}, "
            f"self exclusion {preset.self_exclusion_seconds:.3g} s, thinning "
            f"{preset.thinning_seconds:.3g} s)"
        )
        lines.append(textwrap.fill(f"{preset.name}: {preset.description} {settings}", 88,
                                   initial_indent="  ", subsequent_indent="    "))
    lines += ["", textwrap.fill(
        "durations are seconds, converted to frames at the clips' frame rate (clips of "
        "different rates are refused); joints 'body' scores the 12 canonical body joints "
        "mapped from any skeleton (docs/time_and_joints.md)", 88), "", "threshold syntax:",
              textwrap.fill(THRESHOLD_SYNTAX, 88, initial_indent="  ", subsequent_indent="  ")]
    return "\n".join(lines)


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "detect",
        help="match points between clips (.npz, .bvh, .trc, .txt) -> matches.json",
        description=_DESCRIPTION,
        epilog=_epilog(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("clips", nargs="+", metavar="CLIP", type=Path,
                        help="clip files: fvvgraph .npz, .bvh, .trc or DeepMimic .txt")
    parser.add_argument("--out", required=True, type=Path, metavar="MATCHES_JSON",
                        help="the matches.json to write")
    parser.add_argument("--preset", choices=sorted(PRESETS), default="default",
                        help="detector parameters (default: %(default)s; see below)")
    parser.add_argument("--window", metavar="T",
                        help="temporal window half-width, seconds ('0.1s') or frames ('3'), "
                             "overriding the preset's (frames: at the clips' rate)")
    parser.add_argument("--threshold", metavar="SPEC",
                        help="match threshold (overrides the preset; syntax below)")
    parser.add_argument("--heatmaps", type=Path, metavar="DIR",
                        help="also write a PNG heatmap of each pair's filtered scores here "
                             "(needs every cell: implies --exact-dense)")
    parser.add_argument("--exact-dense", action="store_true",
                        help="use the direct path (each pair's full matrix) instead of the "
                             "engine; same match points, slower, memory grows with F^2")
    parser.add_argument("--workers", type=int, default=2, metavar="N",
                        help="threads the engine scores tiles on (default: %(default)s)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run the engine's tiles on this Dask scheduler (tcp://host:port)")
    parser.add_argument("--library", type=Path, metavar="DIR",
                        help="add the clips to the on-set library in DIR (created if missing) "
                             "and write the matches of the whole library")
    parser.add_argument("--self-contained", action="store_true",
                        help="with --library: write matches.json v1, the match columns inline, "
                             "instead of v2 naming the library's match files")
    parser.add_argument("--labels", type=Path, metavar="LABELS_TOML",
                        help="labels.toml giving each clip its labels")
    add_units_option(parser)
    parser.set_defaults(run=run)


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "clip"


def run(args: argparse.Namespace) -> int:
    from fvvgraph.detector.matching.matchpoints import Threshold
    from fvvgraph.detector.presets import get_preset
    from fvvgraph.errors import InputError
    from fvvgraph.labels import read_labels

    preset = get_preset(args.preset)
    threshold = Threshold.parse(args.threshold if args.threshold is not None
                                else preset.threshold)
    if args.window is not None:
        from fvvgraph.detector.presets import Duration

        args.window = Duration.parse(args.window, "--window")
    table = read_labels(args.labels) if args.labels is not None else None
    dense = args.exact_dense or args.heatmaps is not None
    if args.workers < 1:
        raise InputError(f"--workers: expected an integer >= 1, got {args.workers}")
    if args.self_contained and args.library is None:
        raise InputError("--self-contained: only with --library (other matches files are "
                         "self-contained)")
    if args.library is not None and (dense or args.scheduler is not None):
        raise InputError("--library: cannot be combined with --exact-dense, --heatmaps "
                         "or --scheduler")
    return _detect(args, preset, threshold, table, dense)


def _detect(args: argparse.Namespace, preset: Any, threshold: Any, table: Any,
            dense: bool) -> int:
    import numpy as np

    from fvvgraph.cli._progress import progress_callback
    from fvvgraph.detector.matching.distance import per_joint_mm
    from fvvgraph.detector.matching.matchpoints import (
        filtered_matrices,
        match_points_from_matrices,
        n_frame_pairs,
        write_matches,
    )
    from fvvgraph.errors import InputError
    from fvvgraph.io.mocap import read_clip_file
    from fvvgraph.labels import default_label

    def read_clip(path: Path) -> Any:
        return read_clip_file(path, units=args.units)

    clips = []
    with contextlib.ExitStack() as stack:
        read: Iterator[Any] = map(read_clip, args.clips)
        if len(args.clips) > 1 and args.workers > 1:
            # On threads (the compiled reader releases the GIL), taken in order as they come.
            from concurrent.futures import ThreadPoolExecutor

            pool = stack.enter_context(
                ThreadPoolExecutor(max_workers=min(args.workers, len(args.clips))))
            read = pool.map(read_clip, args.clips)
        for clip in read:
            explicit = table.explicit_labels(clip.name) if table is not None else ()
            labels = explicit or clip.labels or (default_label(clip.name),)
            clips.append(clip.with_(labels=tuple(labels)))
    counts = Counter(c.name for c in clips)
    dupes = {n: [str(p) for p, c in zip(args.clips, clips, strict=True) if c.name == n]
             for n, k in counts.items() if k > 1}
    if dupes:
        listed = "; ".join(f"'{n}' from {', '.join(paths)}" for n, paths in dupes.items())
        raise InputError(f"clip names must be unique, repeated: {listed}")

    from fvvgraph.detector.matching.prepare import detection_clips

    # One frame rate (else refused), the preset's durations in frames at it, its joints.
    clips, preset = detection_clips(clips, preset)
    if args.window is not None:
        args.window = args.window.frames(preset.fps)
    column_files = None
    if args.library is not None:
        matchset, clip_paths, column_files = _library(args, clips, preset, threshold)
    elif dense:
        with progress_callback("detect", total=n_frame_pairs(clips)) as advance:
            matrices = list(filtered_matrices(clips, preset, window=args.window,
                                              progress=advance))
        matchset = match_points_from_matrices(clips, matrices, preset, window=args.window,
                                              threshold=threshold)
        if args.heatmaps is not None:
            _heatmaps(args.heatmaps, clips, matrices, matchset)
        clip_paths = list(args.clips)
    else:
        from fvvgraph.detector.matching.engine.dispatch import find_match_points_fast

        with progress_callback("detect", total=n_frame_pairs(clips)) as advance:
            matchset = find_match_points_fast(clips, preset, window=args.window,
                                              threshold=threshold, progress=advance,
                                              workers=args.workers, scheduler=args.scheduler)
        clip_paths = list(args.clips)
    write_matches(args.out, matchset, clip_paths,
                  column_files=None if args.self_contained else column_files)
    infos = matchset.clips
    n_joints = infos[0].joints
    cut = float(matchset.parameters["threshold"]["metres"])
    resolved = (f"{cut:.3f} m = {float(per_joint_mm(cut, n_joints)):.1f} mm/joint"
                if np.isfinite(cut) else "unresolved: no comparable frame pairs")
    print(f"{len(matchset.pairs)} pairs of {len(infos)} clips, {matchset.n_matches} match points "
          f"(preset {preset.name}, window {matchset.parameters['window']}, threshold "
          f"{threshold.spec} = {resolved})")
    for pair in matchset.pairs:
        name = f"{infos[pair.a].name} x {infos[pair.b].name}"
        if pair.best is None:
            print(f"  {name}: no comparable frames")
        else:
            print(f"  {name}: {pair.count} match points, best {pair.best.score_per_joint_mm:.1f} "
                  f"mm/joint at frames ({pair.best.i}, {pair.best.j})")
    print(f"wrote {args.out}")
    return 0


def _library(args: argparse.Namespace, clips: list[Any], preset: Any,
             threshold: Any) -> tuple[Any, list[Any], list[Any]]:
    from fvvgraph.cli._progress import progress_callback
    from fvvgraph.detector.matching.engine.library import MatchLibrary
    from fvvgraph.detector.presets import PAPER_FPS

    if preset.fps != PAPER_FPS:
        from fvvgraph.errors import InputError

        raise InputError(f"--library: an on-set library counts its durations at {PAPER_FPS:g} "
                         f"fps; these clips are at {preset.fps:g} fps (detect without --library)")
    library = MatchLibrary.open_or_create(args.library, preset, threshold=threshold.spec,
                                          window=args.window)
    if args.threshold is not None and library.threshold.spec != threshold.spec:
        from fvvgraph.errors import InputError

        raise InputError(f"--threshold {threshold.spec!r}: the library at {args.library} "
                         f"uses {library.threshold.spec!r}")
    stored = sum(library.frames)
    total = sum(c.n_frames * (stored + c.n_frames) for c in clips)
    with progress_callback("detect", total=total) as advance:
        library.add(clips, workers=args.workers, progress=advance)
    matchset, files = library.matchset_and_files()
    return matchset, library.clip_paths(), files


def _heatmaps(folder: Path, clips: list[Any], matrices: list[Any], matchset: Any) -> None:
    import numpy as np

    from fvvgraph.plots import plot_score_heatmap

    cols = matchset.matches
    for a, b, scores in matrices:
        sel = (cols["a"] == a) & (cols["b"] == b)
        marks = np.stack([cols["i"][sel], cols["j"][sel]], axis=1)
        name_a, name_b = clips[a].name, clips[b].name
        plot_score_heatmap(
            scores, folder / f"{_safe(name_a)}__{_safe(name_b)}.png",
            title=f"{name_a} vs {name_b} (window {matchset.parameters['window']})",
            xlabel=f"frame of {name_b}", ylabel=f"frame of {name_a}", matches=marks,
        )
