"""Demo step: on set, the second sample take added to a library holding the first, and the
verdict a director reads seconds after it (text, JSON and one picture)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from fvvgraph._io import atomic_write_text, write_json
from fvvgraph.demo.summary import Section, Table

__all__ = ["section", "step"]


def step(out: Path, context: dict[str, Any], progress: Any) -> dict[str, Any]:
    from fvvgraph.demo.plan import LABELS, MAX_JUMP_MM
    from fvvgraph.graph.verdict import add_take, draw_verdict

    folder = out / "onset"
    library = folder / "library"
    if library.exists():  # a demo run again starts its library afresh
        import shutil

        shutil.rmtree(library)
    clips = context["mocap"].clips
    takes = list(dict.fromkeys(c.take or c.name for c in clips))
    results = []
    for k, take in enumerate(takes):
        with progress(f"on set: take {take}", None):
            verdict, graph, plan = add_take(
                library, [c for c in clips if (c.take or c.name) == take], LABELS,
                threshold=f"{MAX_JUMP_MM:g}mm", time_limit=120.0)
        stem = folder / f"verdict_{k + 1}_{take}"
        atomic_write_text(stem.with_suffix(".txt"), verdict.format() + "\n")
        write_json(stem.with_suffix(".json"), {"format": "fvvgraph.verdict", "version": 1,
                                               **json.loads(json.dumps(verdict.to_dict()))})
        draw_verdict(verdict, graph, plan, stem.with_suffix(".png"))
        results.append({"take": take, "text": str(stem.with_suffix(".txt")),
                        "picture": str(stem.with_suffix(".png")),
                        "labels_new": list(verdict.labels_new),
                        "transitions": len(verdict.transitions),
                        "plan": verdict.after.format(), "adds_nothing": verdict.adds_nothing,
                        "instructions": list(verdict.instructions)})
    return {"library": str(library), "verdicts": results,
            "last": (folder / f"verdict_{len(takes)}_{takes[-1]}.txt").read_text()}


def section(result: dict[str, Any]) -> Section:
    """The report's section of :func:`step`."""
    rows = [(v["take"], ", ".join(v["labels_new"]) or "–", v["transitions"], v["plan"],
             "; ".join(v["instructions"]) or "nothing")
            for v in result["verdicts"]]
    return Section(
        "On set: the verdict on each take",
        "The sample takes added to an on-set library one after the other, as if filmed that "
        "day: after each, what it brought and what is still missing (`fvvgraph onset`; "
        "docs/onset.md).",
        tables=[Table(("take", "labels newly covered", "transitions into the graph",
                       "plan after it", "still missing"), rows)],
        pictures=[(f"the verdict on take {v['take']}", v["picture"])
                  for v in result["verdicts"]],
        files=[(f"verdict on take {v['take']} (text)", v["text"]) for v in result["verdicts"]])
