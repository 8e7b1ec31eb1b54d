"""On set: the plan updated after each new take, and what that take changed.

A library folder keeps ``plans.json`` (format ``fvvgraph.plan_library`` v1): one entry per
planning run, in order — the takes the graph held (name → captured frames), the labels it
offered, whether a plan existed (and if not, why), the frames the plan took from each take and
its cost. The newest entry is compared with the one before: the takes that are new, the asked
labels the plan covers now that it could not before, the frames it now takes from each new take
and from the others, and the money saved or spent. Runs that found no plan are recorded too, so
the next take's report can say what it brought that was missing.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fvvgraph._io import check_format, read_json, write_json
from fvvgraph.graph.model import MotionGraph
from fvvgraph.graph.planning.solve import Plan

__all__ = ["LIBRARY_FORMAT", "last_run", "update_library"]

LIBRARY_FORMAT = "fvvgraph.plan_library"


def _history(folder: Path) -> list[dict[str, Any]]:
    path = folder / "plans.json"
    if not path.exists():
        return []
    doc = read_json(path)
    check_format(doc, path, "plan_library")
    runs = doc.get("runs")
    if not isinstance(runs, list):
        from fvvgraph.errors import InputError

        raise InputError(f"{path}: 'runs' must be a list")
    return runs


def last_run(folder: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The newest planning run recorded in the library ``folder`` (None: none yet)."""
    runs = _history(Path(folder))
    return runs[-1] if runs else None


def _entry(graph: MotionGraph, labels: Sequence[str], plan: Plan | None,
           reason: str | None) -> dict[str, Any]:
    takes: dict[str, int] = {}
    for c in graph.clips:
        takes[c.take_name] = takes.get(c.take_name, 0) + c.frames
    return {
        "takes": takes, "labels": list(graph.labels), "asked": list(labels),
        "feasible": plan is not None, "reason": reason,
        "frames": {t.take: t.frames for t in plan.budget.takes} if plan else {},
        "cost": plan.budget.cost.total if plan else None,
        "currency": plan.budget.cost.currency if plan else None,
    }


def _report(prev: dict[str, Any] | None, cur: dict[str, Any]) -> str:
    if prev is None:
        head = f"first plan of the library ({len(cur['takes'])} take(s))"
        if not cur["feasible"]:
            return f"{head}: no plan yet: {cur['reason']}"
        return f"{head}: {sum(cur['frames'].values()):,} frames, {cur['currency']}" \
               f"{cur['cost']:,.0f}"
    new = [t for t in cur["takes"] if t not in prev["takes"]]
    what = (", ".join(f"{t} ({cur['takes'][t]:,} frames)" for t in new) if new
            else "no new take")
    lines = [f"added: {what}"]
    before = set(prev["labels"]) if prev["feasible"] else set()
    if not prev["feasible"]:
        covered = [x for x in cur["asked"] if cur["feasible"]]
    else:
        covered = [x for x in cur["asked"] if x in cur["labels"] and x not in before]
    fresh = [x for x in cur["labels"] if x not in prev["labels"]]
    if fresh:
        lines.append(f"labels the graph gained: {', '.join(fresh)}")
    if not cur["feasible"]:
        lines.append(f"still no plan: {cur['reason']}")
        return "\n".join(lines)
    if not prev["feasible"]:
        lines.append(f"the plan is feasible now (before: {prev['reason']}); labels covered: "
                     f"{', '.join(covered)}")
    elif covered:
        lines.append(f"labels newly covered: {', '.join(covered)}")
    for t in new:
        lines.append(f"the plan takes {cur['frames'].get(t, 0):,} frames from {t}")
    others = {t: (prev["frames"].get(t, 0), cur["frames"].get(t, 0)) for t in cur["takes"]
              if t not in new and prev["frames"].get(t, 0) != cur["frames"].get(t, 0)}
    for t, (a, b) in others.items():
        lines.append(f"  {t}: {a:,} -> {b:,} frames")
    if prev["feasible"]:
        delta = cur["cost"] - prev["cost"]
        c = cur["currency"]
        verdict = (f"{c}{-delta:,.0f} saved" if delta < 0 else
                   f"{c}{delta:,.0f} spent" if delta > 0 else "no change in cost")
        lines.append(f"cost {c}{prev['cost']:,.0f} -> {c}{cur['cost']:,.0f}: {verdict}")
    return "\n".join(lines)


def update_library(folder: str | os.PathLike[str], graph: MotionGraph, labels: Sequence[str],
                   plan: Plan | None, *, reason: str | None = None) -> dict[str, Any]:
    """Record this planning run in the library ``folder`` and say what changed.

    Parameters
    ----------
    folder : path
        The library (created if absent).
    graph : MotionGraph
        The graph planned on (all takes so far).
    labels : sequence of str
        The asked labels.
    plan : Plan or None
        The plan found, or None when there is none (``reason`` says why).

    Returns
    -------
    dict
        ``{"runs": n, "report": text, "entry": {...}}`` (``plan.json``'s ``library`` field).
    """
    lib = Path(folder)
    runs = _history(lib)
    cur = _entry(graph, labels, plan, reason)
    report = _report(runs[-1] if runs else None, cur)
    runs.append({**cur, "report": report})
    lib.mkdir(parents=True, exist_ok=True)
    write_json(lib / "plans.json", {"format": LIBRARY_FORMAT, "version": 1, "runs": runs})
    return {"runs": len(runs), "report": report, "entry": cur}
