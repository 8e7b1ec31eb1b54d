"""Match points as data (:class:`MatchSet`) and as ``matches.json`` (``fvvgraph.matches``).

The file layout is specified in ``docs/formats.md``. Version 1 holds the match columns inline;
version 2 (written with ``column_files``) names ``.npz`` files that hold them, with each file's
row count and sha256, so that an on-set library's matches file is written without printing
hundreds of thousands of numbers again after every take (the library's per-take files are
written once and never change). :func:`write_matches` writes exactly that and
:func:`read_matches` reads both versions, refusing anything else with a message naming the file
and the field.
"""

from __future__ import annotations

import hashlib
import io
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from fvvgraph._io import (
    checked_int,
    checked_number,
    read_versioned_json,
    relative_posix,
    write_json,
    write_json_columns,
)
from fvvgraph.conventions import LENGTH_UNITS
from fvvgraph.errors import InputError, input_error

__all__ = [
    "MATCHES_FORMAT",
    "MATCHES_VERSION",
    "MATCHES_VERSION_FILES",
    "MATCH_COLUMNS",
    "BestMatch",
    "ColumnFile",
    "MatchSet",
    "MatchedClip",
    "PairSummary",
    "matches_table",
    "read_column_file",
    "read_matches",
    "write_matches",
]

MATCHES_FORMAT = "fvvgraph.matches"
MATCHES_VERSION = 1
#: The version that names column files instead of holding the columns (see the module docstring).
MATCHES_VERSION_FILES = 2
#: Columns of :attr:`MatchSet.matches`, in file order.
MATCH_COLUMNS = ("a", "i", "b", "j", "score", "yaw", "offset_x", "offset_z")
_INT_COLUMNS = ("a", "i", "b", "j")
UNITS = {"score": "metres, summed over joints", "score_per_joint_mm": "millimetres per joint"}


@dataclass(frozen=True)
class MatchedClip:
    """What a match file says about one compared clip (``path`` is absolute once read;
    ``units`` the length unit its file was read in, :attr:`fvvgraph.clip.Clip.file_units`, and
    ``units_note`` why)."""

    name: str
    frames: int
    fps: float
    joints: int
    layout: str
    labels: tuple[str, ...] = ()
    path: str | None = None
    take: str = ""
    take_start: int = 0
    units: str = ""
    units_note: str = ""


@dataclass(frozen=True)
class ColumnFile:
    """A file holding match columns, as a ``matches.json`` of version 2 names it: its path,
    number of match points and sha256 (of the file's bytes, as read)."""

    path: Path
    rows: int
    sha256: str


@dataclass(frozen=True)
class BestMatch:
    """The lowest filtered score of a pair of clips (outside the trivial band)."""

    i: int
    j: int
    score: float
    score_per_joint_mm: float


@dataclass(frozen=True)
class PairSummary:
    """One compared pair ``a <= b`` (clip indices), its match count and best cell."""

    a: int
    b: int
    count: int
    best: BestMatch | None


@dataclass(frozen=True, eq=False)
class MatchSet:
    """Match points between clips, with everything needed to reproduce them.

    Parameters
    ----------
    clips : tuple of MatchedClip
    parameters : mapping
        Every detector parameter (preset, window, alignment, threshold spec and metres …).
    pairs : tuple of PairSummary
        Every unordered pair ``a <= b``, including each clip with itself, ordered by ``(a, b)``.
    matches : mapping of str to (M,) array
        Columnar, ordered by ``(a, b, i, j)``: clip indices ``a``, ``b`` and frames ``i``, ``j``
        (int64); ``score`` (float64, metres summed over joints); ``yaw`` (radians) and
        ``offset_x``, ``offset_z`` (metres) of the floor transform carrying ``b[j]`` onto ``a[i]``.
    """

    clips: tuple[MatchedClip, ...]
    parameters: Mapping[str, Any]
    pairs: tuple[PairSummary, ...]
    matches: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        cols = {}
        for name in MATCH_COLUMNS:
            dtype = np.int64 if name in _INT_COLUMNS else np.float64
            arr = np.array(self.matches.get(name, ()), dtype=dtype).reshape(-1)
            arr.flags.writeable = False
            cols[name] = arr
        sizes = {arr.size for arr in cols.values()}
        if len(sizes) != 1:
            raise InputError(f"MatchSet: match columns differ in length: {sorted(sizes)}")
        n = len(self.clips)
        for key in ("a", "b"):
            if cols[key].size and (cols[key].min() < 0 or cols[key].max() >= n):
                raise InputError(
                    f"MatchSet: match column {key!r} refers to a clip outside [0, {n})"
                )
        object.__setattr__(self, "clips", tuple(self.clips))
        object.__setattr__(self, "pairs", tuple(self.pairs))
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))
        object.__setattr__(self, "matches", MappingProxyType(cols))

    @property
    def n_matches(self) -> int:
        """Number of match points M."""
        return int(self.matches["a"].size)

    @property
    def clip_names(self) -> list[str]:
        return [c.name for c in self.clips]

    def pair(self, a: int, b: int) -> PairSummary:
        """The summary of the unordered pair of clip indices ``a``, ``b``."""
        lo, hi = min(a, b), max(a, b)
        for p in self.pairs:
            if (p.a, p.b) == (lo, hi):
                return p
        raise InputError(f"match set: no pair ({lo}, {hi}) among {len(self.pairs)} pairs")


