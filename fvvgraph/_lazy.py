"""Lazy public names for packages: ``import fvvgraph.x`` stays cheap until a name is used."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(
    package: str, table: Mapping[str, str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """Module-level ``__getattr__`` and ``__dir__`` for ``package``.

    ``table`` maps each public name to the module defining it, absolute (``"fvvgraph.graph.io"``)
    or relative to the package (``"io"``); the module is imported on first use of the name.
    """

    def module_of(name: str) -> str:
        module = table[name]
        return module if module.startswith("fvvgraph.") else f"{package}.{module}"

    def __getattr__(name: str) -> Any:
        if name in table:
            return getattr(importlib.import_module(module_of(name)), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(table)

    return __getattr__, __dir__
