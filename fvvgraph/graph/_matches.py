"""Match points as plain columns for the graph builder, read with the detector's reader.

:func:`fvvgraph.io.matchfile.read_matches` reads and checks ``matches.json`` v1; this module
turns its ``MatchSet`` into a :class:`MatchTable` (the graph's :class:`ClipInfo` plus arrays), so
the builder's core stays independent of the detector's classes. Frames are checked against the
clips by the builder.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fvvgraph.errors import InputError
from fvvgraph.graph.model import ClipInfo

__all__ = ["MATCH_COLUMNS", "MatchTable", "matchset_table", "read_matches_table"]

#: The columns of a match table: clip and frame of each side, score, floor transform.
MATCH_COLUMNS = ("a", "i", "b", "j", "score", "yaw", "offset_x", "offset_z")
_INTEGER = ("a", "i", "b", "j")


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

    def __len__(self) -> int:
        return int(np.asarray(self.a).shape[0])

    def columns(self) -> dict[str, np.ndarray]:
        """The match columns by name (:data:`MATCH_COLUMNS`)."""
        return {k: getattr(self, k) for k in MATCH_COLUMNS}

    def with_columns(self, **columns: np.ndarray) -> MatchTable:
        """This table with some columns replaced."""
        return MatchTable(self.clips, **{**self.columns(), **columns},
                          parameters=self.parameters, source=self.source)

    def select(self, keep: np.ndarray) -> MatchTable:
        """The match points where ``keep`` (a boolean mask or indices)."""
        return self.with_columns(**{k: v[keep] for k, v in self.columns().items()})

    def checked(self) -> MatchTable:
        """The columns as int64 / float64, checked: one flat entry per match point, integral
        clip and frame indices inside the clip table and the clips, finite numbers, no frame
        matched with itself, no negative score. Raises naming the source, column and entry."""
        n = None
        out = {}
        for name in MATCH_COLUMNS:
            out[name] = _column(getattr(self, name), name, n, self.source,
                                integer=name in _INTEGER)
            n = out[name].shape[0]
        frames = np.array([c.frames for c in self.clips], dtype=np.int64)
        _check_frames(out["a"], out["i"], frames, self.clips, "a", "i", self.source)
        _check_frames(out["b"], out["j"], frames, self.clips, "b", "j", self.source)
        same = np.flatnonzero((out["a"] == out["b"]) & (out["i"] == out["j"]))
        if same.size:
            k = same[0]
            raise InputError(f"{self.source}: 'matches'[{k}]: clip "
                             f"'{self.clips[out['a'][k]].name}' matched with itself at the same "
                             f"frame {out['i'][k]}")
        bad = np.flatnonzero(out["score"] < 0)
        if bad.size:
            raise InputError(f"{self.source}: 'matches.score'[{bad[0]}] must be >= 0, got "
                             f"{out['score'][bad[0]]}")
        return self.with_columns(**out)


def matchset_table(matchset: Any, source: str = "matches") -> MatchTable:
    """Columns of a detector ``MatchSet`` (anything with ``clips``, ``matches``, ``parameters``).

    Each clip's take and place in it come from the match set (``take``, ``take_start``, which
    the detector copies from :class:`~fvvgraph.clip.Clip`); a clip with no take is its own.
    """
    infos = [ClipInfo(c.name, c.frames, c.fps, tuple(c.labels), c.path or "", int(c.joints),
                      str(c.layout), c.take or "", int(c.take_start or 0),
                      getattr(c, "units", ""), getattr(c, "units_note", ""))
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


def _column(values: Any, name: str, n: int | None, source: str, *, integer: bool) -> np.ndarray:
    arr = np.asarray(values)
    if arr.ndim != 1:
        raise InputError(f"{source}: 'matches.{name}' must be a flat list, got shape {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise InputError(f"{source}: 'matches.{name}' has {arr.shape[0]} entries, expected {n} "
                         "(one per match point, like 'matches.a')")
    if integer:
        integral = arr.dtype.kind == "f" and bool(np.all(np.isfinite(arr) & (arr == np.round(arr))))
        if arr.size and arr.dtype.kind not in "iu" and not integral:
            raise InputError(f"{source}: 'matches.{name}' must hold integers, got {arr.dtype}")
        return arr.astype(np.int64)
    out = arr.astype(np.float64)
    bad = np.flatnonzero(~np.isfinite(out))
    if bad.size:
        raise InputError(f"{source}: 'matches.{name}'[{bad[0]}] must be a finite number, "
                         f"got {out[bad[0]]}")
    return out


def _check_frames(clip_idx: np.ndarray, frame: np.ndarray, frames: np.ndarray,
                  clips: Sequence[ClipInfo], cname: str, fname: str, source: str) -> None:
    bad = np.flatnonzero((clip_idx < 0) | (clip_idx >= len(clips)))
    if bad.size:
        raise InputError(f"{source}: 'matches.{cname}'[{bad[0]}] refers to clip "
                         f"{clip_idx[bad[0]]}, but there are {len(clips)} clips "
                         f"(0..{len(clips) - 1})")
    bad = np.flatnonzero((frame < 0) | (frame >= frames[clip_idx]))
    if bad.size:
        k = bad[0]
        clip = clips[clip_idx[k]]
        raise InputError(f"{source}: 'matches.{fname}'[{k}]: frame {frame[k]} is outside clip "
                         f"'{clip.name}' (frames 0..{clip.frames - 1})")
