"""Match points as plain columns for the graph builder, read with the detector's reader.

:func:`fvvgraph.detector.matchfile.read_matches` reads and checks ``matches.json`` v1; this module
turns its ``MatchSet`` into a :class:`MatchTable` (the graph's :class:`ClipInfo` plus arrays), so
the builder's core stays independent of the detector's classes. Frames are checked against the
clips by the builder.
"""

from __future__ import annotations

import json
import logging
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.graph.model import ClipInfo

__all__ = ["MatchTable", "matchset_table", "read_matches_table", "take_of_source"]

log = logging.getLogger(__name__)

# Clip.slice writes sources as "<take source>[start:stop]"
_SLICED = re.compile(r"^(?P<take>.*)\[(?P<start>\d+):(?P<stop>\d+)\]$")


@dataclass(frozen=True, eq=False)
class MatchTable:
    """Match points as columns (see :func:`fvvgraph.graph.build.build_graph_arrays`)."""

    clips: tuple[ClipInfo, ...]
    a: np.ndarray
    i: np.ndarray
    b: np.ndarray
    j: np.ndarray
    score: np.ndarray
    yaw: np.ndarray
    offset_x: np.ndarray
    offset_z: np.ndarray
    parameters: Mapping[str, Any] = field(default_factory=dict)
    source: str = "matches"


def take_of_source(source: str) -> tuple[str, int]:
    """``("test", 120)`` for a clip source ``".../test.bvh[120:300]"``; ``("", 0)`` if unsliced."""
    m = _SLICED.match(source)
    if not m:
        return "", 0
    return Path(m.group("take")).stem, int(m.group("start"))


def _take(path: str | None) -> tuple[str, int]:
    """The take a saved clip was sliced from and where, from its ``.npz`` meta (``("", 0)`` if
    it was not sliced or cannot be read: the budget then counts the clip as a take)."""
    if not path or not path.lower().endswith(".npz"):
        return "", 0
    try:
        with np.load(path, allow_pickle=False) as data:  # reads only the 'meta' member
            meta = json.loads(str(data["meta"]))
    except (OSError, KeyError, ValueError) as exc:
        log.debug("%s: no take information (%s)", path, exc)
        return "", 0
    return take_of_source(str(meta.get("source", "")))


def matchset_table(matchset: Any, source: str = "matches",
                   clips: Sequence[Clip] | None = None) -> MatchTable:
    """Columns of a detector ``MatchSet`` (anything with ``clips``, ``matches``, ``parameters``).

    ``clips`` (the :class:`~fvvgraph.clip.Clip` objects matched, same order) supply the take each
    was cut from when the match set has no files to read it from.
    """
    by_name = {c.name: c for c in clips or ()}
    infos = []
    for c in matchset.clips:
        if c.name in by_name:
            take, start = take_of_source(by_name[c.name].source)
        else:
            take, start = _take(c.path)
        infos.append(ClipInfo(c.name, c.frames, c.fps, tuple(c.labels), c.path or "",
                              int(c.joints), str(c.layout), take, start))
    cols = matchset.matches
    arrays = {k: np.asarray(cols[k]) for k in
              ("a", "i", "b", "j", "score", "yaw", "offset_x", "offset_z")}
    return MatchTable(tuple(infos), **arrays, parameters=dict(matchset.parameters),
                      source=source)


def read_matches_table(path: str | os.PathLike[str]) -> MatchTable:
    """Read ``matches.json`` (format ``fvvgraph.matches`` v1) into a :class:`MatchTable`."""
    from fvvgraph.detector.matchfile import read_matches

    return matchset_table(read_matches(path), str(path))
