"""A plan on disk: ``plan.json`` (format ``fvvgraph.plan`` v1, JSON Schema
``fvvgraph/graph/schema/plan.schema.json``), the planned ``graph.json`` every command reads,
``summary.txt`` and ``timeline.png`` (each take a line, the reconstructed ranges marked).

Everything is computed before the first file is written, and each file is written atomically.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict
from pathlib import Path
from typing import Any

from fvvgraph._io import (
    atomic_write_text,
    check_format,
    read_json,
    relative_posix,
    write_json,
)
from fvvgraph.errors import InputError
from fvvgraph.graph.model import MotionGraph
from fvvgraph.graph.planning.solve import Plan

__all__ = ["PLAN_FORMAT", "draw_plan_timeline", "plan_document", "read_plan", "write_plan"]

PLAN_FORMAT = "fvvgraph.plan"


def plan_document(plan: Plan, folder: str | os.PathLike[str], *,
                  graph_path: str | os.PathLike[str] | None = None,
                  library: dict[str, Any] | None = None) -> dict[str, Any]:
    """The ``plan.json`` document of ``plan`` written into ``folder``."""
    from fvvgraph.graph.io import _generator

    base = Path(folder)
    c = plan.constraints
    b = plan.budget.to_dict()
    doc: dict[str, Any] = {
        "format": PLAN_FORMAT, "version": 1, "generator": _generator(),
        "graph": None if graph_path is None else relative_posix(graph_path, base),
        "planned_graph": "graph.json",
        "constraints": {"labels": list(c.labels), "min_label_seconds": c.min_label_seconds,
                        "response_seconds": c.response_seconds,
                        "max_jump_mm": c.max_jump_mm,
                        "jump_measure": plan.graph.parameters["plan"]["jump_measure"],
                        "budget": c.budget, "rates": asdict(c.rates), "handles": c.handles},
        "takes": [{"take": t.take, "fps": t.fps, "captured_frames": t.captured_frames,
                   "frames": t.frames, "seconds": t.seconds, "ranges": [list(r) for r in t.ranges]}
                  for t in plan.budget.takes],
        "nodes": list(plan.nodes),
        "captured_frames": plan.budget.captured_frames, "frames": plan.frames,
        "share": plan.share, "cost": b["cost"],
        "checks": [asdict(x) for x in plan.checks],
        "quality": {"requirements": list(plan.requirements),
                    "command": plan.quality_command("graph.json")},
        "in_a_row_seconds": {k: None if math.isinf(v) else v
                             for k, v in plan.in_a_row_seconds.items()},
        # No timings: the same graph and constraints give the same bytes on any machine.
        "solver": {**{k: v for k, v in asdict(plan.solver).items() if k != "seconds"},
                   "removed": dict(plan.solver.removed)},
    }
    if library is not None:
        doc["library"] = library
    return doc


def draw_plan_timeline(plan: Plan, path: str | os.PathLike[str] | None = None, *,
                       source: MotionGraph | None = None, dpi: int = 110) -> Any:
    """Each take as a line of its captured frames: what the graph kept (grey, with ``source``)
    and the ranges the plan reconstructs (red); returns the matplotlib Figure."""
    from fvvgraph.plots import new_figure, save_figure

    takes = plan.budget.takes
    fig = new_figure(11.0, 1.2 + 0.55 * len(takes), dpi=dpi, layout="constrained")
    ax = fig.add_subplot()
    kept: dict[str, list[tuple[int, int]]] = {}
    if source is not None:
        for _, d in source.nx.nodes(data=True):
            info = source.clip(d["clip"])
            kept.setdefault(info.take_name, []).append(
                (info.take_start + int(d["start"]), info.take_start + int(d["stop"])))
    for row, t in enumerate(takes):
        y = len(takes) - 1 - row
        ax.broken_barh([(0, t.captured_frames / t.fps)], (y - 0.3, 0.6), color="#e6e6e6")
        if kept.get(t.take):
            ax.broken_barh([(a / t.fps, (z - a) / t.fps) for a, z in kept[t.take]],
                           (y - 0.3, 0.6), color="#a6a6a6")
        ax.broken_barh([(a / t.fps, (z - a) / t.fps) for a, z in t.ranges], (y - 0.38, 0.76),
                       color="#d62728")
        ax.text(t.captured_frames / t.fps, y, f"  {t.frames} of {t.captured_frames} frames",
                va="center", fontsize=8)
    ax.set_yticks(range(len(takes)), [t.take for t in reversed(takes)])
    ax.set_xlabel("seconds into the take")
    cost = plan.budget.cost
    ax.set_title(f"reconstruct {plan.frames:,} of {plan.budget.captured_frames:,} frames "
                 f"({100 * plan.share:.1f}%): {cost.currency}{cost.total:,.0f} against "
                 f"{cost.currency}{cost.everything:,.0f}, {cost.saving_factor:.1f}x cheaper "
                 "(red: reconstructed; grey: in the graph)", fontsize=9)
    ax.set_xlim(0, max((t.captured_frames / t.fps for t in takes), default=1.0) * 1.15)
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)
    if path is not None:
        save_figure(fig, path)
    return fig


def write_plan(plan: Plan, out: str | os.PathLike[str], *,
               graph_path: str | os.PathLike[str] | None = None,
               source: MotionGraph | None = None,
               library: dict[str, Any] | None = None) -> dict[str, Path]:
    """Write ``plan.json``, ``graph.json``, ``summary.txt`` and ``timeline.png`` into ``out``."""
    from fvvgraph.graph.io import graph_document, validate_document

    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise InputError(f"{folder}: --out must be a folder, and this is a file")
    doc = plan_document(plan, folder, graph_path=graph_path, library=library)
    validate_document(doc, "plan", folder / "plan.json")
    graph_doc = graph_document(plan.graph, folder)
    summary = (plan.format(timing=False) + "\n"
               + f"check again: {plan.quality_command('graph.json')}\n")
    if library is not None and library.get("report"):
        summary += "\non set:\n" + library["report"] + "\n"
    fig = draw_plan_timeline(plan, source=source)
    folder.mkdir(parents=True, exist_ok=True)
    written = {"graph": write_json(folder / "graph.json", graph_doc)}
    from fvvgraph.plots import save_figure

    written["timeline"] = save_figure(fig, folder / "timeline.png")
    written["summary"] = atomic_write_text(folder / "summary.txt", summary)
    written["plan"] = write_json(folder / "plan.json", doc)  # last: its presence says done
    return written


def read_plan(path: str | os.PathLike[str]) -> tuple[dict[str, Any], MotionGraph]:
    """Read ``plan.json`` (or the folder holding it): the document and the planned graph."""
    from fvvgraph.graph.io import read_graph, validate_document

    p = Path(path)
    if p.is_dir():
        p = p / "plan.json"
    doc = read_json(p)
    check_format(doc, p, "plan")
    validate_document(doc, "plan", p)
    graph = read_graph(p.parent / doc["planned_graph"])
    missing = [n for n in doc["nodes"] if n not in graph.nx]
    if missing:
        raise InputError(f"{p}: 'nodes': {missing[:3]} are not in {doc['planned_graph']}")
    return doc, graph
