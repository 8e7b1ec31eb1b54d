"""``summary.md``: the demo's results as a report a person reads, a section per step.

A step says what its section shows with one :class:`Section` (a sentence, tables, pictures and
links, paths as the step wrote them); :func:`summary_markdown` lays the sections out with paths
relative to the demo's folder, so the report opens in any Markdown viewer beside its files.
A step that gives no section is shown as a table of what its summary holds (:func:`facts`).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fvvgraph._io import relative_posix

__all__ = ["Section", "Table", "facts", "summary_markdown"]

#: File endings shown as pictures in the report (others are links).
PICTURES = (".png", ".jpg", ".jpeg", ".svg", ".gif")


@dataclass(frozen=True)
class Table:
    """A table of the report: a header and rows of cells (any value; floats as given)."""

    header: Sequence[str]
    rows: Sequence[Sequence[Any]]


@dataclass(frozen=True)
class Section:
    """One step's part of ``summary.md``.

    Parameters
    ----------
    title : str
        The section's heading.
    text : str
        What the step did and what to look at, a sentence or two (Markdown).
    tables : sequence of Table
    pictures : sequence of (caption, path)
        Shown in the report (images) or linked (anything else, a video say).
    files : sequence of (what, path)
        What else the step wrote that a reader may open, linked.
    """

    title: str
    text: str = ""
    tables: Sequence[Table] = ()
    pictures: Sequence[tuple[str, str | os.PathLike[str]]] = ()
    files: Sequence[tuple[str, str | os.PathLike[str]]] = ()


def facts(values: Mapping[str, Any], header: tuple[str, str] = ("", "")) -> Table:
    """A two-column table of ``values``: one row per key, nested mappings as ``outer / inner``
    rows, lists joined with commas."""
    rows: list[tuple[str, Any]] = []

    def add(prefix: str, value: Any) -> None:
        if isinstance(value, Mapping):
            for key, inner in value.items():
                add(f"{prefix} / {key}" if prefix else str(key), inner)
        else:
            rows.append((prefix, value))

    add("", values)
    return Table(header, rows)


def _cell(value: Any) -> str:
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:,.4g}" if abs(value) < 1e4 else f"{value:,.0f}"
    if isinstance(value, int):
        return f"{value:,}"
    if isinstance(value, (list, tuple)):
        return ", ".join(_cell(v) for v in value)
    return str(value).replace("|", "\\|").replace("\n", "<br>")


def _table(table: Table) -> list[str]:
    header = [str(h) for h in table.header]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in table.rows]
    return [*lines, ""]


def _anchor(title: str) -> str:
    """The anchor a Markdown viewer gives a heading (lower case, spaces as dashes)."""
    kept = "".join(ch for ch in title.lower() if ch.isalnum() or ch in " -_")
    return kept.replace(" ", "-")


def _section(section: Section, root: Path) -> list[str]:
    lines = [f"## {section.title}", ""]
    if section.text:
        lines += [section.text, ""]
    for table in section.tables:
        lines += _table(table)
    for caption, path in section.pictures:
        link = relative_posix(path, root)
        if Path(link).suffix.lower() in PICTURES:
            lines += [f"![{caption}]({link})", "", f"*{caption}*", ""]
        else:
            lines += [f"[{caption}]({link})", ""]
    if section.files:
        lines += [f"- {what}: [{relative_posix(path, root)}]({relative_posix(path, root)})"
                  for what, path in section.files]
        lines.append("")
    return lines


def summary_markdown(sections: Iterable[tuple[str, Section, float | None]],
                     root: str | os.PathLike[str]) -> str:
    """``summary.md`` of the demo written into ``root``.

    Parameters
    ----------
    sections : iterable of (step, section, seconds)
        Each step's name, its section and how long it ran (None: not measured).
    root : path
        The demo's folder; every path is linked relative to it.
    """
    base = Path(root)
    listed = list(sections)
    lines = ["# fvvgraph demo", "",
             "The whole pipeline on real sample data; each section links the files its step "
             "wrote (all paths are relative to this file). `summary.json` holds the same "
             "figures for programs.", ""]
    lines += _table(Table(("step", "section", "seconds"),
                          [(name, f"[{s.title}](#{_anchor(s.title)})", seconds)
                           for name, s, seconds in listed]))
    for _, section, _ in listed:
        lines += _section(section, base)
    return "\n".join(lines).rstrip("\n") + "\n"
