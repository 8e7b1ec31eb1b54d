"""The evaluation report: ``metrics.json`` and the Table-1-style tables (Markdown and HTML).

``metrics.json`` (format ``fvvgraph.evaluation``, version 1) holds every parameter and the seed,
the motions cut, the studio's figures, and per preset the mean self-similarity AUC, the mean
all-pairs AUC (self pairs included, as the paper's 0.972), every pair's AUC, the window sweep and
the AUC against 2D noise. It holds no timing, so the same seed gives the same file.
"""

from __future__ import annotations

import html
import os
from pathlib import Path
from typing import Any

from fvvgraph._io import atomic_write_text, write_json
from fvvgraph.evaluation.figures import write_figures
from fvvgraph.evaluation.published import PAPER_AUC, PAPER_TABLE
from fvvgraph.evaluation.run import Evaluation, mean_auc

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
            "pairs": [
                {"a": ev.clips[a], "b": ev.clips[b], "auc": _r(v)} for (a, b), v in aucs.items()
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
        "version": 1,
        "seed": ev.config.seed,
        "parameters": ev.config.to_dict(),
        "paper": PAPER_AUC,
        "clips": [{"name": n, "frames": f} for n, f in zip(ev.clips, ev.frames, strict=True)],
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
        },
    }


def _cell(value: float | None) -> str:
    return "–" if value is None else f"{value:.3f}"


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


def table_markdown(ev: Evaluation) -> str:
    """Table 1 per preset (lower triangle), with the paper's table and means for comparison."""
    lines = ["# Area under ROC curves (temporal window: each preset's)", ""]
    header = ["clip", *ev.clips]
    for preset in ev.auc:
        self_mean = mean_auc(ev.auc[preset], self_only=True)
        all_mean = mean_auc(ev.auc[preset], self_only=False)
        lines += [
            f"## preset `{preset}`",
            "",
            f"mean self-similarity AUC **{_cell(self_mean)}** (paper {_PAPER_SELF}), "
            f"mean all-pairs AUC **{_cell(all_mean)}** (paper {_PAPER_ALL})",
            "",
            "| " + " | ".join(header) + " |",
            "|" + "---|" * len(header),
        ]
        lines += ["| " + " | ".join(row) + " |" for row in _grid(ev, preset)]
        lines.append("")
    lines += [
        "## the paper's Table 1",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
    ]
    for b, name_b in enumerate(ev.clips):
        row = [name_b]
        for a, name_a in enumerate(ev.clips):
            key = (name_b, name_a) if (name_b, name_a) in PAPER_TABLE else (name_a, name_b)
            row.append(
                "" if a > b else _cell(PAPER_TABLE.get(key)) if key in PAPER_TABLE else "n/a"
            )
        lines.append("| " + " | ".join(row) + " |")
    lines += [
        "",
        "Blank (–): the ground truth of that pair has no similar or no dissimilar cell.",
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
    """Write ``metrics.json``, ``table1.md``, ``table1.html`` and the figures into ``out``."""

    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    written = [
        write_json(folder / "metrics.json", metrics_document(ev)),
        atomic_write_text(folder / "table1.md", table_markdown(ev)),
        atomic_write_text(folder / "table1.html", table_html(ev)),
    ]
    written += write_figures(ev, folder)
    return written
