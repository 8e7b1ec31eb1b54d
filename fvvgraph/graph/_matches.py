"""Match points as plain columns for the graph builder, read with the detector's reader.

:func:`fvvgraph.io.matchfile.read_matches` reads and checks ``matches.json`` v1; this module
turns its ``MatchSet`` into a :class:`MatchTable` (the graph's :class:`ClipInfo` plus arrays), so
the builder's core stays independent of the detector's classes. Frames are checked against the
clips by the builder.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fvvgraph.graph.model import ClipInfo

__all__ = ["MatchTable", "matchset_table", "read_matches_table"]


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


def matchset_table(matchset: Any, source: str = "matches") -> MatchTable:
    """Columns of a detector ``MatchSet`` (anything with ``clips``, ``matches``, ``parameters``).

    Each clip's take and place in it come from the match set (``take``, ``take_start``, which
    the detector copies from :class:`~fvvgraph.clip.Clip`); a clip with no take is its own.
    """
    infos = [ClipInfo(c.name, c.frames, c.fps, tuple(c.labels), c.path or "", int(c.joints),
                      str(c.layout), c.take or "", int(c.take_start or 0))
             for c in matchset.clips]
    cols = matchset.matches
    arrays = {k: np.asarray(cols[k]) for k in
              ("a", "i", "b", "j", "score", "yaw", "offset_x", "offset_z")}
    return MatchTable(tuple(infos), **arrays, parameters=dict(matchset.parameters),
                      source=source)


def read_matches_table(path: str | os.PathLike[str]) -> MatchTable:
    """Read ``matches.json`` (format ``fvvgraph.matches`` v1) into a :class:`MatchTable`."""
    from fvvgraph.io.matchfile import read_matches

    return matchset_table(read_matches(path), str(path))
