"""Headless GL for the player tests: one EGL context per session, small framebuffers.

No GL driver is a failure with the reason, never a silent skip: CI installs Mesa's EGL.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))  # the _figures helper module beside this file


@pytest.fixture(scope="session")
def gl_context() -> Iterator[object]:
    from fvvgraph.errors import GLUnavailableError
    from fvvgraph.player.context import create_context

    try:
        ctx = create_context()
    except GLUnavailableError as exc:
        pytest.fail(f"headless OpenGL is required for the player tests: {exc}")
    yield ctx
    ctx.release()


@pytest.fixture
def renderer(gl_context: object) -> Iterator[object]:
    from fvvgraph.player.renderer import Renderer

    with Renderer(gl_context, (240, 180)) as r:  # type: ignore[arg-type]
        yield r
