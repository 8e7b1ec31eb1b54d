"""The example of assert_graph_quality in a user's test suite runs and passes."""

from __future__ import annotations

import runpy
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "graph_quality_test.py"


def test_example_quality_test_passes(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("FVVGRAPH_GRAPH", str(tmp_path / "absent.json"))
    module = runpy.run_path(str(EXAMPLE))
    module["test_graph_quality"]()
    assert module["load_graph"]().labels == ("stand", "stop", "walk")