def write_matches(
    path: str | os.PathLike[str],
    matchset: MatchSet,
    clip_paths: Sequence[str | os.PathLike[str] | None] | Mapping[str, str | os.PathLike[str]],
    *,
    column_files: Sequence[str | os.PathLike[str] | ColumnFile] | None = None,
) -> Path:
    """Write ``matchset`` as ``matches.json``, atomically: version 1, or 2 with ``column_files``.

    Parameters
    ----------
    path : path
        The file to write.
    matchset : MatchSet
    clip_paths : sequence (one per clip, None if unknown) or mapping name -> path
        Where each clip was read from; stored relative to the matches file's folder.
    column_files : sequence of paths or ColumnFile, optional
        ``.npz`` files that together hold ``matchset``'s match columns (:data:`MATCH_COLUMNS`,
        any row order; other arrays in them are ignored), e.g. an on-set library's per-take
        files: version 2 names them (relative to the matches file, with their row counts and
        sha256) instead of holding the columns. A path is read here and its rows checked against
        ``matchset``; a :class:`ColumnFile` is what the caller read (:func:`read_column_file`:
        ``matchset`` made from those very bytes), of which only the total count is checked.
        The files must not change afterwards (the reader checks their sha256).
    """
    from fvvgraph import __version__

    out = Path(path)
    if isinstance(clip_paths, Mapping):
        paths: list[Any] = [clip_paths.get(c.name) for c in matchset.clips]
    else:
        paths = list(clip_paths)
        if len(paths) != len(matchset.clips):
            raise InputError(
                f"write_matches: {len(paths)} clip paths for {len(matchset.clips)} clips"
            )
    clips = []
    for info, clip_path in zip(matchset.clips, paths, strict=True):
        clips.append({
            "name": info.name,
            "path": None if clip_path is None else relative_posix(clip_path, out.parent),
            "frames": info.frames, "fps": info.fps, "joints": info.joints,
            "layout": info.layout, "labels": list(info.labels),
            "take": info.take, "take_start": info.take_start,
            **({"units": info.units, "units_note": info.units_note} if info.units else {}),
        })
    pairs = []
    for p in matchset.pairs:
        best = None if p.best is None else {
            "i": p.best.i, "j": p.best.j, "score": p.best.score,
            "score_per_joint_mm": p.best.score_per_joint_mm,
        }
        pairs.append({"a": p.a, "b": p.b, "count": p.count, "best": best})
    document = {
        "format": MATCHES_FORMAT,
        "version": MATCHES_VERSION if column_files is None else MATCHES_VERSION_FILES,
        "generator": f"fvvgraph {__version__}",
        "parameters": _json_safe(dict(matchset.parameters)),
        "units": UNITS,
        "clips": clips,
        "pairs": pairs,
    }
    if column_files is None:
        return write_json_columns(out, document, "matches",
                                  {name: matchset.matches[name] for name in MATCH_COLUMNS})
    entries: list[ColumnFile] = []
    parts = []
    for file in column_files:
        if isinstance(file, ColumnFile):
            entries.append(file)
        else:
            columns, entry = read_column_file(file)
            parts.append(columns)
            entries.append(entry)
    files = [{"path": relative_posix(e.path, out.parent), "rows": e.rows, "sha256": e.sha256}
             for e in entries]
    rows = sum(e.rows for e in entries)
    if rows != matchset.n_matches:
        raise InputError(f"write_matches: the column files hold {rows} match points, not the "
                         f"match set's {matchset.n_matches}")
    if parts and len(parts) == len(entries):
        held = _sorted_columns(parts)
        if not all(np.array_equal(held[name], matchset.matches[name]) for name in MATCH_COLUMNS):
            raise InputError("write_matches: the column files hold other match points than "
                             "the match set")
    document["matches"] = {"files": files}
    return write_json(out, document)


