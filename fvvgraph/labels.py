"""Designer-facing labels of clips and takes, from ``labels.toml`` (layout in ``docs/formats.md``).

::

    [clips]                      # by exact name
    walk_01 = ["walk"]
    start_02 = ["start", "walk"]

    [patterns]                   # by shell-style pattern (fnmatch, case-sensitive)
    "stop*" = ["stop"]

A clip's labels are those of its exact entry followed by those of every pattern it matches, in
file order, without repeats. A clip the file does not label gets :func:`default_label` of its
name (``walk_03`` → ``walk``).
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from fnmatch import fnmatchcase
from pathlib import Path
from types import MappingProxyType
from typing import Any

from fvvgraph._io import read_toml
from fvvgraph.errors import input_error

__all__ = ["LabelTable", "default_label", "read_labels"]

_SECTIONS = ("clips", "patterns")
# a slice suffix "[40:62]" (Clip.slice names), then trailing separators and digits
_SLICE = re.compile(r"\[\d*:\d*\]$")
# (each digit run is bounded by separators, so the match cannot backtrack exponentially)
_TRAILING_NUMBER = re.compile(r"[\s_.\-]*\d+(?:[\s_.\-]+\d+)*$")


def default_label(name: str) -> str:
    """A clip's label when none is given: its name without a trailing number and separators.

    ``walk_03`` → ``walk``, ``turn-left-2`` → ``turn-left``, ``walk_01[40:62]`` → ``walk``.
    A name that is only digits is kept as it is.
    """
    base = _SLICE.sub("", name.strip())
    stripped = _TRAILING_NUMBER.sub("", base).rstrip(" _.-")
    return stripped or name.strip()


@dataclass(frozen=True)
class LabelTable:
    """Labels by exact clip name and by pattern.

    Parameters
    ----------
    clips : mapping of str to tuple of str
        Labels of the clip (or take) with exactly that name.
    patterns : tuple of (pattern, labels)
        ``fnmatch`` patterns (case-sensitive), in file order, and their labels.
    source : str
        The file read, for messages (empty for a table built in code).
    """

    clips: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    patterns: tuple[tuple[str, tuple[str, ...]], ...] = ()
    source: str = ""

    def __post_init__(self) -> None:
        clips = {str(k): tuple(str(v) for v in vs) for k, vs in dict(self.clips).items()}
        patterns = tuple((str(p), tuple(str(v) for v in vs)) for p, vs in self.patterns)
        object.__setattr__(self, "clips", MappingProxyType(clips))
        object.__setattr__(self, "patterns", patterns)

    def __bool__(self) -> bool:
        return bool(self.clips or self.patterns)

    def explicit_labels(self, name: str) -> tuple[str, ...]:
        """Labels the table gives ``name`` (exact entry, then matching patterns); may be empty."""
        labels = list(self.clips.get(name, ()))
        for pattern, extra in self.patterns:
            if fnmatchcase(name, pattern):
                labels.extend(extra)
        return tuple(dict.fromkeys(labels))

    def labels_for(self, name: str) -> tuple[str, ...]:
        """Labels of the clip called ``name``; ``(default_label(name),)`` if the table has none."""
        return self.explicit_labels(name) or (default_label(name),)


def _labels(source: Path, section: str, key: str, value: Any) -> tuple[str, ...]:
    where = f"[{section}] {key!r}"
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) and v.strip() for v in value):
        raise input_error(
            source, f"must be a list of non-empty label strings, got {value!r}", field=where
        )
    return tuple(v.strip() for v in value)


def read_labels(path: str | os.PathLike[str]) -> LabelTable:
    """Read a ``labels.toml``.

    Raises
    ------
    InputError
        A missing or malformed file, an unknown section, or a value that is not a list of
        strings (naming the file, the section and the key).
    """
    p = Path(path)
    document = read_toml(p)
    unknown = sorted(set(document) - set(_SECTIONS))
    if unknown:
        raise input_error(
            p, f"unknown section(s) {unknown}; expected {['[' + s + ']' for s in _SECTIONS]}"
        )
    tables: dict[str, dict[str, tuple[str, ...]]] = {}
    for section in _SECTIONS:
        table = document.get(section, {})
        if not isinstance(table, dict):
            raise input_error(p, f"[{section}] must be a table of name = [labels], got {table!r}")
        tables[section] = {key: _labels(p, section, key, v) for key, v in table.items()}
    return LabelTable(
        clips=tables["clips"], patterns=tuple(tables["patterns"].items()), source=str(p)
    )
