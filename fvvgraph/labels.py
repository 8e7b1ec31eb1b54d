"""Designer-facing labels of clips and takes, from ``labels.toml`` (layout in ``docs/formats.md``).

::

    [clips]                      # by exact name
    walk_01 = ["walk"]
    start_02 = ["start", "walk"]

    [patterns]                   # by shell-style pattern (fnmatch, case-sensitive)
    "stop*" = ["stop"]

    [[ranges]]                   # a stretch of a take, for ``fvvgraph segment``
    take = "session_04"          # the take's name (its file stem)
    start = 12.5                 # seconds, half-open [start, stop); omitted: 0 / the end
    stop = 18.0
    labels = ["jump", "high"]

    [[ranges]]
    take = "session_04"
    start_frame = 600            # or frames of the take, half-open
    stop_frame = 720
    labels = ["dance"]

A clip's labels are those of its exact entry followed by those of every pattern it matches, in
file order, without repeats. A clip the file does not label gets :func:`default_label` of its
name (``walk_03`` → ``walk``). Ranges label frames of a take; :mod:`fvvgraph.detector.segment`
cuts them out as clips (the first label names the clip).
"""

from __future__ import annotations

import math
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

__all__ = ["LabelRange", "LabelTable", "default_label", "read_labels"]

_SECTIONS = ("clips", "patterns", "ranges")
_RANGE_KEYS = ("take", "labels", "start", "stop", "start_frame", "stop_frame")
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
class LabelRange:
    """Labels of frames ``[start, stop)`` of one take, in seconds or in frames.

    Parameters
    ----------
    take : str
        The take's name (a take file's stem).
    labels : tuple of str
        Free strings; the first names the clip cut from the range.
    start, stop : float or None
        Bounds in seconds (``unit='s'``) or frames (``unit='frames'``); None: the take's first
        frame / past its last.
    unit : {'s', 'frames'}
    where : str
        The entry, for messages (``"labels.toml: [[ranges]] 3"``).
    """

    take: str
    labels: tuple[str, ...]
    start: float | None = None
    stop: float | None = None
    unit: str = "s"
    where: str = "[[ranges]]"

    def __post_init__(self) -> None:
        if self.unit not in ("s", "frames"):
            raise input_error(self.where, f"unit must be 's' or 'frames', got {self.unit!r}")
        if not self.labels:
            raise input_error(self.where, "needs at least one label")
        if self.start is not None and self.stop is not None and not self.start < self.stop:
            raise input_error(self.where, f"start {self.start} must come before stop {self.stop} "
                              "(ranges are half-open)")

    def frames(self, fps: float, n_frames: int) -> tuple[int, int]:
        """The range as frames ``[start, stop)`` of a take of ``n_frames`` at ``fps``.

        A frame at time ``k / fps`` is in the range if ``start <= k / fps < stop`` (to a
        millionth of a frame). Raises :class:`InputError` (naming the entry) when the range
        leaves the take or holds no frame.
        """
        def to_frame(value: float | None, default: int) -> int:
            if value is None:
                return default
            if self.unit == "frames":
                return int(value)
            return math.ceil(value * fps - 1e-6)

        start, stop = to_frame(self.start, 0), to_frame(self.stop, n_frames)
        unit = "s" if self.unit == "s" else " frames"
        if stop > n_frames or start < 0:
            raise input_error(self.where, f"[{self.start}, {self.stop}){unit} leaves take "
                              f"'{self.take}' ({n_frames} frames, {n_frames / fps:g} s at "
                              f"{fps:g} fps)")
        if start >= stop:
            raise input_error(self.where, f"[{self.start}, {self.stop}){unit} holds no frame of "
                              f"take '{self.take}' at {fps:g} fps")
        return start, stop


@dataclass(frozen=True)
class LabelTable:
    """Labels by exact clip name and by pattern.

    Parameters
    ----------
    clips : mapping of str to tuple of str
        Labels of the clip (or take) with exactly that name.
    patterns : tuple of (pattern, labels)
        ``fnmatch`` patterns (case-sensitive), in file order, and their labels.
    ranges : tuple of LabelRange
        Labelled stretches of takes, in file order.
    source : str
        The file read, for messages (empty for a table built in code).
    """

    clips: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    patterns: tuple[tuple[str, tuple[str, ...]], ...] = ()
    source: str = ""
    ranges: tuple[LabelRange, ...] = ()

    def __post_init__(self) -> None:
        clips = {str(k): tuple(str(v) for v in vs) for k, vs in dict(self.clips).items()}
        patterns = tuple((str(p), tuple(str(v) for v in vs)) for p, vs in self.patterns)
        object.__setattr__(self, "clips", MappingProxyType(clips))
        object.__setattr__(self, "patterns", patterns)
        object.__setattr__(self, "ranges", tuple(self.ranges))

    def __bool__(self) -> bool:
        return bool(self.clips or self.patterns or self.ranges)

    def ranges_for(self, take: str) -> tuple[LabelRange, ...]:
        """The ranges of take ``take``, in file order."""
        return tuple(r for r in self.ranges if r.take == take)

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


