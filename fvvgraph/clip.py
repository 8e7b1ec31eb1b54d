"""``Clip``: a take (or part of one) as 3D joint positions over time, and its ``.npz`` file."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from fvvgraph._io import checked_int, checked_number, load_npz, parse_json, save_npz
from fvvgraph.conventions import LENGTH_UNITS
from fvvgraph.errors import FormatVersionError, InputError, input_error
from fvvgraph.skeleton import SkeletonLayout

__all__ = ["CLIP_FORMAT", "CLIP_VERSION", "Clip", "load_clip", "resample_clip", "save_clip"]

CLIP_FORMAT = "fvvgraph.clip"
CLIP_VERSION = 1


@dataclass(frozen=True, eq=False)
class Clip:
    """3D joint positions of one performer over time.

    Parameters
    ----------
    positions : (F, J, 3) float64, metres
        Joint positions, Y up. Missing joints are NaN.
    confidence : (F, J) float64 in [0, 1]
        Per-joint confidence; forced to 0 wherever a position is NaN.
    fps : float
        Frames per second.
    name : str
        Unique name of the clip within a project (``walk_03``).
    layout : SkeletonLayout
        What each of the J joints is.
    labels : tuple of str
        Designer-facing labels (``"walk"``, ``"stop"``); used by goal-directed walks.
    extras : mapping of str to array with leading axis F
        Per-frame diagnostics carried along (e.g. triangulation's ``n_cameras (F, J)`` and
        ``reprojection_px (F, J)``); saved with the clip.
    source : str
        Where the clip came from (a file path, ``"test.bvh[120:300]"``), for messages.
    take : str
        The take (recording) the clip was cut from; ``""`` when the clip is a whole take. Clips
        of one take share its timeline: the graph joins neighbours and the detector does not
        count the recording's own continuity as a match.
    take_start : int, frames
        Where the clip's first frame lies in its take.
    file_units : str
        The length unit of the motion capture file the positions were read from (a key of
        :data:`~fvvgraph.conventions.LENGTH_UNITS`; they are metres now), so that the file is
        read again in the same unit; ``""`` when not read from such a file.
    units_note : str
        One line saying how ``file_units`` was decided (given, stated by the file, or the
        performer's height it gives: :func:`fvvgraph.io.units.choose_units`).
    """

    positions: np.ndarray
    confidence: np.ndarray
    fps: float
    name: str
    layout: SkeletonLayout
    labels: tuple[str, ...] = ()
    extras: Mapping[str, np.ndarray] = field(default_factory=dict)
    source: str = ""
    take: str = ""
    take_start: int = 0
    file_units: str = ""
    units_note: str = ""

    def __post_init__(self) -> None:
        where = self._where()
        pos = np.array(self.positions, dtype=np.float64)
        if pos.ndim != 3 or pos.shape[2] != 3:
            raise input_error(where, f"must be (F, J, 3), got {pos.shape}", field="'positions'")
        if pos.shape[0] == 0:
            raise input_error(where, "has 0 frames; a clip needs at least one", field="'positions'")
        if pos.shape[1] != self.layout.n_joints:
            raise input_error(
                where,
                f"has {pos.shape[1]} joints but layout '{self.layout.name}' has "
                f"{self.layout.n_joints}",
                field="'positions'",
            )
        conf = np.array(self.confidence, dtype=np.float64)
        if conf.shape != pos.shape[:2]:
            raise input_error(
                where, f"must be (F, J) = {pos.shape[:2]}, got {conf.shape}", field="'confidence'"
            )
        missing = np.isnan(pos).any(axis=2)
        pos[missing] = np.nan
        conf = np.where(missing | ~np.isfinite(conf), 0.0, np.clip(conf, 0.0, 1.0))
        extras = {}
        for key, value in dict(self.extras).items():
            arr = np.asarray(value)
            if arr.ndim == 0 or arr.shape[0] != pos.shape[0]:
                raise input_error(
                    where, f"must have {pos.shape[0]} frames first, got {arr.shape}",
                    field=f"extras '{key}'",
                )
            arr = arr.copy()
            arr.flags.writeable = False
            extras[str(key)] = arr
        pos.flags.writeable = False
        conf.flags.writeable = False
        self._check_fields(where)
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "confidence", conf)
        object.__setattr__(self, "extras", MappingProxyType(extras))

    def _where(self) -> str:
        return f"clip '{self.name}'" + (f" ({self.source})" if self.source else "")

    def _check_fields(self, where: str) -> None:
        """Check and normalise the fields other than the arrays and the layout."""
        if not np.isfinite(self.fps) or self.fps <= 0:
            raise input_error(where, f"must be a positive number, got {self.fps!r}", field="'fps'")
        object.__setattr__(self, "fps", float(self.fps))
        object.__setattr__(self, "name", str(self.name))
        object.__setattr__(self, "labels", tuple(str(label) for label in self.labels))
        if int(self.take_start) < 0:
            raise input_error(where, f"must be >= 0, got {self.take_start}", field="'take_start'")
        object.__setattr__(self, "take", str(self.take))
        object.__setattr__(self, "take_start", int(self.take_start))
        if self.file_units not in ("", *LENGTH_UNITS):
            raise input_error(where, f"must be one of {list(LENGTH_UNITS)} or '', got "
                              f"{self.file_units!r}", field="'file_units'")
        object.__setattr__(self, "units_note", str(self.units_note))

    @property
    def n_frames(self) -> int:
        """Number of frames F."""
        return int(self.positions.shape[0])

    @property
    def n_joints(self) -> int:
        """Number of joints J."""
        return int(self.positions.shape[1])

    @property
    def duration(self) -> float:
        """Length in seconds (``F / fps``)."""
        return self.n_frames / self.fps

    def __len__(self) -> int:
        return self.n_frames

    def __repr__(self) -> str:
        return (
            f"Clip({self.name!r}, {self.n_frames} frames at {self.fps:g} fps, "
            f"layout={self.layout.name}, labels={list(self.labels)})"
        )

    def slice(self, start: int, stop: int, name: str | None = None,
              labels: tuple[str, ...] | None = None) -> Clip:
        """Frames ``[start, stop)`` as a new clip (extras sliced too; ``take`` and ``take_start``
    say where it lies in the take it was cut from)."""
        if not (0 <= start < stop <= self.n_frames):
            raise InputError(
                f"clip '{self.name}': frame range [{start}, {stop}) is outside [0, {self.n_frames})"
            )
        return replace(
            self,
            positions=self.positions[start:stop],
            confidence=self.confidence[start:stop],
            extras={k: v[start:stop] for k, v in self.extras.items()},
            name=name if name is not None else f"{self.name}[{start}:{stop}]",
            labels=self.labels if labels is None else labels,
            source=f"{self.source or self.name}[{start}:{stop}]",
            take=self.take or self.name,
            take_start=self.take_start + start,
        )

    def with_(self, **changes: Any) -> Clip:
        """A copy with some fields replaced (validated again).

        A copy that keeps the positions, confidences, extras and layout shares this clip's
        arrays, which are read-only and were checked when it was made, instead of checking and
        copying them again: labelling a take makes such a copy per label, on every detect's path.
        """
        if (type(self) is not Clip or changes.keys() & _ARRAY_FIELDS
                or not changes.keys() <= _FIELDS):
            return replace(self, **changes)  # replace names an unknown field
        new = object.__new__(Clip)
        for name in _FIELDS:
            object.__setattr__(new, name, changes.get(name, getattr(self, name)))
        new._check_fields(new._where())
        return new

    def valid_mask(self) -> np.ndarray:
        """``(F, J) bool``: joints with a position."""
        return ~np.isnan(self.positions[..., 0])


def resample_clip(clip: Clip, fps: float) -> Clip:
    """``clip`` at ``fps`` frames per second: the same motion, linear in time between frames.

    Frame ``k`` of the result is the clip at time ``k / fps`` (positions interpolated linearly
    between the two frames around it, a joint missing in either missing; confidence the lower
    of the two), for every ``k`` whose time lies within the clip (``0 … (F - 1) / clip.fps``).
    ``take_start`` is carried to the new rate (rounded); extras are left out. Deterministic:
    elementwise IEEE arithmetic only.

    Parameters
    ----------
    clip : Clip
    fps : float, frames per second
    """
    if isinstance(fps, bool) or not isinstance(fps, int | float) or not np.isfinite(fps) \
            or fps <= 0:
        raise InputError(f"resample_clip: fps must be a positive number, got {fps!r}")
    ratio = float(clip.fps) / float(fps)  # source frames per new frame
    last = clip.n_frames - 1
    count = int(np.floor(round(last / ratio, 9))) + 1
    src = np.arange(count, dtype=np.float64) * ratio
    i0 = np.minimum(np.floor(src).astype(np.int64), last)
    i1 = np.minimum(i0 + 1, last)
    w = (src - i0)[:, None, None]
    p0, p1 = clip.positions[i0], clip.positions[i1]
    positions = np.where(w == 0.0, p0, p0 + (p1 - p0) * w)
    confidence = np.where(w[..., 0] == 0.0, clip.confidence[i0],
                          np.minimum(clip.confidence[i0], clip.confidence[i1]))
    return replace(clip, positions=positions, confidence=confidence, fps=float(fps), extras={},
                   take_start=round(clip.take_start / ratio))


#: Clip's fields, and those :meth:`Clip.with_` checks again only when they change.
_FIELDS = frozenset(f.name for f in fields(Clip))
_ARRAY_FIELDS = frozenset({"positions", "confidence", "extras", "layout"})


def save_clip(clip: Clip, path: str | os.PathLike[str], *, compress: bool = True) -> Path:
    """Write ``clip`` to a versioned ``.npz`` atomically (no pickle) and return the path."""
    meta = {
        "format": CLIP_FORMAT,
        "version": CLIP_VERSION,
        "name": clip.name,
        "fps": clip.fps,
        "labels": list(clip.labels),
        "source": clip.source,
        "take": clip.take,
        "take_start": clip.take_start,
        "layout": clip.layout.to_dict(),
        "units": "metres, Y up",
        "file_units": clip.file_units,
        "units_note": clip.units_note,
    }
    arrays: dict[str, np.ndarray] = {
        "meta": np.array(json.dumps(meta)),
        "positions": clip.positions,
        "confidence": clip.confidence,
    }
    for key, value in clip.extras.items():
        arrays[f"extra__{key}"] = value
    return save_npz(path, arrays, compress=compress)


def load_clip(path: str | os.PathLike[str], *, mmap: bool = False) -> Clip:
    """Read a clip written by :func:`save_clip`; a foreign or newer file raises a clear error.

    ``mmap=True``: an uncompressed file's arrays are mapped read-only, not read (see
    :func:`fvvgraph._io.load_npz`), for working stores such as the on-set library.
    """
    data = load_npz(path, mmap=mmap)
    if "meta" not in data:
        raise input_error(path, "missing; not an fvvgraph clip file", field="'meta'")
    meta = parse_json(str(data["meta"]), path, "JSON in 'meta'")
    if not isinstance(meta, dict):
        raise input_error(path, "expected a JSON object", field="'meta'")
    if meta.get("format") != CLIP_FORMAT:
        raise FormatVersionError(
            f"{path}: 'format': expected '{CLIP_FORMAT}', got {meta.get('format')!r}"
        )
    if meta.get("version") != CLIP_VERSION:
        raise FormatVersionError(
            f"{path}: 'version': this fvvgraph reads version {CLIP_VERSION}, "
            f"got {meta.get('version')!r}"
        )
    for key in ("positions", "confidence"):
        if key not in data:
            raise input_error(path, "missing", field=f"'{key}'")
        if data[key].dtype.kind not in "fiu":
            raise input_error(path, f"expected numbers, got {data[key].dtype}", field=f"'{key}'")
    for key, kind in (("name", str), ("layout", dict)):
        if not isinstance(meta.get(key), kind):
            raise input_error(path, f"expected a {kind.__name__}, got {meta.get(key)!r}"[:160],
                              field=f"'meta.{key}'")
    texts = {key: meta.get(key, "") or "" for key in ("source", "take", "file_units",
                                                        "units_note")}
    labels = meta.get("labels", [])
    for key, value in (*texts.items(), ("labels", labels)):
        ok = (isinstance(value, list) and all(isinstance(v, str) for v in value)
              if key == "labels" else isinstance(value, str))
        if not ok:
            expected = "a list of strings" if key == "labels" else "a string"
            raise input_error(path, f"expected {expected}, got {value!r}"[:160],
                              field=f"'meta.{key}'")
    extras = {k[len("extra__"):]: v for k, v in data.items() if k.startswith("extra__")}
    try:
        return _clip_of(path, data, meta, texts, labels, extras)
    except InputError as exc:
        if str(path) in str(exc):
            raise
        raise InputError(f"{path}: {exc}") from exc


def _clip_of(path: str | os.PathLike[str], data: Mapping[str, np.ndarray],
             meta: Mapping[str, Any], texts: Mapping[str, str], labels: list[str],
             extras: dict[str, np.ndarray]) -> Clip:
    if not np.isfinite(data["positions"][~np.isnan(data["positions"])]).all():
        raise input_error(path, "expected finite numbers or NaN (missing)", field="'positions'")
    layout = SkeletonLayout.from_dict(meta["layout"], source=f"{path}: 'layout'")
    return Clip(
        positions=data["positions"],
        confidence=data["confidence"],
        fps=checked_number(meta.get("fps"), path, "'meta.fps'", positive=True),
        name=meta["name"],
        layout=layout,
        labels=tuple(labels),
        extras=extras,
        source=texts["source"] or str(path),
        take=texts["take"],
        take_start=checked_int(meta.get("take_start", 0), path, "'meta.take_start'"),
        file_units=texts["file_units"],
        units_note=texts["units_note"],
    )
