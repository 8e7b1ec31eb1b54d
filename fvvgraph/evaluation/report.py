"""The evaluation report: ``metrics.json`` and the Table-1-style tables (Markdown and HTML).

``metrics.json`` (format ``fvvgraph.evaluation``, version 1) holds every parameter and the seed,
the motions cut, the studio's figures, and per preset the mean self-similarity AUC, the mean
all-pairs AUC (self pairs included, as the paper's 0.972), every pair's AUC, the window sweep and
the AUC against 2D noise. It holds no timing, so the same seed gives the same file.
"""

from __future__ import annotations

import html
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from fvvgraph._io import atomic_write_text, write_json
from fvvgraph.evaluation.figures import write_figures
from fvvgraph.evaluation.measures import mean_auc
from fvvgraph.evaluation.published import PAPER_AUC, PAPER_TABLE
from fvvgraph.evaluation.run import Evaluation

__all__ = [
    "PAPER_AUC",
    "PAPER_TABLE",
    "metrics_document",
    "table_html",
    "table_markdown",
    "write_report",
]

_PAPER_SELF, _PAPER_ALL = (f"{PAPER_AUC[k]:g}" for k in ("self_auc_mean", "all_pairs_auc_mean"))


def _r(value: float | None) -> float | None:
    return None if value is None else round(float(value), 6)


def metrics_document(ev: Evaluation) -> dict[str, Any]:
    """The ``metrics.json`` document of an evaluation."""
    presets: dict[str, Any] = {}
    for name, aucs in ev.auc.items():
        other = ev.auc_other_normalisation[name]
        presets[name] = {
            "self_auc_mean": _r(mean_auc(aucs, self_only=True)),
            "all_pairs_auc_mean": _r(mean_auc(aucs, self_only=False)),
            "defined_pairs": sum(v is not None for v in aucs.values()),
            "defined_off_diagonal": sum(v is not None for (a, b), v in aucs.items() if a != b),
            "mean_interval": {k: _interval(v) for k, v in
                              ev.mean_interval.get(name, {}).items()},
            "pairs": [
                {"a": ev.clips[a], "b": ev.clips[b], "auc": _r(v),
                 "interval": _interval(ev.auc_interval.get(name, {}).get((a, b))),
                 "paper": _paper_cell(ev.clips[a], ev.clips[b]),
                 "difference": _difference(v, _paper_cell(ev.clips[a], ev.clips[b])),
                 "nearest_ground_truth": _r(float(ev.ground_truth[(a, b)].min()))
                 if a != b else None}
                for (a, b), v in aucs.items()
            ],
            "other_normalisation": {
                "normalisation": "global" if ev.config.normalisation == "pair" else "pair",
                "self_auc_mean": _r(mean_auc(other, self_only=True)),
                "all_pairs_auc_mean": _r(mean_auc(other, self_only=False)),
                "defined_pairs": sum(v is not None for v in other.values()),
            },
            "triangulation": ev.triangulation[name],
            "window_sweep": ev.window_sweep[name],
            "noise_sweep": ev.noise_sweep[name],
        }
    return {
        "format": "fvvgraph.evaluation",
        "version": 2,
        "seed": ev.config.seed,
        "parameters": ev.config.to_dict(),
        "paper": PAPER_AUC,
        "clips": [{"name": n, "frames": f} for n, f in zip(ev.clips, ev.frames, strict=True)],
        "render_and_detect": ev.render or None,
        "camera_sweep": {"stable": ev.camera_sweep["stable"]} if ev.camera_sweep else None,
        "motions": ev.motions,
        "studio": ev.studio,
        "presets": presets,
        "definitions": {
            "ground_truth": "0.5 mean vertex position difference (m) + 0.5 mean vertex velocity "
            "difference (m/frame, next-frame velocity) after vertex yaw-Kabsch",
            "normalisation": ev.config.normalisation,
            "similar": "normalised ground truth < 0.3",
            "self_pair_cells": "upper triangle i < j (diagonal excluded)",
            "all_pairs_auc_mean": "mean over every defined pair, self pairs included",
            "auc": "Mann-Whitney, ties 1/2; detector score lower = more similar",
            "interval": "95 % bootstrap over detection seeds and moving blocks of frames "
            "(fvvgraph.evaluation.bootstrap)",
            "difference": "ours minus the paper's Table 1 cell",
            "nearest_ground_truth": "smallest normalised ground truth of a pair of different "
            "clips: at or above 0.3 the pair has no similar cell and no AUC",
        },
    }


def _cell(value: float | None) -> str:
    return "–" if value is None else f"{value:.3f}"


def _interval(value: tuple[float, float] | None) -> list[float] | None:
    return None if value is None else [round(float(value[0]), 6), round(float(value[1]), 6)]


def _paper_cell(name_a: str, name_b: str) -> float | None:
    """The paper's Table 1 value of a pair of kinds (None: blank or not in the table)."""
    return PAPER_TABLE.get((name_a, name_b), PAPER_TABLE.get((name_b, name_a)))