def read_column_file(path: str | os.PathLike[str], *, also: Sequence[str] = ()
                     ) -> tuple[dict[str, np.ndarray], ColumnFile]:
    """The match columns of an ``.npz`` column file (see :func:`write_matches`), with the
    arrays named in ``also`` if present, and what a ``matches.json`` of version 2 says of it
    (read once: the columns and the sha256 come from the same bytes); errors name the file."""
    source = Path(path)
    columns, digest = _read_column_file(source, None, None, also)
    return columns, ColumnFile(source, int(columns["a"].size), digest)


def _read_column_file(source: Path, rows: int | None, sha256: str | None,
                      also: Sequence[str] = ()) -> tuple[dict[str, np.ndarray], str]:
    """The match columns of one column file and its sha256 (checked against ``sha256`` and
    ``rows`` when given); errors name the file."""
    try:
        data = source.read_bytes()
    except FileNotFoundError as exc:
        raise input_error(source, "column file not found") from exc
    except OSError as exc:
        raise input_error(source, f"cannot read ({exc.strerror or exc})") from exc
    digest = hashlib.sha256(data).hexdigest()
    if sha256 is not None and digest != sha256:
        raise input_error(source, "the file changed since the matches file named it "
                                  f"(sha256 {digest}, expected {sha256})", field="sha256")
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            missing = [name for name in MATCH_COLUMNS if name not in npz.files]
            if missing:
                raise input_error(source, f"missing match columns {missing}")
            columns = {name: npz[name] for name in MATCH_COLUMNS}
            others = {name: npz[name] for name in also if name in npz.files}
    except (OSError, ValueError, EOFError) as exc:
        raise input_error(source, f"not a readable .npz file ({exc})") from exc
    sizes = {name: arr.shape for name, arr in columns.items()}
    if len(set(sizes.values())) != 1 or columns["a"].ndim != 1:
        raise input_error(source, f"expected columns of one length, got shapes {sizes}")
    for name, arr in columns.items():
        kind = "i" if name in _INT_COLUMNS else "f"
        if arr.dtype.kind != kind:
            raise input_error(source, f"expected {'integers' if kind == 'i' else 'floats'}, "
                                      f"got {arr.dtype}", field=name)
    if rows is not None and columns["a"].size != rows:
        raise input_error(source, f"expected {rows} rows, got {columns['a'].size}",
                          field="rows")
    return {**columns, **others}, digest


