"""TRC marker files (OpenSim, Pose2Sim) ↔ :class:`~fvvgraph.clip.Clip`.

A TRC file is tab-separated text::

    PathFileType  4  (X/Y/Z)  walk.trc
    DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame  ...
    60        60          100        21          m      60            1                   ...
    Frame#  Time  RHip        RKnee ...
                  X1  Y1  Z1  X2  Y2  Z2 ...
    1       0.0   ...

Positions are converted from the header's ``Units`` (m, cm, mm, inch, ft, cmu, or their names
spelt out) to metres, unless the caller gives another unit (see
:func:`fvvgraph.io.units.choose_units`), and keep the file's axes (OpenSim's are Y up).
Empty or NaN fields are missing markers (NaN, confidence 0); every
other marker has confidence 1 (TRC stores none).
"""

from __future__ import annotations

import logging
import math
import os
from pathlib import Path

import numpy as np

from fvvgraph._io import atomic_write_text
from fvvgraph.clip import Clip
from fvvgraph.conventions import LENGTH_UNITS
from fvvgraph.errors import input_error
from fvvgraph.io.units import check_units, choose_units
from fvvgraph.skeleton import BUILTIN_LAYOUTS, SkeletonLayout, get_layout

__all__ = ["TRC_UNITS", "conform_to_layout", "read_trc", "write_trc"]

log = logging.getLogger(__name__)

#: Metres per unit for the ``Units`` a TRC header may state (and :func:`write_trc` writes).
TRC_UNITS = LENGTH_UNITS
#: Other spellings of the units a TRC header may state.
_UNIT_NAMES = {"meters": "m", "metres": "m", "meter": "m", "metre": "m", "centimeters": "cm",
               "centimetres": "cm", "millimeters": "mm", "millimetres": "mm", "in": "inch",
               "inches": "inch", "feet": "ft", "foot": "ft"}
_HEADER_KEYS = ("DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units")

PathLike = str | os.PathLike[str]


def conform_to_layout(
    positions: np.ndarray, confidence: np.ndarray, names: tuple[str, ...],
    layout: SkeletonLayout, source: str,
) -> tuple[np.ndarray, np.ndarray]:
    """Reorder joints named ``names`` into ``layout``'s order (extra joints are dropped).

    Parameters
    ----------
    positions : (F, M, 3) float, metres
    confidence : (F, M) float
    names : tuple of str, length M
    layout : SkeletonLayout
        Every one of its joints must be among ``names``.
    source : str
        File name for the error message.
    """
    index = {n: i for i, n in enumerate(names)}
    missing = [j for j in layout.joints if j not in index]
    if missing:
        raise input_error(
            source, f"layout '{layout.name}' needs joints {missing}, which the file lacks; "
            f"its joints are {list(names)}"
        )
    order = [index[j] for j in layout.joints]
    dropped = [n for n in names if n not in layout.joints]
    if dropped:
        log.debug("%s: joints %s are not in layout '%s' and are dropped", source, dropped,
                  layout.name)
    return positions[:, order], confidence[:, order]


def _fields(line: str) -> list[str]:
    return [f.strip() for f in line.rstrip("\r\n").split("\t")]


