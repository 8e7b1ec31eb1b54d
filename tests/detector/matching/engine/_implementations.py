"""Serving the engine one implementation of its kernels or the other, in a test."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest


def serve(implementation: str, request: pytest.FixtureRequest,
          monkeypatch: pytest.MonkeyPatch) -> dict[str, Callable[..., Any]]:
    """Make the engine run on ``implementation`` ("numba" or "C") of its kernels while the test
    runs (:data:`~fvvgraph.detector.matching.engine.kernel.AHEAD_OF_TIME`): the kernels, by
    name."""
    pytest.importorskip("numba")
    from fvvgraph.detector.matching.engine import _compile, kernel, search

    # Done first, so that no warm-up changes the table during the test.
    search.warm_up(["complete", "masked"])
    names = [*kernel.PART_KERNELS["complete"], *kernel.PART_KERNELS["masked"]]
    if implementation == "C":
        table = {name: request.getfixturevalue("c_kernels")[name] for name in names}
        for name, fn in table.items():
            monkeypatch.setitem(kernel.AHEAD_OF_TIME, name, fn)
    else:
        table = {name: _compile.kernel(name) for name in names}
        for name in names:
            monkeypatch.delitem(kernel.AHEAD_OF_TIME, name, raising=False)
    return table
