"""``fvvgraph demo``: the whole pipeline on real sample data, fetched through pip and cached.

Each step is a module of this package with a ``step(out, context, progress)`` function returning
a JSON-ready summary of what it wrote, and a ``section(summary)`` function returning its part of
the report, a :class:`~fvvgraph.demo.summary.Section` (a sentence, tables, pictures, links).
:func:`run_demo` runs the steps in the data flow's order (:func:`_steps`, one line a step) and
writes ``summary.json`` and ``summary.md`` beside their outputs. Steps never print: the CLI
reports.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Any

from fvvgraph._io import atomic_write_text, write_json
from fvvgraph.demo.summary import PICTURES, Section, facts, summary_markdown

__all__ = ["run_demo"]

log = logging.getLogger(__name__)

ProgressFactory = Callable[[str, int | None], AbstractContextManager[Callable[[int], None]]]


def _ignore(n: int = 1) -> None:
    """A progress callback that draws nothing."""


def _no_progress(
    description: str, total: int | None
) -> AbstractContextManager[Callable[[int], None]]:
    from contextlib import nullcontext

    return nullcontext(_ignore)


Step = Callable[..., dict[str, Any]]
SectionOf = Callable[[dict[str, Any]], Section]


def _steps() -> Iterator[tuple[str, Step, SectionOf] | tuple[str, Step]]:
    """Each step's name, its function and its report section (a step without one is shown by
    :func:`_plain_section`)."""
    from fvvgraph.demo import (
        evaluate,
        export,
        graph,
        meshes,
        mocap,
        onset,
        plan,
        pose2d,
        pose2sim,
        preview,
    )

    yield "mocap", mocap.step, mocap.section
    yield "pose2sim", pose2sim.step, pose2sim.section
    yield "pose2d", pose2d.step, pose2d.section
    yield "graph", graph.step, graph.section
    yield "plan", plan.step, plan.section
    yield "onset", onset.step, onset.section
    yield "meshes", meshes.step, meshes.section
    yield "preview", preview.step, preview.section
    yield "export", export.step, export.section
    yield "evaluate", evaluate.step, evaluate.section


def _plain_section(name: str, result: dict[str, Any]) -> Section:
    """A step's summary as a report section: its files linked (pictures shown), the rest a
    table."""
    paths = {k: v for k, v in result.items() if isinstance(v, str) and Path(v).is_file()}
    return Section(
        name,
        tables=[facts({k: v for k, v in result.items() if k not in paths})],
        pictures=[(k, v) for k, v in paths.items() if Path(v).suffix.lower() in PICTURES],
        files=[(k, v) for k, v in paths.items() if Path(v).suffix.lower() not in PICTURES])


def run_demo(out: str | Path, *, progress: ProgressFactory | None = None,
             on_step: Callable[[str, dict[str, Any]], None] | None = None) -> dict[str, Any]:
    """Run every demo step into ``out`` and return the combined summary.

    Parameters
    ----------
    out : path
        Output folder (created).
    progress : callable, optional
        ``progress(description, total)`` returning a context manager that yields an
        ``advance(n)`` callback (the CLI passes tqdm bars).
    on_step : callable, optional
        Called with each step's name and summary as soon as it finishes.
    """
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    make_progress = progress or _no_progress
    summary: dict[str, Any] = {}
    context: dict[str, Any] = {}
    sections: list[tuple[str, Section, float | None]] = []
    for name, step, *section_of in _steps():
        started = time.perf_counter()
        result = step(root, context, make_progress)
        result["seconds"] = round(time.perf_counter() - started, 1)
        summary[name] = result
        section = section_of[0](result) if section_of else _plain_section(name, result)
        sections.append((name, section, result["seconds"]))
        write_json(root / "summary.json", {"format": "fvvgraph.demo_summary", "version": 1,
                                           "steps": summary})
        atomic_write_text(root / "summary.md", summary_markdown(sections, root))
        if on_step is not None:
            on_step(name, result)
    return summary