def _sorted_columns(parts: Sequence[Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Column files' rows together, in a match set's order ``(a, b, i, j)``."""
    cols = {name: np.concatenate([p[name] for p in parts]) if parts
            else np.empty(0, np.int64 if name in _INT_COLUMNS else np.float64)
            for name in MATCH_COLUMNS}
    order = np.lexsort((cols["j"], cols["i"], cols["b"], cols["a"]))
    return {name: v[order] for name, v in cols.items()}


def _json_safe(value: Any) -> Any:
    """NaN and infinities become ``null`` (JSON has neither)."""
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, float | np.floating) and not np.isfinite(value):
        return None
    return value


class _Reader:
    """Field access that names the file and the field path in every error."""

    def __init__(self, source: Path) -> None:
        self.source = source

    def get(self, obj: Any, key: str, types: type | tuple[type, ...], where: str,
            *, optional: bool = False) -> Any:
        if not isinstance(obj, dict):
            raise input_error(self.source, "expected a JSON object", field=where)
        if key not in obj:
            if optional:
                return None
            raise input_error(self.source, "missing", field=f"{where}.{key}")
        value = obj[key]
        if value is None and optional:
            return None
        bad_bool = isinstance(value, bool) and bool not in (types if isinstance(types, tuple)
                                                              else (types,))
        if not isinstance(value, types) or bad_bool:
            names = "/".join(t.__name__ for t in (types if isinstance(types, tuple) else (types,)))
            raise input_error(self.source, f"expected {names}, got {value!r}",
                              field=f"{where}.{key}")
        return value


def read_matches(path: str | os.PathLike[str]) -> MatchSet:
    """Read a ``matches.json`` (version 1, or 2 and the column files it names); clip paths come
    back absolute (resolved beside the file). Every count, frame and index is checked to be an
    integer in range and every number finite; errors name the file and the field."""
    source = Path(path)
    doc = read_versioned_json(source, "matches", (MATCHES_VERSION, MATCHES_VERSION_FILES))
    r = _Reader(source)
    num = (int, float)
    parameters = r.get(doc, "parameters", dict, "matches")
    clips = []
    for k, c in enumerate(r.get(doc, "clips", list, "matches")):
        where = f"clips[{k}]"
        clip_path = r.get(c, "path", str, where, optional=True)
        if clip_path is not None and not Path(clip_path).is_absolute():
            clip_path = (source.parent / clip_path).resolve().as_posix()
        labels = r.get(c, "labels", list, where)
        if not all(isinstance(label, str) for label in labels):
            raise input_error(source, "expected a list of strings", field=f"{where}.labels")
        units = r.get(c, "units", str, where, optional=True) or ""
        if units not in ("", *LENGTH_UNITS):
            raise input_error(source, f"expected one of {list(LENGTH_UNITS)} or '', got "
                              f"{units!r}", field=f"{where}.units")
        clips.append(MatchedClip(
            name=r.get(c, "name", str, where),
            frames=checked_int(r.get(c, "frames", int, where), source, f"{where}.frames", low=1),
            fps=checked_number(r.get(c, "fps", num, where), source, f"{where}.fps",
                               positive=True),
            joints=checked_int(r.get(c, "joints", int, where), source, f"{where}.joints"),
            layout=r.get(c, "layout", str, where), labels=tuple(labels), path=clip_path,
            take=r.get(c, "take", str, where, optional=True) or "",
            take_start=checked_int(r.get(c, "take_start", int, where, optional=True) or 0,
                                   source, f"{where}.take_start"),
            units=units,
            units_note=r.get(c, "units_note", str, where, optional=True) or "",
        ))
    n = len(clips)
    pairs = []
    for k, p in enumerate(r.get(doc, "pairs", list, "matches")):
        where = f"pairs[{k}]"
        a, b = r.get(p, "a", int, where), r.get(p, "b", int, where)
        if not (0 <= a <= b < n):
            raise input_error(source, f"expected clip indices 0 <= a <= b < {n}, got ({a}, {b})"
                              [:200], field=where)
        best_doc = r.get(p, "best", dict, where, optional=True)
        best = None
        if best_doc is not None:
            wb = f"{where}.best"
            best = BestMatch(
                i=checked_int(r.get(best_doc, "i", int, wb), source, f"{wb}.i",
                              high=clips[a].frames - 1),
                j=checked_int(r.get(best_doc, "j", int, wb), source, f"{wb}.j",
                              high=clips[b].frames - 1),
                score=checked_number(r.get(best_doc, "score", num, wb), source, f"{wb}.score"),
                score_per_joint_mm=checked_number(r.get(best_doc, "score_per_joint_mm", num, wb),
                                                  source, f"{wb}.score_per_joint_mm"),
            )
        count = checked_int(r.get(p, "count", int, where), source, f"{where}.count")
        pairs.append(PairSummary(a, b, count, best))
    mdoc = r.get(doc, "matches", dict, "matches")
    if doc["version"] == MATCHES_VERSION_FILES:
        columns = _read_column_files(r, mdoc, source)
    else:
        columns = {}
        for name in MATCH_COLUMNS:
            values = r.get(mdoc, name, list, "matches.matches")
            kind: Any = int if name in _INT_COLUMNS else num
            if not all(isinstance(v, kind) and not isinstance(v, bool) for v in values):
                expected = "integers" if name in _INT_COLUMNS else "numbers"
                raise input_error(source, f"expected a list of {expected}",
                                  field=f"matches.matches.{name}")
            try:
                columns[name] = np.array(values,
                                         dtype=np.int64 if name in _INT_COLUMNS else np.float64)
            except OverflowError:
                raise input_error(source, "expected integers that fit in 64 bits",
                                  field=f"matches.matches.{name}") from None
    lengths = {name: arr.size for name, arr in columns.items()}
    if len(set(lengths.values())) != 1:
        raise input_error(source, f"columns must have one length, got {lengths}",
                          field="matches.matches")
    _check_columns(source, columns, clips)
    if doc["version"] == MATCHES_VERSION_FILES:
        # The files must hold what the pairs say they do (a file of another library or take
        # with the right sha256 cannot slip in unnoticed).
        keys, counts = np.unique(columns["a"] * n + columns["b"], return_counts=True)
        held = dict(zip(keys.tolist(), counts.tolist(), strict=True))
        for p in pairs:
            count = held.pop(p.a * n + p.b, 0)
            if count != p.count:
                raise input_error(source, f"pair ({p.a}, {p.b}): 'count' {p.count}, but the "
                                          f"column files hold {count}", field="pairs")
        if held:
            a, b = divmod(next(iter(held)), n)
            raise input_error(source, f"the column files hold match points of pair ({a}, {b}), "
                                      "which 'pairs' does not list", field="matches.files")
    return MatchSet(tuple(clips), parameters, tuple(pairs), columns)


def _check_columns(source: Path, columns: Mapping[str, np.ndarray],
                   clips: Sequence[MatchedClip]) -> None:
    """Clip indices within the clip table, numbers finite (a frame outside its clip is the
    graph's to name: :meth:`fvvgraph.graph._matches.MatchTable.checked`)."""
    n = len(clips)
    for name in ("a", "b"):
        if columns[name].size and (columns[name].min() < 0 or columns[name].max() >= n):
            raise input_error(source, f"expected clip indices in [0, {n})",
                              field=f"matches.matches.{name}")
    for name in MATCH_COLUMNS:
        if name not in _INT_COLUMNS and not np.isfinite(columns[name]).all():
            raise input_error(source, "expected finite numbers", field=f"matches.matches.{name}")


def _read_column_files(r: _Reader, mdoc: dict[str, Any], source: Path) -> dict[str, np.ndarray]:
    """The columns of a version 2 file: its column files' rows in ``(a, b, i, j)`` order."""
    parts = []
    for k, entry in enumerate(r.get(mdoc, "files", list, "matches.matches")):
        where = f"matches.files[{k}]"
        rel = r.get(entry, "path", str, where)
        rows = checked_int(r.get(entry, "rows", int, where), source, f"{where}.rows")
        digest = r.get(entry, "sha256", str, where)
        parts.append(_read_column_file((source.parent / rel).resolve(), rows, digest)[0])
    return _sorted_columns(parts)


def _clip_index(matchset: MatchSet, clip: str | int) -> int:
    names = matchset.clip_names
    if isinstance(clip, int) and not isinstance(clip, bool) and 0 <= clip < len(names):
        return clip
    if isinstance(clip, str) and clip in names:
        return names.index(clip)
    raise InputError(f"matches table: no clip {clip!r}; clips are {names}")


def matches_table(matchset: MatchSet, rows: Sequence[str | int],
                  cols: Sequence[str | int]) -> str:
    """A Markdown table of each pair's best score, like the paper's Table 2.

    Each cell reads ``0.812 m (36.9 mm)``: the best filtered score in metres summed over joints
    and as mean millimetres per joint; ``–`` where the pair has no finite score.
    """
    row_idx = [_clip_index(matchset, r) for r in rows]
    col_idx = [_clip_index(matchset, c) for c in cols]
    names = matchset.clip_names
    lines = ["| clip | " + " | ".join(names[c] for c in col_idx) + " |",
             "|---|" + "---|" * len(col_idx)]
    for r in row_idx:
        cells = []
        for c in col_idx:
            best = matchset.pair(r, c).best
            cells.append("–" if best is None
                         else f"{best.score:.3f} m ({best.score_per_joint_mm:.1f} mm)")
        lines.append(f"| {names[r]} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
