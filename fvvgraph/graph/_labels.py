"""Clip labels for the graph, with :mod:`fvvgraph.labels` (``labels.toml``) doing the reading.

Precedence for each clip: what a ``labels.toml`` (or mapping) names for it — exact entry, then
matching patterns — then the labels the matches file gave, then
:func:`fvvgraph.labels.default_label` of its name (``walk_03`` → ``walk``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

from fvvgraph.errors import InputError
from fvvgraph.graph.model import ClipInfo
from fvvgraph.labels import LabelTable, default_label, read_labels

__all__ = ["apply_labels"]


def apply_labels(clips: Sequence[ClipInfo], labels: Any = None) -> tuple[ClipInfo, ...]:
    """Give every clip its labels (see the module docstring).

    ``labels`` is None, a ``labels.toml`` path, a :class:`~fvvgraph.labels.LabelTable` or a
    mapping ``{clip name: [labels]}``. An exact entry naming a clip the matches lack is an error
    (a typo would otherwise do nothing).
    """
    if labels is None:
        table = LabelTable()
    elif isinstance(labels, LabelTable):
        table = labels
    elif isinstance(labels, str | os.PathLike):
        table = read_labels(labels)
    elif isinstance(labels, Mapping):
        table = LabelTable(clips={str(k): tuple([v] if isinstance(v, str) else v)
                                  for k, v in labels.items()})
    else:
        raise InputError(f"labels must be a labels.toml path, a LabelTable or a mapping, got "
                         f"{type(labels).__name__}")
    names = {c.name for c in clips}
    missing = sorted(set(table.clips) - names)
    if missing:
        where = table.source or "labels"
        raise InputError(f"{where}: [clips] names clip(s) {missing} that the matches do not have; "
                         f"clips are {sorted(names)[:10]}")
    return tuple(replace(c, labels=table.explicit_labels(c.name) or c.labels
                         or (default_label(c.name),)) for c in clips)
