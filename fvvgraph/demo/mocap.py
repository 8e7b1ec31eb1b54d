"""Demo step: real mocap takes → labelled clips → match points, heatmaps, a Table-2 table."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fvvgraph._io import atomic_write_text
from fvvgraph.clip import Clip, save_clip
from fvvgraph.demo.summary import Section, Table

__all__ = ["MocapResult", "run_mocap_step", "section", "select_clips", "step"]

log = logging.getLogger(__name__)

#: Rows and columns of the Table-2-style excerpt.
TABLE_SIZE = 6


@dataclass(frozen=True)
class MocapResult:
    clips: list[Clip]
    clip_paths: dict[str, Path]
    matches_path: Path
    table_path: Path
    heatmaps: list[Path]
    summary: dict[str, Any]


def select_clips(clips: list[Clip], per_label: int | None) -> list[Clip]:
    """The first ``per_label`` clips of each label of each take, in time order (all if None)."""
    if per_label is None:
        return list(clips)
    taken: dict[tuple[str, str], int] = {}
    chosen = []
    for clip in clips:
        key = (clip.name.rsplit("_", 2)[0], clip.labels[0])
        if taken.get(key, 0) < per_label:
            taken[key] = taken.get(key, 0) + 1
            chosen.append(clip)
    return chosen


def _best_pair_matrix(
    matchset: Any, names: list[str], label_a: str, label_b: str, labels: dict[str, str]
) -> tuple[int, int] | None:
    """The (a, b) clip pair of the given labels with the lowest best score."""
    best: tuple[float, int, int] | None = None
    for pair in matchset.pairs:
        la, lb = labels[names[pair.a]], labels[names[pair.b]]
        if (
            pair.best is None
            or {la, lb} != {label_a, label_b}
            or (pair.a == pair.b) != (label_a == label_b)
        ):
            continue
        if best is None or pair.best.score < best[0]:
            best = (pair.best.score, pair.a, pair.b)
    return None if best is None else (best[1], best[2])


def run_mocap_step(
    out: Path,
    *,
    per_label: int | None = None,
    preset: str = "default",
    progress: Callable[[int], None] | None = None,
) -> MocapResult:
    """Fetch the real takes, segment them, detect match points, draw heatmaps and Table 2."""
    import numpy as np

    from fvvgraph.detector.matching.engine import find_match_points_fast
    from fvvgraph.detector.matching.matchpoints import (
        filtered_matrices,
        matches_table,
        write_matches,
    )
    from fvvgraph.detector.matching.prepare import detection_clips
    from fvvgraph.detector.segment import segment_take
    from fvvgraph.io.mocap import read_bvh
    from fvvgraph.plots import plot_score_heatmap
    from fvvgraph.samples import mocap_takes

    takes = [read_bvh(path) for path in mocap_takes()]
    segmented = [clip for take in takes for clip in segment_take(take)]
    clips = select_clips(segmented, per_label)
    clip_dir = out / "clips"
    clip_paths = {c.name: save_clip(c, clip_dir / f"{c.name}.npz") for c in clips}
    log.info("%d takes -> %d clips; %d used", len(takes), len(segmented), len(clips))

    scored, resolved = detection_clips(clips, preset)
    matchset = find_match_points_fast(scored, resolved, progress=progress)
    matches_path = write_matches(out / "matches.json", matchset, clip_paths)

    names = [c.name for c in clips]
    labels = {c.name: c.labels[0] for c in clips}
    # the paper's Table 2 compares separately filmed takes: starts of one take, walks of the other
    starts = [n for n in names if labels[n] == "start" and n.startswith("test2_")][:TABLE_SIZE]
    walks = [n for n in names if labels[n] == "walk" and n.startswith("test_")][:TABLE_SIZE]
    table = (
        "# Best match per clip pair: start walking vs walking (cf. the paper's Table 2)\n\n"
        f"Starts from take test2, walks from take test (the first {TABLE_SIZE} of each). Scores "
        "are the lowest temporally filtered score of each pair: metres summed over joints, and "
        "millimetres per joint.\n\n" + matches_table(matchset, walks, starts)
    )
    table_path = atomic_write_text(out / "table2_start_vs_walk.md", table)

    heatmaps = []
    wanted = [("walk", "walk"), ("start", "walk"), ("walk", "stop"), ("stand", "walk")]
    chosen_pairs = {}
    for la, lb in wanted:
        pair = _best_pair_matrix(matchset, names, la, lb, labels)
        if pair is not None:
            chosen_pairs[pair] = (la, lb)
    if chosen_pairs:
        subset = sorted({k for pair in chosen_pairs for k in pair})
        sub_clips = [scored[k] for k in subset]
        for a, b, matrix in filtered_matrices(sub_clips, resolved):
            pair = (subset[a], subset[b])
            if pair not in chosen_pairs:
                continue
            ca, cb = clips[pair[0]], clips[pair[1]]
            rows = np.flatnonzero(
                (matchset.matches["a"] == pair[0]) & (matchset.matches["b"] == pair[1])
            )
            marks = np.stack([matchset.matches["i"][rows], matchset.matches["j"][rows]], axis=1)
            heatmaps.append(
                plot_score_heatmap(
                    matrix,
                    out / "heatmaps" / f"{ca.name}__{cb.name}.png",
                    title=f"{ca.name} vs {cb.name} (window t={matchset.parameters['window']})",
                    xlabel=f"{cb.name} frame",
                    ylabel=f"{ca.name} frame",
                    matches=marks,
                )
            )

    best = {}
    for la, lb in [("walk", "walk"), ("stand", "walk"), ("start", "walk"), ("walk", "stop")]:
        scores = [
            p.best.score_per_joint_mm
            for p in matchset.pairs
            if p.best is not None
            and sorted((labels[names[p.a]], labels[names[p.b]])) == sorted((la, lb))
            and (p.a != p.b or la == lb)
        ]
        best[f"{la}-{lb}"] = round(min(scores), 1) if scores else None
    summary = {
        "takes": {t.name: t.n_frames for t in takes},
        "clips_segmented": len(segmented),
        "clips_used": len(clips),
        "frames_used": sum(c.n_frames for c in clips),
        "labels": sorted(set(labels.values())),
        "match_points": matchset.n_matches,
        "best_mm_per_joint": best,
    }
    return MocapResult(clips, clip_paths, matches_path, table_path, heatmaps, summary)


def step(out: Path, context: dict[str, Any], progress: Any) -> dict[str, Any]:
    """Demo step 1; leaves the clips and matches for later steps in ``context``."""
    with progress("match points", None) as advance:
        result = run_mocap_step(out / "mocap", progress=advance)
    context["mocap"] = result
    return {**result.summary, "matches": str(result.matches_path), "table": str(result.table_path),
            "heatmaps": [str(p) for p in result.heatmaps]}


def section(result: dict[str, Any]) -> Section:
    """The report's section of :func:`step`."""
    return Section(
        "Match points on real mocap",
        f"The sample takes, segmented into {result['clips_segmented']} labelled clips "
        f"({', '.join(result['labels'])}), compared pair by pair with the default preset: "
        f"{result['match_points']:,} match points over {result['frames_used']:,} frames. Each "
        "heatmap is a clip pair's filtered score matrix with its match points marked.",
        tables=[Table(("take", "frames"), list(result["takes"].items())),
                Table(("labels", "best match, mm per joint"),
                      list(result["best_mm_per_joint"].items()))],
        pictures=[(Path(p).stem.replace("__", " vs "), p) for p in result["heatmaps"]],
        files=[("match points", result["matches"]),
               ("best match per start/walk clip pair (cf. the paper's Table 2)",
                result["table"])])