def _difference(ours: float | None, paper: float | None) -> float | None:
    return None if ours is None or paper is None else round(ours - paper, 6)


def _in_paper(name_a: str, name_b: str) -> bool:
    return (name_a, name_b) in PAPER_TABLE or (name_b, name_a) in PAPER_TABLE


def _lower_triangle(ev: Evaluation, cell: Callable[[int, int], str]) -> list[str]:
    header = ["clip", *ev.clips]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for b, name_b in enumerate(ev.clips):
        row = [name_b] + [cell(a, b) if a <= b else "" for a in range(len(ev.clips))]
        lines.append("| " + " | ".join(row) + " |")
    return lines


#: Why a clip stands in for one of the paper's motions (:mod:`fvvgraph.studio.motions`).
_STAND_INS = {"turn_90": "a walking quarter turn standing in for the paper's half turn, as the "
                         "takes' only half turns within its 24 frames are pivots on the spot"}


def _coverage(ev: Evaluation, preset: str) -> list[str]:
    """How many pairs of different clips have an AUC, against the paper, and why the others
    are blank."""
    aucs = ev.auc[preset]
    ours = sum(v is not None for (a, b), v in aucs.items() if a != b)
    pairs = sum(a != b for a, b in aucs)
    paper = sum(v is not None for (ka, kb), v in PAPER_TABLE.items() if ka != kb)
    lines = [f"Pairs of different clips with an AUC: **{ours} of {pairs}** (the paper: {paper} "
             f"of 15)."]
    for name in ev.clips:
        if not _in_paper(name, name):
            lines.append("")
            why = _STAND_INS.get(name, "see fvvgraph.studio.motions")
            lines.append(f"`{name}` is not the paper's motion, so its cells are never compared "
                         f"with the paper's (n/a): {why}.")
    blank = [(a, b) for (a, b), v in aucs.items() if a != b and v is None]
    if blank:
        lines.append("")
        lines.append("Blank pairs, and the nearest their ground truth comes (similar below 0.3 "
                     f"of the {ev.config.normalisation} maximum):")
        lines.append("")
        for a, b in blank:
            gt = ev.ground_truth[(a, b)]
            lines.append(f"- {ev.clips[a]}–{ev.clips[b]}: nearest {float(gt.min()):.3f}, so no "
                         "similar cell" if float(gt.min()) >= 0.3 else
                         f"- {ev.clips[a]}–{ev.clips[b]}: every cell similar")
    return lines


def _grid(ev: Evaluation, preset: str) -> list[list[str]]:
    aucs = ev.auc[preset]
    rows = []
    for b, name_b in enumerate(ev.clips):
        row = [name_b]
        for a in range(len(ev.clips)):
            if a > b:
                row.append("")
            else:
                row.append(_cell(aucs[(a, b)]))
        rows.append(row)
    return rows


def _with_interval(value: float | None, interval: tuple[float, float] | None) -> str:
    if value is None or interval is None:
        return _cell(value)
    return f"{value:.3f} [{interval[0]:.3f}, {interval[1]:.3f}]"


def _preset_markdown(ev: Evaluation, preset: str) -> list[str]:
    aucs, intervals = ev.auc[preset], ev.auc_interval.get(preset, {})
    means = ev.mean_interval.get(preset, {})

    def auc_cell(a: int, b: int) -> str:
        return _with_interval(aucs[(a, b)], intervals.get((a, b)))

    def difference_cell(a: int, b: int) -> str:
        if not _in_paper(ev.clips[a], ev.clips[b]):
            return "n/a"
        d = _difference(aucs[(a, b)], _paper_cell(ev.clips[a], ev.clips[b]))
        return "–" if d is None else f"{d:+.3f}"

    self_mean = mean_auc(aucs, self_only=True)
    all_mean = mean_auc(aucs, self_only=False)
    return [
        f"## preset `{preset}`",
        "",
        f"mean self-similarity AUC **{_with_interval(self_mean, means.get('self_auc_mean'))}** "
        f"(paper {_PAPER_SELF}), mean all-pairs AUC "
        f"**{_with_interval(all_mean, means.get('all_pairs_auc_mean'))}** (paper {_PAPER_ALL})",
        "",
        "AUC [95 % interval over detection seeds and frames]:",
        "",
        *_lower_triangle(ev, auc_cell),
        "",
        "Ours minus the paper's cell:",
        "",
        *_lower_triangle(ev, difference_cell),
        "",
        *_coverage(ev, preset),
        "",
    ]


