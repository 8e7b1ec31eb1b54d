"""The engine's kernels in each of their implementations: numba's, and the same kernels in C
(``engine/_c``), which a machine with a C compiler runs."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from ._implementations import serve


@pytest.fixture(scope="session")
def c_kernels(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Callable[..., Any]]:
    """The C kernels, built once a session in a folder of their own."""
    from fvvgraph.detector.matching.engine import _aot
    from fvvgraph.detector.matching.engine.kernel import C_KERNELS

    if _aot._c_toolchain() is None:
        pytest.skip("this Python names no C compiler (sysconfig CC): no C kernels here")
    folder: Path = tmp_path_factory.mktemp("c-kernels") / "key"
    assert _aot.build(C_KERNELS, folder=folder) == (len(C_KERNELS), None)
    kernels = _aot.load(C_KERNELS, folder)
    assert sorted(kernels) == sorted(C_KERNELS)
    return kernels


@pytest.fixture(params=["numba", "C"])
def engine_kernels(request: pytest.FixtureRequest,
                   monkeypatch: pytest.MonkeyPatch) -> dict[str, Callable[..., Any]]:
    """Each implementation of the engine's kernels in turn, by name; the engine runs on it
    during the test."""
    return serve(request.param, request, monkeypatch)
