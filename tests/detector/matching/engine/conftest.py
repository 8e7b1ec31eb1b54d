"""The C kernels, for the tests that hold them to numpy's reference."""

from __future__ import annotations

from types import ModuleType

import pytest


@pytest.fixture
def c_kernels() -> ModuleType:
    """The C extension (skipped where this process runs numpy's kernels: not installed, or
    ``FVVGRAPH_KERNELS=numpy``)."""
    from fvvgraph import _compiled

    ext = _compiled.extension()
    if ext is None:
        pytest.skip("the C extension is not in use here (numpy's kernels)")
    return ext