def _labels(source: Path, where: str, value: Any) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) and v.strip() for v in value):
        raise input_error(
            source, f"must be a list of non-empty label strings, got {value!r}", field=where
        )
    return tuple(v.strip() for v in value)


def _bound(where: str, entry: dict[str, Any], key: str) -> float | None:
    value = entry.get(key)
    if value is None:
        return None
    frames = key.endswith("_frame")
    ok = (type(value) is int and 0 <= value < 2**53) if frames else (
        type(value) in (int, float) and math.isfinite(value) and 0 <= value < 1e9)
    if not ok:
        expected = "an integer frame >= 0" if frames else "a number of seconds >= 0"
        raise input_error(where, f"{key!r} must be {expected}, got {value!r}")
    return float(value)


def _range(source: Path, k: int, entry: Any) -> LabelRange:
    where = f"{source}: [[ranges]] {k + 1}"
    if not isinstance(entry, dict):
        raise input_error(where, f"must be a table with take, labels and bounds, got {entry!r}")
    unknown = sorted(set(entry) - set(_RANGE_KEYS))
    if unknown:
        raise input_error(where, f"unknown key(s) {unknown}; expected some of "
                          f"{list(_RANGE_KEYS)}")
    take = entry.get("take")
    if not isinstance(take, str) or not take.strip():
        raise input_error(where, f"'take' must name a take (its file stem), got {take!r}")
    if "labels" not in entry:
        raise input_error(where, "needs 'labels' (a list of label strings)")
    labels = _labels(source, f"[[ranges]] {k + 1}: 'labels'", entry["labels"])
    seconds = any(key in entry for key in ("start", "stop"))
    frames = any(key in entry for key in ("start_frame", "stop_frame"))
    if seconds and frames:
        raise input_error(where, "give start/stop (seconds) or start_frame/stop_frame, not both")
    keys = ("start_frame", "stop_frame") if frames else ("start", "stop")
    return LabelRange(take.strip(), labels, _bound(where, entry, keys[0]),
                      _bound(where, entry, keys[1]), "frames" if frames else "s", where)


def _check_overlaps(source: Path, ranges: list[LabelRange]) -> None:
    """Two ranges of one take may not share a frame (both in one unit, where it can be told
    without the take's frame rate)."""
    for k, a in enumerate(ranges):
        for b in ranges[k + 1:]:
            if a.take != b.take or a.unit != b.unit:
                continue
            lo = max(a.start or 0.0, b.start or 0.0)
            hi = min(math.inf if a.stop is None else a.stop, math.inf if b.stop is None else b.stop)
            if lo < hi:
                raise input_error(source, f"{a.where.split(': ')[-1]} and "
                                  f"{b.where.split(': ')[-1]} of take '{a.take}' overlap; a "
                                  "frame has one range")


def read_labels(path: str | os.PathLike[str]) -> LabelTable:
    """Read a ``labels.toml``.

    Raises
    ------
    InputError
        A missing or malformed file, an unknown section, a value that is not a list of
        strings (naming the file, the section and the key), or a range without a take or
        labels, with bounds that are not numbers, out of order or overlapping another range of
        its take (naming the file and the range's number).
    """
    p = Path(path)
    document = read_toml(p)
    unknown = sorted(set(document) - set(_SECTIONS))
    if unknown:
        raise input_error(
            p, f"unknown section(s) {unknown}; expected {['[' + s + ']' for s in _SECTIONS]}"
        )
    tables: dict[str, dict[str, tuple[str, ...]]] = {}
    entries = document.get("ranges", [])
    if not isinstance(entries, list):
        raise input_error(p, f"ranges must be an array of tables ([[ranges]]), got {entries!r}")
    ranges = [_range(p, k, e) for k, e in enumerate(entries)]
    _check_overlaps(p, ranges)
    for section in _SECTIONS[:2]:
        table = document.get(section, {})
        if not isinstance(table, dict):
            raise input_error(p, f"[{section}] must be a table of name = [labels], got {table!r}")
        tables[section] = {key: _labels(p, f"[{section}] {key!r}", v) for key, v in table.items()}
    return LabelTable(
        clips=tables["clips"], patterns=tuple(tables["patterns"].items()), source=str(p),
        ranges=tuple(ranges),
    )