def _render_markdown(render: dict[str, Any]) -> list[str]:
    lines = [
        "## render and detect against simulated detections (one subset)",
        "",
        f"{len(render['cameras'])} cameras, clips {', '.join(render['clips'])} "
        f"({render['frames']} frames); the pose model ({render.get('pose_model', 'default')}) "
        f"found {100 * render['detected_fraction']:.1f} % of the 2D joints in the rendered "
        "images (`rendered_keypoints.png`: a front, a side and a back camera).",
        "",
        "| preset | mode | self AUC | all-pairs AUC | median joint error (mm) | joints missing "
        "| left/right pairs swapped |",
        "|---|---|---|---|---|---|---|",
    ]

    def share(x: float | None) -> str:
        return "—" if x is None else f"{100 * x:.1f} %"

    for preset, modes in render["presets"].items():
        for mode, d in modes.items():
            lines.append(f"| {preset} | {mode} | {_cell(d['self_auc_mean'])} | "
                         f"{_cell(d['all_pairs_auc_mean'])} | {d['median_joint_error_mm']} | "
                         f"{share(d['missing_joint_fraction'])} | "
                         f"{share(d.get('left_right_swapped_fraction'))} |")
    return [*lines, "", "Joints missing and swapped after triangulation, of BODY_25's 25 (feet "
            "included); errors of the rendered mode against the drawn body's landmarks, of the "
            "simulated against the avatar's. A swapped pair reverses which leg is forward — "
            "the phase a walk's self-similarity rests on — so swaps cost the AUC far more "
            "than the joint error says.", ""]


def table_markdown(ev: Evaluation) -> str:
    """Table 1 per preset (lower triangle) with 95 % intervals and the difference to the paper's
    cells, the paper's own table, and which pairs are blank and why."""
    lines = ["# Area under ROC curves (temporal window: each preset's)", ""]
    detection = ev.studio.get("detection", {})
    setup = [f"2D errors: {detection.get('error_model') or 'independent'} model, gross outliers "
             f"at {100 * float(detection.get('outlier', 0.0)):g} %"]
    secondary = ev.studio.get("secondary")
    if secondary:
        setup.append(f"secondary motion: a spring-lagged {secondary['kind']} of "
                     f"{secondary['vertices']} vertices on the ground-truth mesh (the skeleton "
                     "and the detections do not move with it)")
    lines += ["; ".join(setup) + ".", ""]
    for preset in ev.auc:
        lines += _preset_markdown(ev, preset)

    def paper_cell(a: int, b: int) -> str:
        name_a, name_b = ev.clips[a], ev.clips[b]
        return _cell(_paper_cell(name_a, name_b)) if _in_paper(name_a, name_b) else "n/a"

    if ev.render:
        lines += _render_markdown(ev.render)
    lines += [
        "## the paper's Table 1",
        "",
        *_lower_triangle(ev, paper_cell),
        "",
        "Blank (–): the ground truth of that pair has no similar or no dissimilar cell. "
        f"Ground truth normalised over {ev.config.normalisation!r} "
        "(the paper: over the frames across all animations).",
        "",
    ]
    return "\n".join(lines)


def table_html(ev: Evaluation) -> str:
    """The same tables as :func:`table_markdown`, as a standalone HTML page."""
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>fvvgraph evaluation"
        "</title><style>table{border-collapse:collapse}td,th{border:1px solid #999;"
        "padding:3px 8px;text-align:right}</style></head><body>",
        "<h1>Area under ROC curves</h1>",
    ]
    for preset in ev.auc:
        self_mean = mean_auc(ev.auc[preset], self_only=True)
        all_mean = mean_auc(ev.auc[preset], self_only=False)
        parts.append(
            f"<h2>preset {html.escape(preset)}</h2><p>mean self-similarity AUC "
            f"<b>{_cell(self_mean)}</b> (paper {_PAPER_SELF}), mean all-pairs AUC "
            f"<b>{_cell(all_mean)}</b> (paper {_PAPER_ALL})</p><table><tr><th>clip</th>"
        )
        parts += [f"<th>{html.escape(c)}</th>" for c in ev.clips]
        parts.append("</tr>")
        for row in _grid(ev, preset):
            parts.append(
                "<tr><th>"
                + html.escape(row[0])
                + "</th>"
                + "".join(f"<td>{html.escape(c)}</td>" for c in row[1:])
                + "</tr>"
            )
        parts.append("</table>")
    parts.append(
        "<p>Blank (–): the ground truth of that pair has no similar or no dissimilar "
        "cell.</p></body></html>\n"
    )
    return "".join(parts)


def write_report(ev: Evaluation, out: str | os.PathLike[str]) -> list[Path]:
    """Write ``metrics.json``, ``table1.md``, ``table1.html`` and the figures into ``out``, and
    with a camera sweep ``camera_sweep.{json,md,png}``."""

    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    written = [
        write_json(folder / "metrics.json", metrics_document(ev)),
        atomic_write_text(folder / "table1.md", table_markdown(ev)),
        atomic_write_text(folder / "table1.html", table_html(ev)),
    ]
    written += write_figures(ev, folder)
    if ev.camera_sweep:
        from fvvgraph.evaluation.sweep_report import write_sweep

        written += write_sweep(ev.camera_sweep, ev.seconds_per_image, folder)
    return written