def read_trc(path: PathLike, *, layout: str | SkeletonLayout | None = None,
             units: str = "auto") -> Clip:
    """Read a TRC file as a clip.

    Parameters
    ----------
    path : path
        The ``.trc`` file.
    layout : str or SkeletonLayout, optional
        Joints to read, by marker name, in the layout's order (markers it does not name are
        dropped; a joint without a marker is an error). Without it the layout is the markers
        in file order with no parents, unless the marker names are exactly a built-in layout's
        joints, which is then used.
    units : {'auto', 'm', 'cm', 'mm', 'inch', 'ft', 'cmu'}
        The values' unit: ``'auto'`` takes the header's ``Units`` (or, when the header states
        none this reader knows, the unit that makes the performer human-sized); another value
        overrides the header (with a warning when they differ).

    Returns
    -------
    Clip
        ``positions (F, M, 3)`` metres, confidence 1 (0 for missing markers), fps from
        ``DataRate``, named after the file stem.

    Raises
    ------
    InputError
        A malformed header, unknown units, or a data row with the wrong number of values or a
        value that is not a number, naming the file, the line and the field.
    """
    check_units(units, path)
    p = Path(path)
    try:
        lines = p.read_text(encoding="utf-8", errors="replace").splitlines()
    except FileNotFoundError as exc:
        raise input_error(p, "file not found") from exc
    except OSError as exc:
        raise input_error(p, f"cannot read ({exc.strerror or exc})") from exc
    if len(lines) < 5 or not lines[0].startswith("PathFileType"):
        raise input_error(p, "line 1: expected a TRC header starting with 'PathFileType'")
    keys, values = _fields(lines[1]), _fields(lines[2])
    header = dict(zip(keys, values, strict=False))
    for key in _HEADER_KEYS:
        if not header.get(key):
            raise input_error(p, f"lines 2-3: header field '{key}' is missing")
    stated: str | None = header["Units"].lower()
    stated = _UNIT_NAMES.get(stated or "", stated)
    if stated not in LENGTH_UNITS:
        if units == "auto":
            log.warning("%s: line 3: 'Units' %r is none of %s; the unit is picked by the "
                        "performer's height", p, header["Units"], list(LENGTH_UNITS))
        stated = None
    try:
        fps = float(header["DataRate"])
        n_markers_value = float(header["NumMarkers"])
    except ValueError:
        raise input_error(p, "line 3: 'DataRate' and 'NumMarkers' must be numbers") from None
    if not (math.isfinite(fps) and fps > 0):
        raise input_error(p, f"line 3: 'DataRate' must be a positive number, got {fps}")
    if not (math.isfinite(n_markers_value) and n_markers_value == int(n_markers_value)
            and 0 < n_markers_value <= len(lines[3])):
        raise input_error(p, "line 3: 'NumMarkers' must be a count of the marker names on "
                          f"line 4, got {header['NumMarkers']!r}")
    n_markers = int(n_markers_value)
    names = tuple(f for f in _fields(lines[3])[2:] if f)
    if len(names) != n_markers:
        raise input_error(p, f"line 4: 'NumMarkers' is {n_markers} but {len(names)} marker "
                          "names follow 'Frame#' and 'Time'")
    rows = []
    width = 2 + 3 * n_markers
    for n, line in enumerate(lines[5:], start=6):
        if not line.strip():
            continue
        fields = _fields(line)
        # trailing tabs are harmless; a short row leaves its last markers missing (empty)
        if any(fields[width:]) or len(fields) < 3:
            raise input_error(p, f"line {n}: expected {width} values (Frame#, Time and 3 x "
                              f"{n_markers} markers), got {len(fields)}")
        fields = (fields + [""] * width)[:width]
        try:
            row = [float(f) if f else np.nan for f in fields[2:width]]
        except ValueError:
            raise input_error(p, f"line {n}: marker values must be numbers") from None
        if any(math.isinf(v) for v in row):
            raise input_error(p, f"line {n}: marker values must be finite numbers or empty "
                              "(missing)")
        rows.append(row)
    if not rows:
        raise input_error(p, "no data rows: the clip has no frames; a clip needs at least one")
    raw = np.array(rows).reshape(len(rows), n_markers, 3)
    choice = choose_units(p, units, raw, stated=stated)
    positions = raw * choice.metres_per_unit
    confidence = np.where(np.isnan(positions).any(axis=2), 0.0, 1.0)
    resolved = get_layout(layout) if isinstance(layout, str) else layout
    if resolved is None:
        resolved = next(
            (lay for lay in BUILTIN_LAYOUTS.values() if set(lay.joints) == set(names)), None
        )
    if resolved is None:
        resolved = SkeletonLayout(p.stem, names, (-1,) * len(names))
    else:
        positions, confidence = conform_to_layout(positions, confidence, names, resolved, str(p))
    return Clip(positions=positions, confidence=confidence, fps=fps, name=p.stem,
                layout=resolved, source=str(p), file_units=choice.unit, units_note=choice.note)


def write_trc(path: PathLike, clip: Clip, *, units: str = "m") -> Path:
    """Write a clip as a TRC file (header as OpenSim and Pose2Sim write it), atomically.

    Parameters
    ----------
    path : path
        Output ``.trc`` file.
    clip : Clip
        Joint names become marker names; missing joints are written as empty fields.
    units : {'m', 'cm', 'mm', 'inch', 'ft', 'cmu'}
        Units of the written values (positions are metres in the clip).

    Notes
    -----
    Frames are numbered from 1 with ``Time = (Frame# - 1) / fps``; values are written with
    ``repr`` precision, so reading the file back returns the same numbers (in metres).
    """
    if units not in TRC_UNITS:
        raise input_error(path, f"'units' must be one of {list(TRC_UNITS)}, got {units!r}")
    p = Path(path)
    F, J = clip.n_frames, clip.n_joints
    rate = f"{clip.fps:g}" if float(f"{clip.fps:g}") == clip.fps else repr(clip.fps)
    lines = [
        "\t".join(["PathFileType", "4", "(X/Y/Z)", p.name]),
        "\t".join(["DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units", "OrigDataRate",
                   "OrigDataStartFrame", "OrigNumFrames"]),
        "\t".join([rate, rate, str(F), str(J), units, rate, "1", str(F)]),
        "\t".join(["Frame#", "Time", *(f"{name}\t\t" for name in clip.layout.joints)]),
        "\t".join(["", "", *(f"X{k}\tY{k}\tZ{k}" for k in range(1, J + 1))]),
    ]
    values = clip.positions / TRC_UNITS[units]
    for f in range(F):
        cells = ["" if math.isnan(v) else repr(float(v)) for v in values[f].reshape(-1)]
        lines.append("\t".join([str(f + 1), repr(f / clip.fps), *cells]))
    return atomic_write_text(p, "\n".join(lines) + "\n")
