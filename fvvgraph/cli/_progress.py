"""Progress bars for the CLI: drawn on a terminal, silent otherwise (the library never draws)."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["progress_callback"]


def _ignore(n: int = 1) -> None:
    """The progress callback off a terminal: nothing to draw."""


@contextmanager
def progress_callback(
    description: str, total: int | None = None
) -> Iterator[Callable[[int], None]]:
    """Yield ``advance(n)`` that moves a tqdm bar by ``n`` steps (a no-op off a terminal).

    Library functions accept ``progress: Callable[[int], None] | None`` and call it with the
    number of steps just finished.
    """
    if not sys.stderr.isatty():
        yield _ignore
        return
    from tqdm import tqdm

    with tqdm(total=total, desc=description, unit="", leave=False, file=sys.stderr) as bar:
        yield bar.update
