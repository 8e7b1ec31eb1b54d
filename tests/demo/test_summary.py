"""The demo's ``summary.md``: a section per step, tables, pictures shown and files linked, every
path relative to the report."""

from __future__ import annotations

import re
from pathlib import Path

from fvvgraph.demo import _plain_section
from fvvgraph.demo.summary import Section, Table, facts, summary_markdown


def _links(markdown: str) -> list[str]:
    return re.findall(r"\]\(([^)#]+)\)", markdown)


def test_a_section_shows_its_tables_pictures_and_files_relative_to_the_report(
        tmp_path: Path) -> None:
    (tmp_path / "step").mkdir()
    picture = tmp_path / "step" / "graph.png"
    video = tmp_path / "step" / "walk.mp4"
    data = tmp_path / "step" / "graph.json"
    for path in (picture, video, data):
        path.write_bytes(b"x")
    section = Section("The graph", "Built | pruned.",
                      tables=[Table(("label", "frames", "share"),
                                    [("walk", 1234, 0.25), ("stop", None, True)])],
                      pictures=[("the graph", picture), ("the walk", video)],
                      files=[("graph", str(data))])

    text = summary_markdown([("graph", section, 2.5)], tmp_path)

    assert "| graph | [The graph](#the-graph) | 2.5 |" in text
    assert "## The graph\n\nBuilt | pruned.\n" in text
    assert "| label | frames | share |\n|---|---|---|\n| walk | 1,234 | 0.25 |\n" in text
    assert "| stop | – | yes |" in text
    assert "![the graph](step/graph.png)" in text
    assert "[the walk](step/walk.mp4)" in text and "![the walk]" not in text
    assert "- graph: [step/graph.json](step/graph.json)" in text
    assert all((tmp_path / link).is_file() for link in _links(text))
    assert "```" not in text


def test_cells_keep_the_table_whole() -> None:
    text = summary_markdown([("s", Section("S", tables=[Table(("a",), [("x | y\nz",)])]),
                              None)], ".")

    assert "| x \\| y<br>z |" in text and "| s | [S](#s) | – |" in text


def test_facts_flatten_nested_values() -> None:
    table = facts({"nodes": 3, "cost": {"total": 5.0, "currency": "£"}, "labels": ["a", "b"]})

    assert list(table.rows) == [("nodes", 3), ("cost / total", 5.0), ("cost / currency", "£"),
                                ("labels", ["a", "b"])]


def test_a_step_without_a_section_is_a_table_of_its_summary(tmp_path: Path) -> None:
    picture = tmp_path / "heat.png"
    picture.write_bytes(b"x")

    section = _plain_section("extra", {"frames": 10, "picture": str(picture),
                                       "missing": str(tmp_path / "gone.json")})
    text = summary_markdown([("extra", section, 1.0)], tmp_path)

    assert "| frames | 10 |" in text and "![picture](heat.png)" in text
    assert f"| missing | {tmp_path / 'gone.json'} |" in text

