"""The on-set verdict on the real takes: a take that brings a missing label says so, one that
joins nothing says it adds nothing, and the JSON and the picture come with the text."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from fvvgraph.detector.segment import segment_take
from fvvgraph.graph.verdict import add_take, draw_verdict
from fvvgraph.io.mocap import read_bvh

pytestmark = [pytest.mark.slow]

LABELS = ["stand", "start", "walk", "turn", "stop"]
#: Long enough for the exact plan of these takes on a loaded machine, so the figures compared
#: across adds are optima, not whatever a heuristic reached in time.
TIME_LIMIT = 300.0


@pytest.fixture(scope="module")
def take_clips(mocap_takes: list[Path]) -> list[list]:
    return [segment_take(read_bvh(path)) for path in mocap_takes[:2]]


def test_a_take_that_brings_a_missing_label_says_so(tmp_path: Path,
                                                    take_clips: list[list]) -> None:
    first = take_clips[0]
    without_turns = [c for c in first if "turn" not in c.labels]
    turns = [c for c in first if "turn" in c.labels]
    verdict, _, plan = add_take(tmp_path / "lib", without_turns, LABELS, time_limit=TIME_LIMIT)
    assert plan is None and not verdict.after.feasible
    assert "no 'turn' in the graph: shoot a turn" in verdict.instructions
    assert "turn" not in verdict.labels_new

    verdict, graph, plan = add_take(tmp_path / "lib", turns, LABELS, time_limit=TIME_LIMIT)
    assert verdict.labels_new == ("turn",)
    assert plan is not None and verdict.after.feasible
    assert verdict.before is not None and not verdict.before.feasible
    assert verdict.transitions and all(t.jump_mm is not None and t.jump_mm <= 40.0
                                       for t in verdict.transitions)
    assert all("turn" in (t.source_label, t.target_label) for t in verdict.transitions)
    assert verdict.instructions == ()
    text = verdict.format()
    assert "labels newly covered: turn" in text and "nothing missing" in text
    picture = draw_verdict(verdict, graph, plan, tmp_path / "verdict.png")
    assert picture.stat().st_size > 10_000


def test_a_take_that_joins_nothing_adds_nothing(tmp_path: Path, take_clips: list[list],
                                                mocap_takes: list[Path]) -> None:
    add_take(tmp_path / "lib", take_clips[0], LABELS, time_limit=TIME_LIMIT)
    out = subprocess.run(
        [sys.executable, "-m", "fvvgraph", "onset", str(mocap_takes[1]), "--library",
         str(tmp_path / "lib"), "--labels", *LABELS, "--time-limit", str(TIME_LIMIT),
         "--json", str(tmp_path / "v.json"), "--picture", str(tmp_path / "v.png")],
        capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
    doc = json.loads((tmp_path / "v.json").read_text())
    assert doc["format"] == "fvvgraph.verdict" and doc["takes"] == ["test2"]
    # At the 40 mm limit the second take's best cut into the first (43 mm) is refused, so it
    # joins nothing and changes nothing the plan takes.
    assert doc["adds_nothing"] is True and doc["transitions"] == []
    assert doc["after"]["frames_by_take"] == {**doc["before"]["frames_by_take"], "test2": 0}
    assert "it adds nothing" in out.stdout
    assert any("take test2 joins the graph nowhere" in x for x in doc["instructions"])
    assert (tmp_path / "v.png").stat().st_size > 10_000
